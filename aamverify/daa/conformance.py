"""Conformance files: read encounters, compute DAIDALUS-format answers, score them.

A conformance file (``tests/data/daidalus/dthr-*.jsonl.gz``) has one JSON object per line:
``id``, ``config`` (e.g. ``"dthr-0.66nmi"``), ``ownship`` and ``traffic`` (each
``x_m, y_m, vx_mps, vy_mps``, plus an optional ``id``), and optionally ``expected``. This module
reads and validates such files (one :class:`~aamverify.errors.InputError` naming the line and
what is allowed), computes the ``expected`` structure with the numba kernels, and scores a
result against an expected one with the tolerances of docs/daa.md.
"""

from __future__ import annotations

import gzip
import json
import math
import re
import zlib
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from aamverify.daa.alerting import K, conflict_intervals, hysteresis_init
from aamverify.daa.bands import REGION_NAMES, direction_bands
from aamverify.daa.stateful import band_state_init, stateful_step
from aamverify.daa.wellclear import conflict
from aamverify.errors import InputError

__all__ = [
    "SERIES_KEYS",
    "SERIES_TARGET_PERCENT",
    "STATE_KEYS",
    "TIME_BACKWARDS",
    "Case",
    "Series",
    "Step",
    "CaseScore",
    "compare",
    "compute",
    "compute_series",
    "config_dthr_nmi",
    "fig4_decision",
    "parse_cases",
    "read_cases",
    "read_series",
    "result_line",
    "score_series",
    "series_line",
    "summarize",
]

STATE_KEYS = ("x_m", "y_m", "vx_mps", "vy_mps")
"""Keys of one aircraft state, in the order of a kernel's state row."""
_CONFIG = re.compile(r"dthr-(\d+(?:\.\d+)?)nmi")
EDGE_EXACT_DEG = 1e-3
"""Band edges (and resolutions) agree exactly when within this (deg)."""
EDGE_LOOSE_DEG = 1.0
"""Band edges (and resolutions) agree within tolerance when within this (deg)."""
INTERVAL_S = 1e-3
"""Conflict interval ends agree within this (s)."""
RECOVERY_TIME_S = 0.5
"""Recovery times agree within this (s)."""
RECOVERY_DISTANCE_M = 1e-3
"""Recovery distances agree within this (m)."""
POSITION_BOUND_M = 1e7
"""Largest position coordinate an input may give (m; 10,000 km: any encounter on Earth)."""
SPEED_BOUND_MPS = 1000.0
"""Largest velocity component an input may give (m/s; about Mach 3, far beyond these
aircraft)."""


@dataclass(frozen=True)
class Case:
    """One encounter: ownship and traffic states (rows ``[x, y, vx, vy]``, m and m/s)."""
    line: int
    id: str
    config: str | None
    own: tuple[float, float, float, float]
    traffic: tuple[tuple[float, float, float, float], ...]
    traffic_ids: tuple[str, ...]
    expected: dict[str, Any] | None
    raw: dict[str, Any]

    def arrays(self) -> tuple[np.ndarray, np.ndarray]:
        """The states as the kernels take them: own (4,), traffic (n, 4)."""
        own = np.array(self.own, dtype=np.float64)
        traffic = np.array(self.traffic, dtype=np.float64).reshape(-1, 4)
        return own, np.ascontiguousarray(traffic)


# ------------------------------------------------------------------------------------------
# Reading and validation.


def read_cases(path: str | Path) -> list[Case]:
    """Read and validate a conformance JSONL file (plain or gzipped); InputError names the line
    and the rule."""
    return parse_cases(_read_text(path).splitlines(), str(path))


def _json_lines(lines: Iterable[str], src: str, what: str):
    """``(line number, parsed JSON)`` of every non-blank line; InputError when none."""
    count = 0
    for number, text in enumerate(lines, start=1):
        if not text.strip():
            continue
        try:
            data = json.loads(text)
        except json.JSONDecodeError as exc:
            raise InputError(f"{src} line {number}: not valid JSON ({exc.msg} at column "
                             f"{exc.colno}); allowed one JSON object per line") from None
        except ValueError as exc:  # e.g. an integer too long to convert
            raise InputError(f"{src} line {number}: not allowed ({exc}); allowed one JSON "
                             f"object per line") from None
        count += 1
        yield number, data
    if not count:
        raise InputError(f"{src}: no {what}: allowed one JSON object per line")


