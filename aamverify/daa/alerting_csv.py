"""DaidalusAlerting's answers: alert levels and metrics of every (time, traffic) row of a
``.daa`` file, written as DaidalusAlerting (DAIDALUS v2.0.4) writes its CSV, and compared with
such a CSV.

The computation is one numba kernel over the file's rows (:func:`alerting_kernel`): per row
the 3-D WCV_TAUMOD conflict interval of each alert level's detector (the horizontal interval of
:func:`aamverify.daa.wellclear.wcv_interval` inside the vertical interval of WCV_TCOA: ZTHR
and TCOA), the level with hysteresis (early alerting time of the level shown, M-of-N,
persistence, resets; the rules of :mod:`aamverify.daa.alerting` for any number of levels), and
the metrics DaidalusAlerting prints. State is DAIDALUS's: one hysteresis row per traffic
aircraft of the current ownship, all reset when the ownship changes, time goes back, or more
than the hysteresis time passes between calls.
"""

from __future__ import annotations

import contextlib
import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numba import njit

from aamverify.daa.alerting import S_LAST_TIME, S_LAST_VALUE, K, _mofn, _mofn_reset
from aamverify.daa.conf import DaaConf, to_units
from aamverify.daa.daafile import Frame, TrafficFile, enu_project, frames, read_daa
from aamverify.daa.wellclear import almost_equals, conflict, conflict_before, wcv_interval
from aamverify.errors import InputError

__all__ = [
    "ABS_TOLERANCE",
    "COLUMN_TOLERANCE",
    "REL_TOLERANCE",
    "Alerting",
    "CsvScore",
    "alerting_files",
    "alerting_kernel",
    "compare_csv",
    "compute_alerting",
    "csv_lines",
    "fm_precision",
    "header_lines",
    "vertical_interval",
]

# Metric columns of the kernel's output (SI), in DaidalusAlerting's order.
M_HS, M_VS, M_HCR, M_VCR, M_HMD, M_VMD, M_TCPA, M_DCPA, M_TCOA, M_TAUMOD = range(10)
NM = 10

ABS_TOLERANCE = 1e-6
"""Numeric fields agree when within this, in the column's printed unit (nmi, ft, knot, fpm, s):
one unit in the 6th decimal DaidalusAlerting prints (two exact answers rounded apart)..."""
REL_TOLERANCE = 1e-8
"""... or within this fraction of DAIDALUS's value (the ill-conditioned TCPA and modified tau of
almost parallel tracks, thousands of seconds, on geodetic files: DAIDALUS's own projection
rounding)."""
COLUMN_TOLERANCE: dict[str, tuple[float, float]] = {
    name: (ABS_TOLERANCE, REL_TOLERANCE) for name in (
        "Time", "Time to Volume of Alert", "Horizontal Separation", "Vertical Separation",
        "Horizontal Closure Rate", "Vertical Closure Rate", "Projected HMD", "Projected VMD",
        "Projected TCPA", "Projected DCPA", "Projected TCOA", "Projected TAUMOD (WCV*)")}
"""(absolute, relative) difference allowed per numeric column; alert levels, ids and the
alerter are compared exactly, and an empty, ``infty`` or ``NaN`` field must be the same in
both."""


@njit(cache=True)
def vertical_interval(zthr: float, tcoa: float, b: float, t: float, sz: float,
                      vz: float) -> tuple[float, float]:
    """WCV_TCOA.vertical_WCV_interval over ``[b, t]`` (empty when low > up)."""
    if almost_equals(vz, 0.0) or vz == 0.0:
        if abs(sz) <= zthr:
            return b, t
        return t, b
    act_h = max(zthr, abs(vz) * tcoa)
    sign = 1.0 if vz > 0 else -1.0
    tentry = (-sign * act_h - sz) / vz
    texit = (sign * zthr - sz) / vz
    if t < tentry or texit < b:
        return t, b
    return max(b, tentry), min(t, texit)