def parse_cases(lines: Iterable[str], src: str = "<input>") -> list[Case]:
    """Validate JSON lines (blank lines skipped) into cases."""
    return [_parse_case(data, number, src)
            for number, data in _json_lines(lines, src, "encounters with 'ownship' and "
                                                         "'traffic'")]


def _parse_case(data: Any, number: int, src: str) -> Case:
    where = f"{src} line {number}"
    if not isinstance(data, dict):
        raise InputError(f"{where}: a JSON {type(data).__name__} is not allowed: expected an "
                         f"object with 'ownship' and 'traffic'")
    if "ownship" not in data:
        raise InputError(f"{where}: missing key 'ownship': expected an object with "
                         f"{', '.join(STATE_KEYS)}")
    if "traffic" not in data:
        raise InputError(f"{where}: missing key 'traffic': expected a list of aircraft objects "
                         f"with {', '.join(STATE_KEYS)}")
    own = _state(data["ownship"], f"{where}: ownship")
    if math.hypot(own[2], own[3]) <= 0.0:
        raise InputError(f"{where}: ownship ground speed is 0: allowed > 0 m/s (its track "
                         f"must be defined)")
    traffic_raw = data["traffic"]
    if not isinstance(traffic_raw, list):
        raise InputError(f"{where}: traffic must be a list of aircraft objects, got "
                         f"{type(traffic_raw).__name__}")
    traffic = tuple(_state(t, f"{where}: traffic[{i}]") for i, t in enumerate(traffic_raw))
    ids = tuple(str(t.get("id", f"i{i + 1}")) for i, t in enumerate(traffic_raw))
    config = data.get("config")
    if config is not None and not isinstance(config, str):
        raise InputError(f"{where}: config must be a string like \"dthr-0.66nmi\", got "
                         f"{config!r}")
    expected = data.get("expected")
    if expected is not None and not isinstance(expected, dict):
        raise InputError(f"{where}: expected must be an object or absent, got "
                         f"{type(expected).__name__}")
    return Case(line=number, id=str(data.get("id", f"line{number}")), config=config, own=own,
                traffic=traffic, traffic_ids=ids, expected=expected, raw=data)


def _state(obj: Any, where: str) -> tuple[float, float, float, float]:
    if not isinstance(obj, dict):
        raise InputError(f"{where} must be an object with {', '.join(STATE_KEYS)}, got "
                         f"{type(obj).__name__}")
    values = []
    for key in STATE_KEYS:
        if key not in obj:
            raise InputError(f"{where}: missing key {key!r}: expected a finite number "
                             f"({'m' if key.endswith('_m') else 'm/s'})")
        v = obj[key]
        unit = "m" if key.endswith("_m") else "m/s"
        if isinstance(v, bool) or not isinstance(v, int | float) or (
                isinstance(v, float) and not math.isfinite(v)):
            raise InputError(f"{where}: {key} = {json.dumps(v)[:40]} is not allowed: expected a "
                             f"finite number ({unit})")
        bound = POSITION_BOUND_M if unit == "m" else SPEED_BOUND_MPS
        if abs(v) > bound:  # exact for ints of any size, so none overflows a float below
            raise InputError(f"{where}: {key} = {json.dumps(v)[:40]} is out of range: allowed "
                             f"|{key}| <= {bound:g} {unit}")
        values.append(float(v))
    return values[0], values[1], values[2], values[3]


def config_dthr_nmi(case: Case | Series) -> float | None:
    """The DTHR a case's ``config`` names (``"dthr-0.66nmi"`` -> 0.66), None without one."""
    if case.config is None:
        return None
    m = _CONFIG.fullmatch(case.config)
    if not m:
        raise InputError(f"line {case.line}: config {case.config!r} is not allowed: expected "
                         f"\"dthr-<nmi>nmi\", e.g. \"dthr-0.66nmi\"")
    return float(m.group(1))


# ------------------------------------------------------------------------------------------
# Computing.


def _num(x: float) -> float | str:
    if math.isinf(x):
        return "inf" if x > 0 else "-inf"
    return round(float(x), 6)


def compute(case: Case, p: np.ndarray) -> dict[str, Any]:
    """DAIDALUS-format answer for one case with parameter vector ``p`` (stateless alerting)."""
    own, traffic = case.arrays()
    b = direction_bands(own, traffic, p)
    rec = None
    if b.recovery is not None:
        rec = {"time_s": _num(b.recovery.time_s),
               "horizontal_distance_m": _num(b.recovery.horizontal_distance_m),
               "n_factor": b.recovery.n_factor}
    return {
        "alert_levels": list(b.levels),
        "corrective_conflict_interval_s": [
            None if iv is None else [round(iv[0], 6), round(iv[1], 6)] for iv in b.intervals],
        "direction_bands_deg": [[round(lo, 6), round(hi, 6), r] for lo, hi, r in b.bands],
        "resolution_deg": {"right": None if b.right_deg is None else _num(b.right_deg),
                           "left": None if b.left_deg is None else _num(b.left_deg)},
        "recovery": rec,
    }


def result_line(case: Case, result: dict[str, Any]) -> str:
    """One output line: the case's input with ``expected`` set to ``result``."""
    out = {k: v for k, v in case.raw.items() if k != "expected"}
    out["expected"] = result
    return json.dumps(out, separators=(",", ":"))


# ------------------------------------------------------------------------------------------
# Scoring.


@dataclass(frozen=True)
class CaseScore:
    """How one result compares with DAIDALUS' expected answer."""
    id: str
    levels: bool
    intervals: bool
    bands_exact: bool
    bands: bool
    resolutions_exact: bool
    resolutions: bool
    recovery: bool

    @property
    def all_ok(self) -> bool:
        return self.levels and self.intervals and self.bands and self.resolutions \
            and self.recovery


def _angle_diff(a: float, b: float) -> float:
    d = abs(a - b) % 360.0
    return min(d, 360.0 - d)


def _region_at(bands: Sequence[Sequence[Any]], x: float) -> str:
    for lo, hi, region in bands:
        if lo <= x < hi:
            return region
    return bands[-1][2]


def _edges(bands: Sequence[Sequence[Any]]) -> list[float]:
    """Where the region changes (between neighbours, and across 0/360)."""
    out = [b[0] for a, b in zip(bands, bands[1:], strict=False) if a[2] != b[2]]
    if bands and bands[0][2] != bands[-1][2]:
        out.append(0.0)
    return out


def _bands_match(a: Sequence[Sequence[Any]], b: Sequence[Sequence[Any]],
                 tol: float) -> bool:
    """Same regions everywhere except within ``tol`` degrees of a region change, and every
    region change of each near one of the other."""
    ea, eb = _edges(a), _edges(b)
    if any(all(_angle_diff(x, y) > tol for y in eb) for x in ea):
        return False
    if any(all(_angle_diff(x, y) > tol for y in ea) for x in eb):
        return False
    edges = ea + eb
    for i in range(int(360 / 0.05)):
        x = i * 0.05
        if all(_angle_diff(x, e) > tol for e in edges) and _region_at(a, x) != _region_at(b, x):
            return False
    return True


def _bands_exact(a: Sequence[Sequence[Any]], b: Sequence[Sequence[Any]]) -> bool:
    return len(a) == len(b) and all(
        abs(x[0] - y[0]) <= EDGE_EXACT_DEG and abs(x[1] - y[1]) <= EDGE_EXACT_DEG
        and x[2] == y[2] for x, y in zip(a, b, strict=True))


def _value_match(a: Any, b: Any, tol: float) -> bool:
    if isinstance(a, int | float) and isinstance(b, int | float):
        return _angle_diff(float(a), float(b)) <= tol
    return a == b


def _recovery_match(a: Any, b: Any) -> bool:
    if a is None or b is None:
        return a is None and b is None
    if a.get("n_factor") != b.get("n_factor"):
        return False
    ta, tb = a.get("time_s"), b.get("time_s")
    da, db = a.get("horizontal_distance_m"), b.get("horizontal_distance_m")
    if isinstance(ta, str) or isinstance(tb, str):
        return ta == tb and da == db
    return abs(ta - tb) <= RECOVERY_TIME_S and abs(da - db) <= RECOVERY_DISTANCE_M