@njit(cache=True)
def _wcv3d(s: np.ndarray, v: np.ndarray, dthr: float, zthr: float, tthr: float, tcoa: float,
           b: float, t: float) -> tuple[float, float]:
    """WCV_tvar.WCV_interval: 3-D violation interval of WCV_TAUMOD over ``[b, t]``."""
    lo, up = vertical_interval(zthr, tcoa, b, t, s[2], v[2])
    if lo > up:
        return t, b
    return wcv_interval(s[0], s[1], v[0], v[1], dthr, tthr, lo, up)


@njit(cache=True)
def alerting_kernel(s: np.ndarray, v: np.ndarray, times: np.ndarray, slots: np.ndarray,
                    nslots: int, lev: np.ndarray, lookahead: float, m: int, n: int,
                    hyst: float, persistence: float,
                    dmod: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Levels, times to each level's volume and metrics of every row.

    ``s``, ``v`` (R, 3): relative state ownship - traffic (m, m/s); ``times`` (R,) s;
    ``slots`` (R,) the hysteresis row of each (ownship, traffic) pair, rows in call order;
    ``lev`` (L, 6): per alert level ``alerting time, early alerting time, DTHR, ZTHR, TTHR,
    TCOA``; ``dmod`` the DTHR of the modified tau column (the corrective level's)."""
    r_count = s.shape[0]
    nlev = lev.shape[0]
    state = np.full((max(nslots, 1), K), -1.0, dtype=np.float64)
    for i in range(nslots):
        state[i, S_LAST_TIME] = math.nan
        state[i, 1] = math.nan
    levels = np.zeros(r_count, dtype=np.int64)
    tin = np.full((r_count, nlev), math.inf, dtype=np.float64)
    met = np.empty((r_count, NM), dtype=np.float64)
    ivs = np.empty((nlev, 2), dtype=np.float64)
    for r in range(r_count):
        sr = s[r]
        vr = v[r]
        for lv in range(nlev):
            a, b_ = _wcv3d(sr, vr, lev[lv, 2], lev[lv, 3], lev[lv, 4], lev[lv, 5], 0.0,
                           lookahead)
            ivs[lv, 0] = a
            ivs[lv, 1] = b_
            if conflict(a, b_):
                tin[r, lv] = a
        # Alert level with hysteresis (HysteresisData, MofN), as alerting.hysteresis_step.
        row = state[slots[r]]
        t = times[r]
        last_time = row[S_LAST_TIME]
        shown = int(row[S_LAST_VALUE])
        if last_time == t:
            levels[r] = shown
        else:
            fresh = not math.isnan(last_time) and last_time < t
            raw = 0
            for lv in range(nlev - 1, -1, -1):
                at = lev[lv, 1] if fresh and shown == lv + 1 else lev[lv, 0]
                if conflict_before(ivs[lv, 0], ivs[lv, 1], min(at, lookahead)):
                    raw = lv + 1
                    break
            if math.isnan(last_time) or t <= last_time or t - last_time > hyst:
                _mofn_reset(row, raw, m, n)
            value = _mofn(row, raw, m, n)
            init_time = row[1]
            last_value = int(row[S_LAST_VALUE])
            if value < 0:
                row[S_LAST_VALUE] = raw
                row[1] = math.nan
            elif (not math.isnan(init_time) and last_value > 0 and value < last_value
                  and t >= init_time and t - init_time < persistence):
                pass
            else:
                if value > 0 and value > last_value:
                    row[1] = t
                row[S_LAST_VALUE] = max(0, value)
            row[S_LAST_TIME] = t
            levels[r] = int(row[S_LAST_VALUE])
        # Metrics (Daidalus.cpp "DAA Performance Metrics").
        sx, sy, sz = sr[0], sr[1], sr[2]
        vx, vy, vz = vr[0], vr[1], vr[2]
        a2 = vx * vx + vy * vy
        sdotv = sx * vx + sy * vy
        # Horizontal.tcpa divides without a guard: NaN for a zero relative velocity, which
        # DaidalusAlerting prints as TCPA and DCPA (HMD clamps it away).
        tcpa = math.nan if a2 == 0.0 else -sdotv / a2
        met[r, M_HS] = math.sqrt(sx * sx + sy * sy)
        met[r, M_VS] = abs(sz)
        met[r, M_HCR] = math.sqrt(a2)
        met[r, M_VCR] = abs(vz)
        th = 0.0 if a2 == 0.0 else min(max(tcpa, 0.0), lookahead)
        met[r, M_HMD] = math.sqrt((sx + th * vx) ** 2 + (sy + th * vy) ** 2)
        if vz == 0.0:
            met[r, M_VMD] = abs(sz)
        else:
            tv = min(max(-sz / vz, 0.0), lookahead)
            met[r, M_VMD] = abs(sz + tv * vz)
        met[r, M_TCPA] = tcpa if math.isnan(tcpa) else max(0.0, tcpa)
        if math.isnan(tcpa):
            met[r, M_DCPA] = math.nan
        elif tcpa <= 0.0:
            met[r, M_DCPA] = math.sqrt(sx * sx + sy * sy)
        else:
            met[r, M_DCPA] = math.sqrt((sx + tcpa * vx) ** 2 + (sy + tcpa * vy) ** 2)
        if almost_equals(vz, 0.0) or vz == 0.0:
            met[r, M_TCOA] = -math.inf
        elif sz == 0.0:
            met[r, M_TCOA] = 0.0
        else:
            met[r, M_TCOA] = -sz / vz
        dmod2 = dmod * dmod - (sx * sx + sy * sy)
        met[r, M_TAUMOD] = dmod2 / sdotv if (dmod2 < 0.0 and sdotv < 0.0) else -1.0
    return levels, tin, met


@dataclass(frozen=True)
class Alerting:
    """DaidalusAlerting's answer for one file: one entry per (time, traffic) row."""

    conf: DaaConf
    time: np.ndarray
    ownship: tuple[str, ...]
    traffic: tuple[str, ...]
    levels: np.ndarray
    tin: np.ndarray
    """(R, L) time to each level's volume (s; inf when none)."""
    metrics: np.ndarray
    """(R, 10) SI metrics in DaidalusAlerting's column order."""


def _pairs(tf: TrafficFile, fr: Sequence[Frame], conf: DaaConf):
    """Relative states, times, hysteresis slots and ids of every (frame, traffic) row."""
    rows_own: list[int] = []
    rows_tr: list[int] = []
    slots: list[int] = []
    own_name: str | None = None
    last_t = math.nan
    table: dict[str, int] = {}
    nslots = 0
    hyst = conf.hysteresis_time_s
    names = tf.names
    for f in fr:
        name = names[f.own]
        # Daidalus.setOwnshipState: a full reset (all hysteresis) for another ownship, a time
        # in the past, or a gap of more than the hysteresis time.
        if name != own_name or f.time < last_t or f.time - last_t > hyst:
            table = {}
        own_name = name
        last_t = f.time
        rows_own.extend([f.own] * len(f.traffic))
        rows_tr.extend(f.traffic)
        for r in f.traffic:
            key = names[r]
            slot = table.get(key)
            if slot is None:
                slot = table[key] = nslots
                nslots += 1
            slots.append(slot)
    io = np.asarray(rows_own, dtype=np.int64)
    it = np.asarray(rows_tr, dtype=np.int64)
    if tf.latlon:
        # Each row in the ENU plane of its own call's ownship (DAIDALUS projects per call).
        lat0, lon0 = tf.pos[io, 0], tf.pos[io, 1]
        po, vo = enu_project(lat0, lon0, tf.pos[io], tf.vel[io])
        pt, vt = enu_project(lat0, lon0, tf.pos[it], tf.vel[it])
        s, v = po - pt, vo - vt
    else:
        s = tf.pos[io] - tf.pos[it]
        v = tf.vel[io] - tf.vel[it]
    return s, v, io, it, np.asarray(slots, dtype=np.int64), nslots


def compute_alerting(tf: TrafficFile, conf: DaaConf, ownship: str | None = None) -> Alerting:
    """DaidalusAlerting's answers on ``tf`` with ``conf`` (ownship: see
    :func:`aamverify.daa.daafile.frames`)."""
    fr = frames(tf, ownship)
    s, v, io, it, slots, nslots = _pairs(tf, fr, conf)
    lev = np.array([[lv.alerting_time_s, lv.early_alerting_time_s, lv.dthr_m, lv.zthr_m,
                     lv.tthr_s, lv.tcoa_s] for lv in conf.levels], dtype=np.float64)
    corr = conf.corrective_level
    dmod = conf.levels[corr - 1].dthr_m if corr > 0 else math.nan
    levels, tin, met = alerting_kernel(
        np.ascontiguousarray(s), np.ascontiguousarray(v), tf.time[io], slots, nslots, lev,
        conf.lookahead_s, max(conf.alerting_m, 1), max(conf.alerting_n, 1),
        conf.hysteresis_time_s, conf.persistence_time_s, dmod)
    names = tf.names
    return Alerting(conf=conf, time=tf.time[io], ownship=tuple(names[i] for i in io),
                    traffic=tuple(names[i] for i in it), levels=levels, tin=tin, metrics=met)


_JOB: tuple[Sequence[str], Sequence[DaaConf], str | None] = ((), (), None)
"""The files of :func:`alerting_files` while it runs: its forked workers inherit it."""


def _set_job(paths: Sequence[str], confs: Sequence[DaaConf], ownship: str | None) -> None:
    global _JOB
    _JOB = (paths, confs, ownship)


def _file_lines(k: int) -> list[str]:
    paths, confs, ownship = _JOB
    conf = confs[k]
    return csv_lines(compute_alerting(read_daa(paths[k], conf.alerters[0]), conf, ownship))


def alerting_files(paths: Sequence[str], confs: Sequence[DaaConf], ownship: str | None = None,
                   workers: int = 1) -> list[list[str]]:
    """DaidalusAlerting's CSV lines of each traffic file with its configuration, in order.

    With ``workers`` > 1 the first file is done here, which loads the compiled kernel, and
    the others by forked workers that inherit it (a worker would otherwise load it again);
    a bad file's InputError is raised here either way, before any answer is returned."""
    _set_job(paths, confs, ownship)
    try:
        if workers <= 1 or len(paths) < 3:
            return [_file_lines(k) for k in range(len(paths))]
        from aamverify.execution.pool import pool_map  # multiprocessing only when it is used

        first = _file_lines(0)
        rest = pool_map(_file_lines, range(1, len(paths)), min(workers, len(paths) - 1),
                        _set_job, (paths, confs, ownship), chunksize=1)
        with contextlib.closing(rest):
            return [first, *rest]
    finally:
        _set_job((), (), None)


def fm_precision(v: float) -> str:
    """DAIDALUS's FmPrecision (6 decimals, trailing zeros dropped but one; ``infty``)."""
    if math.isinf(v):
        return "infty" if v > 0 else "-infty"
    if math.isnan(v):
        return "NaN"
    text = f"{v:.6f}".rstrip("0")
    return text + "0" if text.endswith(".") else text


def header_lines(conf: DaaConf) -> tuple[str, str]:
    """DaidalusAlerting's two header rows (names, units) for ``conf``."""
    hor, ver, hs, vs = (conf.unit(k) for k in ("hor", "ver", "hs", "vs"))
    names = " Time, Ownship, Traffic, Alerter, Alert Level"
    units = "[s],,,,"
    for level in range(1, conf.max_alert_levels + 1):
        names += f", Time to Volume of Alert({level})"
        units += ", [s]"
    names += (", Horizontal Separation, Vertical Separation, Horizontal Closure Rate, "
              "Vertical Closure Rate, Projected HMD, Projected VMD, Projected TCPA, "
              "Projected DCPA, Projected TCOA, Projected TAUMOD (WCV*)")
    units += (f", [{hor}], [{ver}], [{hs}], [{vs}], [{hor}], [{ver}], [s], [{hor}], [s], "
              f"[s]")
    return names, units


_EXACT_BELOW = 2.0 ** 52
"""|x * 1e6| below this: its rounding to an integer is exact arithmetic (see _decimals)."""


def _decimals(x: np.ndarray) -> np.ndarray:
    """The digits :func:`fm_precision` keeps after the point (1 to 6) for each value of ``x``:
    ``"%.*f" % (k, v)`` is then its text, without formatting ``"%.6f"`` and dropping zeros.

    ``"%.6f"`` writes ``N / 1e6``, N the exact ``v * 1e6`` rounded half to even. The IEEE
    product ``y = v * 1e6`` (1e6 is exact) is within half an ulp of the exact one, so when y
    is more than an ulp away from a half-integer and below 2**52, rint(y) is N; k is 6 less
    N's trailing zeros (at most 5). The rare values this does not settle are formatted;
    infinities and NaN get 6 (their text has no digits)."""
    with np.errstate(invalid="ignore"):
        y = x * 1e6
        ok = np.abs(y) < _EXACT_BELOW  # False for inf and NaN
    y = np.where(ok, y, 0.0)
    ok &= np.abs(y - np.floor(y) - 0.5) > np.abs(np.spacing(y))
    n = np.abs(np.rint(y)).astype(np.int64)
    k = np.full(x.shape, 6, dtype=np.int64)
    for j in range(1, 6):
        k -= n % 10 ** j == 0
    for idx in zip(*np.nonzero(~ok & np.isfinite(x)), strict=True):
        text = f"{x[idx]:.6f}".rstrip("0")
        k[idx] = max(1, len(text) - text.index(".") - 1)
    return k


def _fm_texts(values: np.ndarray) -> list[str]:
    """:func:`fm_precision` of each value of a 1-D array, non-finite ones as Python writes
    them (``inf``, ``nan``: :func:`_infty` makes them DAIDALUS's)."""
    return [f"{v:.{k}f}" for k, v in zip(_decimals(values).tolist(), values.tolist(),
                                          strict=True)]


def _infty(text: str) -> str:
    return text.replace("inf", "infty").replace("nan", "NaN")


def csv_lines(result: Alerting) -> list[str]:
    """DaidalusAlerting's CSV for one result: the two header rows, then one row per
    (time, traffic) aircraft (numbers as :func:`fm_precision`, formatted in bulk)."""
    conf = result.conf
    hor, ver, hs, vs = (conf.unit(k) for k in ("hor", "ver", "hs", "vs"))
    units = (hor, ver, hs, vs, hor, ver, "s", hor)
    met = result.metrics.copy()
    for j, u in enumerate(units):
        if u != "s":
            met[:, j] = to_units(1.0, u) * met[:, j]
    count = len(result.levels)
    if not count:
        return [*header_lines(conf)]
    nlev = len(conf.levels)
    pad = ", " * (conf.max_alert_levels - nlev)
    head = ("%d, " + ", ".join(["%.*f"] * nlev) + pad + ", " + ", ".join(["%.*f"] * 8)
            + ", ")
    # An absent (negative) TCOA or modified tau prints nothing: "%.0s" takes its two items.
    fmts = [head + ", ".join(f) for f in (("%.0s%.0s", "%.0s%.0s"), ("%.0s%.0s", "%.*f"),
                                          ("%.*f", "%.0s%.0s"), ("%.*f", "%.*f"))]
    which = (2 * (met[:, M_TCOA] >= 0) + (met[:, M_TAUMOD] >= 0)).tolist()
    # each number as (digits kept, value): "%.*f"
    vals = np.concatenate([result.tin, met[:, :8], met[:, [M_TCOA, M_TAUMOD]]], axis=1)
    cols = vals.shape[1]
    row = np.empty((count, 1 + 2 * cols), dtype=object)
    row[:, 0] = result.levels
    row[:, 1::2] = _decimals(vals)
    row[:, 2::2] = vals
    nums = _infty("\n".join([fmts[w] % tuple(r) for w, r in zip(which, row.tolist(),
                                                                strict=True)])).split("\n")
    # one text per time (a time has a row per traffic aircraft), told apart by its bits
    bits = np.ascontiguousarray(result.time, dtype=np.float64).view(np.int64).tolist()
    distinct = list(dict.fromkeys(bits))
    texts = _fm_texts(np.array(distinct, dtype=np.int64).view(np.float64))
    text_of = dict(zip(distinct, _infty("\n".join(texts)).split("\n"), strict=True))
    return [*header_lines(conf),
            *(f"{text_of[b]}, {o}, {tr}, 1, {line}" for b, o, tr, line in
              zip(bits, result.ownship, result.traffic, nums, strict=True))]


@dataclass(frozen=True)
class CsvScore:
    """How a computed CSV agrees with DaidalusAlerting's: rows, alert levels exact, and per
    numeric column the rows within :data:`COLUMN_TOLERANCE` and the largest difference."""

    rows: int
    rows_expected: int
    keys_ok: int
    levels_ok: int
    columns: tuple[tuple[str, int, float], ...]
    """(column, rows within tolerance, largest difference) per numeric column."""

    @property
    def all_ok(self) -> bool:
        """Every row present, every level exact and every value within tolerance."""
        n = self.rows_expected
        return (self.rows == n and self.keys_ok == n and self.levels_ok == n
                and all(ok == n for _, ok, _ in self.columns))


def _tolerance(column: str) -> tuple[float, float]:
    base = column.split("(")[0].strip() if column.startswith("Time to Volume") else column
    return COLUMN_TOLERANCE[base]


def compare_csv(got: Sequence[str], expected: Sequence[str], where: str) -> CsvScore:
    """Score computed CSV lines against DaidalusAlerting's (both with their header rows)."""
    if len(expected) < 2 or len(got) < 2:
        raise InputError(f"{where}: a DaidalusAlerting CSV needs its two header rows")
    names = [c.strip() for c in expected[0].split(",")]
    if [c.strip() for c in got[0].split(",")] != names:
        raise InputError(f"{where}: columns differ: allowed DaidalusAlerting's {names}")
    numeric = [i for i, c in enumerate(names)
               if c not in ("Ownship", "Traffic", "Alerter", "Alert Level")]
    exp_rows = [[f.strip() for f in line.split(",")] for line in expected[2:]]
    got_rows = [[f.strip() for f in line.split(",")] for line in got[2:]]
    keys_ok = levels_ok = 0
    ok = dict.fromkeys(numeric, 0)
    worst = dict.fromkeys(numeric, 0.0)
    for g, e in zip(got_rows, exp_rows, strict=False):
        if g[:4] != e[:4]:
            continue
        keys_ok += 1
        levels_ok += g[4] == e[4]
        for i in numeric:
            a, b = g[i], e[i]
            if a == b:
                ok[i] += 1
                continue
            special = ("", "infty", "-infty", "NaN")
            if a in special or b in special:
                worst[i] = math.inf
                continue
            d = abs(float(a) - float(b))
            worst[i] = max(worst[i], d)
            tol_abs, tol_rel = _tolerance(names[i])
            ok[i] += d <= max(tol_abs, tol_rel * abs(float(b))) * (1 + 1e-9)
    cols = tuple((names[i], ok[i], worst[i]) for i in numeric)
    return CsvScore(rows=len(got_rows), rows_expected=len(exp_rows), keys_ok=keys_ok,
                    levels_ok=levels_ok, columns=cols)