def _intervals_match(a: Sequence[Any], b: Sequence[Any]) -> bool:
    if len(a) != len(b):
        return False
    for x, y in zip(a, b, strict=True):
        if x is None or y is None:
            if not (x is None and y is None):
                return False
        elif abs(x[0] - y[0]) > INTERVAL_S or abs(x[1] - y[1]) > INTERVAL_S:
            return False
    return True


def compare(case_id: str, got: dict[str, Any], expected: dict[str, Any]) -> CaseScore:
    """Score ``got`` against ``expected`` with the tolerances of docs/daa.md."""
    gb, eb = got["direction_bands_deg"], expected["direction_bands_deg"]
    gr, er = got["resolution_deg"], expected["resolution_deg"]
    return CaseScore(
        id=case_id,
        levels=list(got["alert_levels"]) == list(expected["alert_levels"]),
        intervals=_intervals_match(got["corrective_conflict_interval_s"],
                                   expected["corrective_conflict_interval_s"]),
        bands_exact=_bands_exact(gb, eb),
        bands=_bands_exact(gb, eb) or _bands_match(gb, eb, EDGE_LOOSE_DEG),
        resolutions_exact=all(_value_match(gr[s], er[s], EDGE_EXACT_DEG)
                              for s in ("right", "left")),
        resolutions=all(_value_match(gr[s], er[s], EDGE_LOOSE_DEG) for s in ("right", "left")),
        recovery=_recovery_match(got["recovery"], expected["recovery"]),
    )


def summarize(scores: Sequence[CaseScore]) -> dict[str, Any]:
    """Counts and percentages per criterion, and the ids that miss each one."""
    n = len(scores)
    out: dict[str, Any] = {"cases": n}
    for key in ("levels", "intervals", "bands_exact", "bands", "resolutions_exact",
                "resolutions", "recovery", "all_ok"):
        good = [s for s in scores if getattr(s, key)]
        out[key] = {"ok": len(good), "percent": round(100.0 * len(good) / n, 3) if n else 0.0,
                    "misses": [s.id for s in scores if not getattr(s, key)]}
    return out


# ------------------------------------------------------------------------------------------
# Stateful series (hysteresis-*.jsonl.gz): one ownship's DAIDALUS over time.

SERIES_KEYS = ("alert_levels", "corrective_conflict_interval_s", "direction_bands_deg",
               "resolution_deg", "recovery")
"""Keys of a series step's ``expected`` that are graded."""


@dataclass(frozen=True)
class Step:
    """One call of a series: time, ownship, traffic (with ids) and DAIDALUS's answer."""
    time_s: float
    own_id: str
    own: tuple[float, float, float, float]
    traffic: tuple[tuple[float, float, float, float], ...]
    traffic_ids: tuple[str, ...]
    expected: dict[str, Any] | None
    raw: dict[str, Any]


@dataclass(frozen=True)
class Series:
    """The successive calls one ownship's DAIDALUS object received."""
    line: int
    name: str
    config: str | None
    steps: tuple[Step, ...]
    raw: dict[str, Any]


def _read_text(path: str | Path) -> str:
    src = str(path)
    try:
        data = Path(path).read_bytes()
    except FileNotFoundError:
        raise InputError(f"{src}: no such input file") from None
    except IsADirectoryError:
        raise InputError(f"{src}: is a folder, not a JSON-lines input file") from None
    except OSError as exc:
        raise InputError(f"{src}: cannot read the input file ({exc.strerror})") from None
    if data[:2] == b"\x1f\x8b":

        try:
            data = gzip.decompress(data)
        except (OSError, EOFError, zlib.error):
            raise InputError(f"{src}: a damaged gzip file; allowed plain or gzipped "
                             f"JSON lines") from None
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError:
        raise InputError(f"{src}: not UTF-8 text; allowed plain or gzipped JSON lines") from None


TIME_BACKWARDS = ("error", "reset")
"""What a series whose ``time_s`` decreases gets: one InputError (the default), or DAIDALUS's
full reset at that call (its memory assumes time moves forward; DAIDALUS's own hand-made series
``hand/time-backwards-reset`` plays one)."""


def read_series(path: str | Path, time_backwards: str = "error") -> list[Series]:
    """Read and validate a stateful conformance file (plain or gzipped JSON lines).

    A step whose ``time_s`` is earlier than the previous step's is one InputError unless
    ``time_backwards`` is ``"reset"`` (:data:`TIME_BACKWARDS`)."""
    if time_backwards not in TIME_BACKWARDS:
        raise InputError(f"--time-backwards {time_backwards!r}: allowed "
                         f"{', '.join(TIME_BACKWARDS)}")
    src = str(path)
    return [_parse_series(data, number, src, time_backwards == "reset")
            for number, data in _json_lines(_read_text(path).splitlines(), src,
                                            "series with 'series' and 'steps'")]


def _parse_series(data: Any, number: int, src: str, backwards_ok: bool = False) -> Series:
    where = f"{src} line {number}"
    if not isinstance(data, dict) or not isinstance(data.get("steps"), list) \
            or not data["steps"]:
        raise InputError(f"{where}: expected an object with a non-empty list 'steps' (a "
                         f"stateful series; for single encounters use --input)")
    config = data.get("config")
    if config is not None and not isinstance(config, str):
        raise InputError(f"{where}: config must be a string like \"dthr-0.66nmi\", got "
                         f"{config!r}")
    steps: list[Step] = []
    own_id = None
    for k, st in enumerate(data["steps"]):
        at = f"{where}: steps[{k}]"
        if not isinstance(st, dict):
            raise InputError(f"{at} must be an object with time_s, ownship and traffic")
        t = st.get("time_s")
        if isinstance(t, bool) or not isinstance(t, int | float) or not math.isfinite(t) \
                or abs(t) > 1e9:
            raise InputError(f"{at}: time_s = {json.dumps(t)} is not allowed: expected a "
                             f"finite number of seconds (|t| <= 1e9)")
        if steps and t < steps[-1].time_s and not backwards_ok:
            raise InputError(f"{at}: time_s = {t:g} s comes after {steps[-1].time_s:g} s: "
                             f"DAIDALUS's memory assumes time moves forward: allowed time_s "
                             f"that never decreases (or --time-backwards reset: a full reset "
                             f"there, as DAIDALUS does)")
        if "ownship" not in st or "traffic" not in st:
            raise InputError(f"{at}: expected keys 'ownship' and 'traffic'")
        own = _state(st["ownship"], f"{at}: ownship")
        if math.hypot(own[2], own[3]) <= 0.0:
            raise InputError(f"{at}: ownship ground speed is 0: allowed > 0 m/s (its track "
                             f"must be defined)")
        oid = str(st["ownship"].get("id", own_id or "ownship"))
        own_id = oid
        if not isinstance(st["traffic"], list):
            raise InputError(f"{at}: traffic must be a list of aircraft objects")
        traffic = tuple(_state(a, f"{at}: traffic[{i}]") for i, a in enumerate(st["traffic"]))
        ids = tuple(str(a.get("id", f"i{i + 1}")) for i, a in enumerate(st["traffic"]))
        if len(set(ids)) != len(ids):
            raise InputError(f"{at}: traffic ids repeat ({', '.join(ids)}): allowed distinct "
                             f"ids, one per intruder")
        expected = st.get("expected")
        if expected is not None and (
                not isinstance(expected, dict) or any(k2 not in expected for k2 in SERIES_KEYS)):
            raise InputError(f"{at}: expected must be an object with "
                             f"{', '.join(SERIES_KEYS)}")
        steps.append(Step(float(t), oid, own, traffic, ids, expected, st))
    name = str(data.get("series", f"line{number}"))
    return Series(line=number, name=name, config=config, steps=tuple(steps), raw=data)


def _deg(x: float) -> float | str | None:
    if math.isnan(x):
        return None
    return _num(math.degrees(x)) if math.isfinite(x) else _num(x)


def fig4_decision(levels: Sequence[int], right: float, left: float) -> str:
    """The paper's Fig. 4 rule: right if alerted and a right resolution exists, else left,
    else hold; resume below level 2 (angles in any unit; NaN / inf mean none)."""
    if max(levels, default=0) < 2:
        return "resume"
    if math.isfinite(right):
        return "right"
    if math.isfinite(left):
        return "left"
    return "hold"


def compute_series(series: Series, p: np.ndarray) -> list[dict[str, Any]]:
    """DAIDALUS-format answers of one series played through one stateful DAA object."""
    scal, edges = band_state_init()
    rows_of: dict[str, int] = {}
    alert = np.empty((0, K))
    own_id = None
    out = []
    for step in series.steps:
        if own_id is not None and step.own_id != own_id:
            rows_of, alert = {}, np.empty((0, K))
            scal, edges = band_state_init()
        own_id = step.own_id
        for tid in step.traffic_ids:
            if tid not in rows_of:
                rows_of[tid] = len(rows_of)
                alert = np.vstack([alert, hysteresis_init(1)])
        rows = np.array([rows_of[tid] for tid in step.traffic_ids], dtype=np.int64)
        own = np.array(step.own, dtype=np.float64)
        traffic = np.ascontiguousarray(np.array(step.traffic, dtype=np.float64).reshape(-1, 4))
        (levels, lo, hi, rg, res_r, res_l, raw_r, raw_l, pref, recovery, rtime, rdist,
         nfactor) = stateful_step(alert, rows, scal, edges, own, traffic, step.time_s, p)
        iv = conflict_intervals(own, traffic, p)
        rec = None
        if recovery:
            rec = {"time_s": _num(rtime), "horizontal_distance_m": _num(rdist),
                   "n_factor": int(nfactor)}
        lv = [int(v) for v in levels]
        out.append({
            "alert_levels": lv,
            "corrective_conflict_interval_s": [
                [round(float(a), 6), round(float(b), 6)] if conflict(a, b) else None
                for a, b in iv],
            "direction_bands_deg": [[round(math.degrees(a), 6), round(math.degrees(b), 6),
                                     REGION_NAMES[int(r)]] for a, b, r in zip(lo, hi, rg,
                                                                              strict=True)],
            "resolution_deg": {"right": _deg(res_r), "left": _deg(res_l)},
            "raw_resolution_deg": {"right": _deg(raw_r), "left": _deg(raw_l)},
            "preferred_right": bool(pref),
            "recovery": rec,
            "decision": fig4_decision(lv, res_r, res_l),
        })
    return out


SERIES_TARGET_PERCENT = 99.5
"""Share of steps that bands, resolutions and recovery must match (alerts: all of them)."""


def series_line(series: Series, results: Sequence[dict[str, Any]]) -> str:
    """One output line: the series with each step's ``expected`` (and ``decision``) set."""
    out = {k: v for k, v in series.raw.items() if k != "steps"}
    steps = []
    for step, r in zip(series.steps, results, strict=True):
        st = {k: v for k, v in step.raw.items() if k not in ("expected", "decision")}
        st["expected"] = {k: v for k, v in r.items() if k != "decision"}
        st["decision"] = r["decision"]
        steps.append(st)
    out["steps"] = steps
    return json.dumps(out, separators=(",", ":"))


def score_series(series: Sequence[Series],
                 results: Sequence[Sequence[dict[str, Any]]]) -> dict[str, Any]:
    """Per-step grading of docs/daa.md (alerts exact; bands and resolutions within 1e-3 deg;
    recovery), with the series that miss each criterion and the conformance verdict."""
    keys = ("levels", "bands", "resolutions", "recovery", "decision")
    ok = dict.fromkeys(keys, 0)
    misses: dict[str, list[str]] = {k: [] for k in keys}
    steps = 0
    for s, res in zip(series, results, strict=True):
        for k, (step, r) in enumerate(zip(s.steps, res, strict=True)):
            if step.expected is None:
                continue
            steps += 1
            e = step.expected
            c = compare(f"{s.name}#{k}", r, e)
            got = {"levels": c.levels, "bands": c.bands_exact,
                   "resolutions": c.resolutions_exact, "recovery": c.recovery,
                   "decision": r["decision"] == step.raw.get("decision", r["decision"])}
            for key, good in got.items():
                if good:
                    ok[key] += 1
                elif f"{s.name}" not in misses[key]:
                    misses[key].append(s.name)
    out: dict[str, Any] = {"steps": steps}
    for key in keys:
        out[key] = {"ok": ok[key],
                    "percent": round(100.0 * ok[key] / steps, 3) if steps else 0.0,
                    "misses": misses[key]}
    out["conformant"] = bool(steps) and ok["levels"] == steps and all(
        100.0 * ok[k] / steps >= SERIES_TARGET_PERCENT for k in ("bands", "resolutions",
                                                                 "recovery"))
    return out
