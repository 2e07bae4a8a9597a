"""Kinematic direction (track) bands, recovery bands and resolutions, as numba kernels.

The semantics are DAIDALUS v2.0.4's (DaidalusIntegerBands, DaidalusRealBands, DaidalusDirBands,
ColorValue, BandsRange, BandsHysteresis) in the horizontal plane, see docs/daa.md:

* Tracks are examined on a *lattice* relative to the current track: offsets ``o = -maxk ... maxk``
  steps (negative = left, counter-clockwise), ``maxk = 180`` for 1 deg steps, so that offset
  +-180 is the same track. Offset ``o`` is reached after ``|o| * step / omega`` seconds of a
  constant-radius turn (radius ``gs / omega``), then flown straight.
* For one intruder a lattice track is *free* when the straight continuation has no conflict over
  ``[t_k, min(lookahead, T_h + t_k)]`` and it lies before the first lattice step whose
  continuation is already in loss of well-clear. A free interval of one lattice point is dropped,
  so what matters is which *gaps* between neighbouring lattice points are free: a gap is free
  when both of its ends are. A region's free gaps are those free for all of its aircraft.
* The result is one region per gap (``NONE``, ``MID``, ``NEAR``, ``RECOVERY``), turned into
  ranges over [0, 2 pi) and the resolutions right/left.

Region codes follow DAIDALUS' order: ``NONE`` 0, ``FAR`` 1, ``MID`` 2, ``NEAR`` 3,
``RECOVERY`` 4.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit

from aamverify.daa.alerting import alert_levels_raw, conflict_intervals
from aamverify.daa.params import (
    P_ALERT2,
    P_ALERT3,
    P_CA_FACTOR,
    P_DTHR,
    P_EARLY2,
    P_EARLY3,
    P_LOOKAHEAD,
    P_MAX_RIGHT,
    P_MIN_H_RECOVERY,
    P_MIN_V_RECOVERY,
    P_NMAC,
    P_NMAC_V,
    P_REC_RESOLUTION,
    P_REC_STABILITY,
    P_STEP,
    P_TTHR,
    P_TURN_RATE,
)
from aamverify.daa.wellclear import (
    PRECISION5,
    almost_equals,
    almost_equals_ulps,
    conflict,
    conflict_before,
)

__all__ = [
    "FAR",
    "DirectionBands",
    "Recovery",
    "direction_bands",
    "MID",
    "NEAR",
    "NONE",
    "RECOVERY",
    "REGION_NAMES",
    "band_gaps",
    "bands_core",
    "current_track_clear",
    "may_band",
    "ranges_from_gaps",
    "resolution_indices",
    "resolutions_from_ranges",
]

NONE, FAR, MID, NEAR, RECOVERY = 0, 1, 2, 3, 4
REGION_NAMES = ("NONE", "FAR", "MID", "NEAR", "RECOVERY")
_WCV, _CYL = 0, 1
TWO_PI = 2.0 * math.pi


# ------------------------------------------------------------------------------------------
# The lattice of candidate tracks and the relative states along it.


@njit(cache=True)
def _track(vx: float, vy: float) -> float:
    """Track angle in [0, 2 pi), clockwise from North."""
    a = math.atan2(vx, vy)
    if a < 0.0:
        a += TWO_PI
    if a >= TWO_PI:
        a -= TWO_PI
    return a


@njit(cache=True)
def _maxk(p: np.ndarray) -> int:
    """Lattice steps on each side (DaidalusRealBands.maxup for circular bands)."""
    step = p[P_STEP]
    k = int(math.ceil(p[P_MAX_RIGHT] / step))
    if k * step > math.pi and not almost_equals(k * step, math.pi):
        k -= 1
    return k


def _turn_table_py(step: float, maxk: int) -> np.ndarray:
    """cos and sin of 0 ... maxk lattice steps (shape (2, maxk + 1)) by rotation, exact trig
    every 16 steps: what :func:`_lattice` uses, in the same operations."""
    tab = np.empty((2, maxk + 1), dtype=np.float64)
    cd, sd = math.cos(step), math.sin(step)
    ck, sk = 1.0, 0.0
    tab[0, 0], tab[1, 0] = ck, sk
    for k in range(1, maxk + 1):
        if k % 16 == 0:
            ck, sk = math.cos(k * step), math.sin(k * step)
        else:
            ck, sk = ck * cd - sk * sd, sk * cd + ck * sd
        tab[0, k], tab[1, k] = ck, sk
    return tab


_turn_table = njit(cache=True)(_turn_table_py)
_TABLE_STEP = math.radians(1.0)
_TABLE = _turn_table_py(_TABLE_STEP, 180)
"""The table of the usual 1 deg step, made once (a constant of the compiled kernels)."""


@njit(cache=True)
def _lattice(own: np.ndarray, p: np.ndarray, maxk: int) -> tuple[np.ndarray, np.ndarray]:
    """Ownship states along the lattice: columns ``[x0, y0, vx, vy]`` (shape (4, points)) of the
    straight continuation from each turn point, projected back to time 0 (``s - t_k v``), and
    the turn times t_k."""
    n = 2 * maxk + 1
    out = np.empty((4, n), dtype=np.float64)
    tsk = np.empty(n, dtype=np.float64)
    step = p[P_STEP]
    if step == _TABLE_STEP and maxk < _TABLE.shape[1]:
        _fill_lattice(out, tsk, own, p, maxk, _TABLE)
    else:
        _fill_lattice(out, tsk, own, p, maxk, _turn_table(step, maxk))
    return out, tsk


@njit(cache=True)
def _fill_lattice(out: np.ndarray, tsk: np.ndarray, own: np.ndarray, p: np.ndarray, maxk: int,
                  tab: np.ndarray) -> None:
    x0, y0, vx0, vy0 = own[0], own[1], own[2], own[3]
    gs = math.sqrt(vx0 * vx0 + vy0 * vy0)
    trk = _track(vx0, vy0)
    step = p[P_STEP]
    omega = p[P_TURN_RATE]
    radius = gs / omega
    tstep = step / omega
    ct, st = math.cos(trk), math.sin(trk)
    out[0, maxk], out[1, maxk], out[2, maxk], out[3, maxk] = x0, y0, vx0, vy0
    tsk[maxk] = 0.0
    for k in range(1, maxk + 1):
        ck, sk = tab[0, k], tab[1, k]
        t = k * tstep
        for side in (1, -1):
            cth = ct * ck - side * st * sk
            sth = st * ck + side * ct * sk
            x = x0 + side * radius * (ct - cth)
            y = y0 + side * radius * (sth - st)
            vx = gs * sth
            vy = gs * cth
            i = maxk + side * k
            out[0, i] = x - t * vx
            out[1, i] = y - t * vy
            out[2, i] = vx
            out[3, i] = vy
            tsk[i] = t


@njit(cache=True)
def _relative(lat: np.ndarray, traffic: np.ndarray) -> np.ndarray:
    """Relative states ``own(lattice) - intruder``: ``rel[a, c, i]`` for intruder a, component
    c of ``[sx, sy, vx, vy]`` and lattice point i (shape (intruders, 4, points))."""
    n = traffic.shape[0]
    m = lat.shape[1]
    rel = np.empty((n, 4, m), dtype=np.float64)
    for a in range(n):
        for c in range(4):
            for i in range(m):
                rel[a, c, i] = lat[c, i] - traffic[a, c]
    return rel


# ------------------------------------------------------------------------------------------
# Violation intervals of the straight continuations, once per lattice point.
#
# For straight relative motion the set of times in loss is one interval [E, X] of the whole
# time line (WCV_TAUMOD: E the first root of |s+tv|^2 + TTHR (s+tv).v = DTHR^2, X the exit of
# the DTHR circle; cylinder: entry and exit of the circle). DAIDALUS' detection over a window
# [b, t] is that interval clipped to the window, so it is computed once per intruder and
# lattice point and every window query below is a comparison.

_EMPTY = (math.inf, -math.inf)


@njit(cache=True)
def _wcv_line(sx: float, sy: float, vx: float, vy: float, d: float,
              tthr: float) -> tuple[float, float]:
    """[E, X] of WCV_TAUMOD loss for the straight relative motion (s, v) at time 0."""
    a = vx * vx + vy * vy
    sqs = sx * sx + sy * sy
    sqd = d * d
    if almost_equals(a, 0.0):
        return (-math.inf, math.inf) if sqs <= sqd else _EMPTY
    delta = sqd * a - (sx * vy - sy * vx) ** 2
    if delta < 0.0:
        return _EMPTY
    sdotv = sx * vx + sy * vy
    b = 2.0 * sdotv + tthr * a
    c = sqs + tthr * sdotv - sqd
    discr = b * b - 4.0 * a * c
    if discr < 0.0:
        return _EMPTY
    return (-b - math.sqrt(discr)) / (2.0 * a), (-sdotv + math.sqrt(delta)) / a


@njit(cache=True)
def _cylinder_line(sx: float, sy: float, vx: float, vy: float, d: float) -> tuple[float, float]:
    """[E, X] inside the cylinder of radius d (strictly) for the straight relative motion."""
    a = vx * vx + vy * vy
    sqs = sx * sx + sy * sy
    if almost_equals(a, 0.0):
        if sqs < d * d and not almost_equals(sqs, d * d):
            return -math.inf, math.inf
        return _EMPTY
    delta = d * d * a - (sx * vy - sy * vx) ** 2
    if delta <= 0.0:
        return _EMPTY
    sdotv = sx * vx + sy * vy
    root = math.sqrt(delta)
    return (-sdotv - root) / a, (-sdotv + root) / a


@njit(cache=True, inline="always")
def _wcv_terms(sx: float, sy: float, vx: float, vy: float, sqd: float,
               tthr: float) -> tuple[float, float, float, float, float]:
    """The terms of the well-clear line of one relative state (``sqd`` = DTHR²): |v|², the
    cylinder's discriminant, s·v, and the TCPA quadratic's linear term and discriminant."""
    aa = vx * vx + vy * vy
    delta = sqd * aa - (sx * vy - sy * vx) ** 2
    sdotv = sx * vx + sy * vy
    bq = 2.0 * sdotv + tthr * aa
    cq = sx * sx + sy * sy + tthr * sdotv - sqd
    return aa, delta, sdotv, bq, bq * bq - 4.0 * aa * cq


@njit(cache=True, error_model="numpy")
def _wcv_lines(rel: np.ndarray, d: float, tthr: float) -> tuple[np.ndarray, np.ndarray]:
    """[E, X] of :func:`_wcv_line` for every intruder and lattice point of ``rel``
    (:func:`_relative`): the general formula in a branch-free loop that vectorises, then the
    rare points without relative motion redone by :func:`_wcv_line`. Division by zero gives
    inf or NaN there (``error_model="numpy"``) before it is overwritten."""
    n, m = rel.shape[0], rel.shape[2]
    e = np.empty((n, m), dtype=np.float64)
    x = np.empty((n, m), dtype=np.float64)
    sqd = d * d
    still = False
    for a in range(n):
        r = rel[a]
        for i in range(m):
            sx, sy, vx, vy = r[0, i], r[1, i], r[2, i], r[3, i]
            aa, delta, sdotv, bq, discr = _wcv_terms(sx, sy, vx, vy, sqd, tthr)
            ei = (-bq - math.sqrt(discr)) / (2.0 * aa)
            xi = (-sdotv + math.sqrt(delta)) / aa
            none = (delta < 0.0) | (discr < 0.0)
            e[a, i] = math.inf if none else ei
            x[a, i] = -math.inf if none else xi
            still |= aa < 1e-200
    if still:  # (almost) no relative motion: the general formula handles the rest
        for a in range(n):
            for i in range(m):
                vx, vy = rel[a, 2, i], rel[a, 3, i]
                if vx * vx + vy * vy < 1e-200:
                    e[a, i], x[a, i] = _wcv_line(rel[a, 0, i], rel[a, 1, i], vx, vy, d, tthr)
    return e, x


@njit(cache=True, error_model="numpy")
def _wcv_lines_of(lat: np.ndarray, traffic: np.ndarray, d: float,
                  tthr: float) -> tuple[np.ndarray, np.ndarray]:
    """:func:`_wcv_lines` of ``_relative(lat, traffic)``, the relative states formed on the
    fly: a vectorised pass finds the points whose line meets the loss volume (the others get
    the empty interval, as there), and only those take the square roots and divisions."""
    n, m = traffic.shape[0], lat.shape[1]
    e = np.empty((n, m), dtype=np.float64)
    x = np.empty((n, m), dtype=np.float64)
    hit = np.empty(m, dtype=np.int64)
    sqd = d * d
    still = False
    for a in range(n):
        tx, ty, tvx, tvy = traffic[a, 0], traffic[a, 1], traffic[a, 2], traffic[a, 3]
        c = 0
        for i in range(m):
            sx, sy = lat[0, i] - tx, lat[1, i] - ty
            vx, vy = lat[2, i] - tvx, lat[3, i] - tvy
            aa, delta, sdotv, bq, discr = _wcv_terms(sx, sy, vx, vy, sqd, tthr)
            e[a, i] = math.inf
            x[a, i] = -math.inf
            hit[c] = i
            c += not ((delta < 0.0) | (discr < 0.0))
            still |= aa < 1e-200
        for q in range(c):
            i = hit[q]
            sx, sy = lat[0, i] - tx, lat[1, i] - ty
            vx, vy = lat[2, i] - tvx, lat[3, i] - tvy
            aa, delta, sdotv, bq, discr = _wcv_terms(sx, sy, vx, vy, sqd, tthr)
            e[a, i] = (-bq - math.sqrt(discr)) / (2.0 * aa)
            x[a, i] = (-sdotv + math.sqrt(delta)) / aa
    if still:  # (almost) no relative motion: the general formula handles the rest
        for a in range(n):
            for i in range(m):
                sx, sy = lat[0, i] - traffic[a, 0], lat[1, i] - traffic[a, 1]
                vx, vy = lat[2, i] - traffic[a, 2], lat[3, i] - traffic[a, 3]
                if vx * vx + vy * vy < 1e-200:
                    e[a, i], x[a, i] = _wcv_line(sx, sy, vx, vy, d, tthr)
    return e, x


@njit(cache=True, error_model="numpy")
def _cylinder_lines(rel: np.ndarray, d: float, e: np.ndarray, x: np.ndarray) -> None:
    """[E, X] of :func:`_cylinder_line` for every intruder and lattice point, into e and x
    (vectorised like :func:`_wcv_lines`; only the points whose line enters the cylinder take
    the square root and the divisions, as in :func:`_wcv_lines_of`)."""
    n, m = rel.shape[0], rel.shape[2]
    hit = np.empty(m, dtype=np.int64)
    sqd = d * d
    still = False
    for a in range(n):
        r = rel[a]
        c = 0
        for i in range(m):
            sx, sy, vx, vy = r[0, i], r[1, i], r[2, i], r[3, i]
            aa = vx * vx + vy * vy
            delta = sqd * aa - (sx * vy - sy * vx) ** 2
            e[a, i] = math.inf
            x[a, i] = -math.inf
            hit[c] = i
            c += not (delta <= 0.0)
            still |= aa < 1e-200
        for q in range(c):
            i = hit[q]
            sx, sy, vx, vy = r[0, i], r[1, i], r[2, i], r[3, i]
            aa = vx * vx + vy * vy
            delta = sqd * aa - (sx * vy - sy * vx) ** 2
            sdotv = sx * vx + sy * vy
            root = math.sqrt(delta)
            e[a, i] = (-sdotv - root) / aa
            x[a, i] = (-sdotv + root) / aa
    if still:
        for a in range(n):
            for i in range(m):
                vx, vy = rel[a, 2, i], rel[a, 3, i]
                if vx * vx + vy * vy < 1e-200:
                    e[a, i], x[a, i] = _cylinder_line(rel[a, 0, i], rel[a, 1, i], vx, vy, d)


@njit(cache=True, inline="always")
def _conflict_window(e: float, x: float, b: float, t: float) -> bool:
    """Conflict between b and t (Detection3D.conflictWithTrafficState): when b and t are
    (almost) equal, a conflict over [b, b + 1] that starts at b."""
    if almost_equals(b, t):
        tin = max(b, e)
        return conflict(tin, min(b + 1.0, x)) and almost_equals(tin, b)
    if b > t:
        return False
    return conflict(max(b, e), min(t, x))


@njit(cache=True, inline="always")
def _los_at(e: float, x: float, tsk: float, tstep: float, lookahead: float) -> bool:
    """The straight continuation from turn point k is in loss during the next step, i.e. in
    conflict over [t_k, t_k + step time] (DAIDALUS v2.0.4 LOS_at)."""
    if tsk >= lookahead:
        return False
    return _conflict_window(e, x, tsk, tsk + tstep)


@njit(cache=True, inline="always")
def _cd_future(e: float, x: float, b: float, t: float, tsk: float, lookahead: float) -> bool:
    """Conflict of the straight continuation over [max(b, t_k), min(lookahead, t)]
    (DaidalusIntegerBands.CD_future_traj)."""
    t = min(lookahead, t)
    if tsk > t or b > t:
        return False
    return _conflict_window(e, x, max(b, tsk), t)


# ------------------------------------------------------------------------------------------
# One intruder: which lattice points are free; a region: which gaps.


@njit(cache=True)
def _examined(ce: np.ndarray, cx: np.ndarray, re: np.ndarray, rx: np.ndarray, a: int,
              use_rec: bool, tsk: np.ndarray, maxk: int, tstep: float, b: float,
              lookahead: float, side: int) -> int:
    """Steps examined on one side by :func:`_free_points`: ``k < bsi`` (the first step whose
    continuation is already in loss, from the recovery cylinder over [0, b] with ``use_rec``,
    then the conflict detector from b on)."""
    first_k = int(math.ceil(b / tstep))
    last_k = min(int(math.floor(lookahead / tstep)), maxk)
    last_k2 = min(int(math.floor(b / tstep)), maxk)
    los_init = maxk + 1
    if use_rec:
        for k in range(0, last_k2 + 1):
            i = maxk + side * k
            if _los_at(re[a, i], rx[a, i], tsk[i], tstep, lookahead):
                los_init = k
                break
    los = maxk + 1
    for k in range(first_k, min(last_k, los_init - 1) + 1):
        i = maxk + side * k
        if _los_at(ce[a, i], cx[a, i], tsk[i], tstep, lookahead):
            los = k
            break
    return min(los_init, los)


@njit(cache=True)
def _free_points(free: np.ndarray, ce: np.ndarray, cx: np.ndarray, re: np.ndarray,
                 rx: np.ndarray, a: int, use_rec: bool, tsk: np.ndarray, maxk: int,
                 tstep: float, b: float, th: float, lookahead: float) -> None:
    """Free lattice points for intruder ``a`` (kinematic_bands_combine before interval
    conversion): conflict detector intervals ``ce/cx`` over [b, th + t_k], and with
    ``use_rec`` the recovery cylinder's ``re/rx`` over [0, b] (rows per intruder)."""
    free[:] = False
    for side in (1, -1):
        bsi = _examined(ce, cx, re, rx, a, use_rec, tsk, maxk, tstep, b, lookahead, side)
        for k in range(0, bsi):
            i = maxk + side * k
            t = tsk[i]
            ok = not _cd_future(ce[a, i], cx[a, i], b, th + t, t, lookahead)
            if ok and use_rec:
                ok = not _cd_future(re[a, i], rx[a, i], 0.0, b, t, lookahead)
            free[i] = ok


@njit(cache=True)
def _and_gaps(gaps: np.ndarray, free: np.ndarray) -> bool:
    """gaps &= (free[g] and free[g+1]); the back gap of an open lattice is never free.
    Returns whether any gap stays free."""
    any_free = False
    m = free.shape[0] - 1
    for g in range(m):
        gaps[g] = gaps[g] and free[g] and free[g + 1]
        any_free = any_free or gaps[g]
    for g in range(m, gaps.shape[0]):
        gaps[g] = False
    return any_free


@njit(cache=True)
def _region_gaps(gaps: np.ndarray, members: np.ndarray, horizons: np.ndarray, count: int,
                 ce: np.ndarray, cx: np.ndarray, re: np.ndarray, rx: np.ndarray,
                 use_rec: bool, tsk: np.ndarray, maxk: int, tstep: float, b: float,
                 lookahead: float, work: np.ndarray) -> bool:
    """Free gaps of a region: the intersection over its aircraft (compute_none_bands).
    ``ce/cx`` are the conflict detector's intervals per aircraft and lattice point, ``re/rx``
    the recovery cylinder's (used when ``use_rec``). Returns whether any gap is free."""
    gaps[:] = True
    any_free = gaps.shape[0] > 0
    for j in range(count):
        a = members[j]
        th = horizons[j]
        if b > th:
            # Recovery time beyond this aircraft's horizon: only the cylinder counts.
            if not use_rec:
                continue
            _free_points(work, re, rx, re, rx, a, False, tsk, maxk, tstep, 0.0, th,
                         lookahead)
        else:
            _free_points(work, ce, cx, re, rx, a, use_rec, tsk, maxk, tstep, b, th,
                         lookahead)
        any_free = _and_gaps(gaps, work)
        if not any_free:
            break
    return any_free


@njit(cache=True, inline="always")
def _stops(ce: np.ndarray, cx: np.ndarray, re: np.ndarray, rx: np.ndarray, a: int,
           use_rec: bool, tsk: np.ndarray, maxk: int, tstep: float, b: float,
           lookahead: float, i: int, k: int) -> bool:
    """Step k (lattice point i) ends what :func:`_examined` examines on its side: its
    continuation is in loss for the recovery cylinder (``use_rec``, k <= b / step time) or
    for the conflict detector (b / step time <= k <= lookahead / step time). The first such
    k from 0 up is :func:`_examined`'s answer."""
    if (use_rec and k <= min(int(math.floor(b / tstep)), maxk)
            and _los_at(re[a, i], rx[a, i], tsk[i], tstep, lookahead)):
        return True
    if int(math.ceil(b / tstep)) <= k <= min(int(math.floor(lookahead / tstep)), maxk):
        return _los_at(ce[a, i], cx[a, i], tsk[i], tstep, lookahead)
    return False


@njit(cache=True)
def _any_free_gap(members: np.ndarray, horizons: np.ndarray, count: int, ce: np.ndarray,
                  cx: np.ndarray, re: np.ndarray, rx: np.ndarray, use_rec: bool,
                  tsk: np.ndarray, maxk: int, tstep: float, b: float, lookahead: float) -> bool:
    """What :func:`_region_gaps` returns, without filling the gaps: the lattice is walked
    outward from the current track on both sides, and the walk stops at the first gap free
    for every aircraft of the region, or on a side where some aircraft's examined steps end."""
    cyl_only = np.zeros(count, dtype=np.bool_)  # b beyond the horizon: only the cylinder
    active = np.zeros(count, dtype=np.bool_)
    n_active = 0
    for j in range(count):
        if b > horizons[j]:
            if not use_rec:
                continue
            cyl_only[j] = True
        active[j] = True
        n_active += 1
    if n_active == 0:
        return True
    prev = np.zeros(2, dtype=np.bool_)  # the point one step nearer the current track is free
    alive = np.ones(2, dtype=np.bool_)  # the side's walk goes on
    for k in range(maxk + 1):
        for s in range(2):
            if not alive[s] or (k == 0 and s == 1):
                continue
            i = maxk + (1 - 2 * s) * k
            for j in range(count):
                if not active[j]:
                    continue
                a = members[j]
                if cyl_only[j]:
                    stop = _stops(re, rx, re, rx, a, False, tsk, maxk, tstep, 0.0, lookahead,
                                  i, k)
                else:
                    stop = _stops(ce, cx, re, rx, a, use_rec, tsk, maxk, tstep, b, lookahead,
                                  i, k)
                if stop:
                    alive[s] = False
                    break
            if not alive[s]:
                if k == 0:  # the current track is not examined: nothing is, either side
                    return False
                continue
            ok = True
            t = tsk[i]
            for j in range(count):
                if not active[j]:
                    continue
                a = members[j]
                th = horizons[j]
                if cyl_only[j]:  # as _free_points(re, rx, re, rx, False, b = 0)
                    ok = not _cd_future(re[a, i], rx[a, i], 0.0, th + t, t, lookahead)
                else:
                    ok = not _cd_future(ce[a, i], cx[a, i], b, th + t, t, lookahead)
                    if ok and use_rec:
                        ok = not _cd_future(re[a, i], rx[a, i], 0.0, b, t, lookahead)
                if not ok:
                    break
            if k == 0:
                prev[1] = ok
            elif ok and prev[s]:
                return True
            prev[s] = ok
        if not (alive[0] or alive[1]):
            break
    return False


@njit(cache=True)
def _pivot_windows(members: np.ndarray, horizons: np.ndarray, count: int, we: np.ndarray,
                   wx: np.ndarray, ce: np.ndarray, cx: np.ndarray, tsk: np.ndarray, maxk: int,
                   lookahead: float) -> tuple[np.ndarray, np.ndarray]:
    """For each aircraft of a region and lattice gap, a window ``[lo, hi]`` of recovery times
    outside which that gap cannot be free for that aircraft (below its horizon) in the
    recovery-time search: a necessary condition only, for skipping gaps.

    At recovery time b a point is free of the conflict detector ``we/wx`` over
    [max(b, t_k), c] (c = min(lookahead, horizon + t_k, exit)) only if b >= c, and free of the
    cylinder ``ce/cx`` over [t_k, min(lookahead, b)] only if b <= max(t_k, entry). Each
    bound is widened by a margin far above the detectors' "almost" tolerances (a few 1e-10
    for times up to the lookahead), so a gap outside its window is certainly not free."""
    ng = 2 * maxk
    margin = 1e-6 * (1.0 + lookahead)
    lo = np.empty((count, ng), dtype=np.float64)
    hi = np.empty((count, ng), dtype=np.float64)
    plo = np.empty(ng + 1, dtype=np.float64)
    phi = np.empty(ng + 1, dtype=np.float64)
    for j in range(count):
        a = members[j]
        th = horizons[j]
        for i in range(ng + 1):
            t = tsk[i]
            c = min(min(lookahead, th + t), wx[a, i])
            plo[i] = c - margin if we[a, i] < c - margin and t < c - margin else -math.inf
            entry = max(t, ce[a, i])
            far = cx[a, i] > entry + margin and lookahead > entry + margin
            phi[i] = entry + margin if far else math.inf
        for g in range(ng):
            lo[j, g] = max(plo[g], plo[g + 1])
            hi[j, g] = min(phi[g], phi[g + 1])
    return lo, hi


@njit(cache=True)
def _free_at_pivot(b: float, members: np.ndarray, horizons: np.ndarray, count: int,
                   we: np.ndarray, wx: np.ndarray, ce: np.ndarray, cx: np.ndarray,
                   tsk: np.ndarray, maxk: int, tstep: float, lookahead: float,
                   lo: np.ndarray, hi: np.ndarray, cyl_gaps: np.ndarray,
                   cyl_done: np.ndarray, examined: np.ndarray, work: np.ndarray) -> bool:
    """``_any_free_gap(..., we, wx, ce, cx, True, ..., b, ...)`` of one step of the
    recovery-time search, checking exactly only the gaps whose :func:`_pivot_windows` admit
    ``b``. ``cyl_gaps``/``cyl_done`` cache each aircraft's free gaps beyond its horizon
    (cylinder only, independent of b) and ``examined`` its examined steps once b is past the
    lattice (independent of b too); both are filled on first use."""
    if count == 0:
        return True
    ng = 2 * maxk
    first_k = int(math.ceil(b / tstep))
    past = (min(int(math.floor(b / tstep)), maxk) >= maxk
            and first_k > min(int(math.floor(lookahead / tstep)), maxk))
    reach = np.full((count, 2), -1, dtype=np.int64)
    for q in range(ng):
        g = maxk + q // 2 if q % 2 == 0 else maxk - 1 - q // 2
        candidate = True
        for j in range(count):
            if b > horizons[j]:
                if not cyl_done[j]:
                    _free_points(work, ce, cx, ce, cx, members[j], False, tsk, maxk, tstep,
                                 0.0, horizons[j], lookahead)
                    for h in range(ng):
                        cyl_gaps[j, h] = work[h] and work[h + 1]
                    cyl_done[j] = True
                if not cyl_gaps[j, g]:
                    candidate = False
                    break
            elif not (lo[j, g] <= b <= hi[j, g]):
                candidate = False
                break
        if not candidate:
            continue
        ok = True
        for j in range(count):
            th = horizons[j]
            if b > th:
                continue
            a = members[j]
            for i in range(g, g + 2):
                s = 0 if i >= maxk else 1
                if reach[j, s] < 0:
                    if past and examined[j, s] >= 0:
                        reach[j, s] = examined[j, s]
                    else:
                        reach[j, s] = _examined(we, wx, ce, cx, a, True, tsk, maxk, tstep, b,
                                                lookahead, 1 - 2 * s)
                        if past:
                            examined[j, s] = reach[j, s]
                if abs(i - maxk) >= reach[j, s]:
                    ok = False
                    break
                t = tsk[i]
                if (_cd_future(we[a, i], wx[a, i], b, th + t, t, lookahead)
                        or _cd_future(ce[a, i], cx[a, i], 0.0, b, t, lookahead)):
                    ok = False
                    break
            if not ok:
                break
        if ok:
            return True
    return False


@njit(cache=True)
def _kinematic_conflict(e: np.ndarray, x: np.ndarray, tsk: np.ndarray, alert_time: float,
                        lookahead: float) -> bool:
    """Some lattice track is in conflict before the alerting time (peripheral aircraft test)."""
    for i in range(e.shape[0]):
        t = tsk[i]
        if _cd_future(e[i], x[i], 0.0, alert_time + t, t, lookahead):
            return True
    return False


# ------------------------------------------------------------------------------------------
# The same on the points that matter. A lattice point whose interval [E, X] is empty (E >= X),
# ends before 0 or starts after every window's end (``_window_end``) is in conflict over no
# window DAIDALUS asks about (all lie in [0, lookahead + step time], or [b, b + 1] with
# b <= lookahead): it is free for that aircraft wherever it is examined, and never in loss.
# The band scans below visit only the other points, in the order the dense ones do.


@njit(cache=True, inline="always")
def _window_end(lookahead: float, tstep: float) -> float:
    return lookahead + 1.0 + tstep


@njit(cache=True)
def _points(e: np.ndarray, x: np.ndarray, tmax: float) -> tuple[np.ndarray, np.ndarray]:
    """Per intruder, the lattice points (ascending) whose interval can meet a window ending
    by ``tmax``: rows of ``pts``, ``cnt`` of them each (NaN bounds count as such points)."""
    n, m = e.shape
    pts = np.empty((n, m), dtype=np.int64)
    cnt = np.empty(n, dtype=np.int64)
    for a in range(n):
        c = 0
        for i in range(m):
            pts[a, c] = i
            c += not (e[a, i] >= x[a, i] or x[a, i] < 0.0 or e[a, i] > tmax)
        cnt[a] = c
    return pts, cnt


@njit(cache=True)
def _examined_pts(e: np.ndarray, x: np.ndarray, a: int, pts: np.ndarray, cnt: np.ndarray,
                  tsk: np.ndarray, maxk: int, tstep: float, b: float, lookahead: float,
                  side: int) -> int:
    """:func:`_examined` without the recovery cylinder, on the points of ``pts``."""
    first_k = int(math.ceil(b / tstep))
    last_k = min(int(math.floor(lookahead / tstep)), maxk)
    n = cnt[a]
    for q in range(n):
        i = pts[a, q] if side > 0 else pts[a, n - 1 - q]
        k = side * (i - maxk)
        if k < first_k:
            continue
        if k > last_k:
            break
        if _los_at(e[a, i], x[a, i], tsk[i], tstep, lookahead):
            return k
    return maxk + 1


@njit(cache=True)
def _free_pts(free: np.ndarray, e: np.ndarray, x: np.ndarray, a: int, pts: np.ndarray,
              cnt: np.ndarray, tsk: np.ndarray, maxk: int, tstep: float, th: float,
              lookahead: float) -> None:
    """:func:`_free_points` without the recovery cylinder and with b = 0, on the points of
    ``pts``: every examined point is free but those of ``pts`` in conflict."""
    right = _examined_pts(e, x, a, pts, cnt, tsk, maxk, tstep, 0.0, lookahead, 1)
    left = _examined_pts(e, x, a, pts, cnt, tsk, maxk, tstep, 0.0, lookahead, -1)
    free[:] = False
    for k in range(right):
        free[maxk + k] = True
    for k in range(left):
        free[maxk - k] = True
    for q in range(cnt[a]):
        i = pts[a, q]
        k = i - maxk
        if (k > 0 and k < right) or (k < 0 and -k < left) or (k == 0 and max(right, left) > 0):
            t = tsk[i]
            free[i] = not _cd_future(e[a, i], x[a, i], 0.0, th + t, t, lookahead)


@njit(cache=True)
def _region_gaps_pts(gaps: np.ndarray, members: np.ndarray, horizons: np.ndarray, count: int,
                     e: np.ndarray, x: np.ndarray, pts: np.ndarray, cnt: np.ndarray,
                     tsk: np.ndarray, maxk: int, tstep: float, lookahead: float,
                     work: np.ndarray) -> bool:
    """:func:`_region_gaps` without the recovery cylinder and with b = 0, on the points of
    ``pts``."""
    gaps[:] = True
    any_free = gaps.shape[0] > 0
    for j in range(count):
        _free_pts(work, e, x, members[j], pts, cnt, tsk, maxk, tstep, horizons[j], lookahead)
        any_free = _and_gaps(gaps, work)
        if not any_free:
            break
    return any_free


@njit(cache=True)
def _kinematic_conflict_pts(e: np.ndarray, x: np.ndarray, a: int, pts: np.ndarray,
                            cnt: np.ndarray, tsk: np.ndarray, alert_time: float,
                            lookahead: float) -> bool:
    """:func:`_kinematic_conflict` of intruder ``a`` on the points of ``pts``."""
    for q in range(cnt[a]):
        i = pts[a, q]
        t = tsk[i]
        if _cd_future(e[a, i], x[a, i], 0.0, alert_time + t, t, lookahead):
            return True
    return False


# ------------------------------------------------------------------------------------------
# Recovery bands.


@njit(cache=True)
def _recovery(gaps: np.ndarray, members: np.ndarray, horizons: np.ndarray, count: int,
              rel: np.ndarray, we: np.ndarray, wx: np.ndarray, tsk: np.ndarray, maxk: int,
              tstep: float, p: np.ndarray, work: np.ndarray) -> tuple[float, float, int]:
    """Recovery gaps for the corrective region's aircraft (compute_recovery_bands).

    Returns (recovery time, horizontal cylinder radius, n_factor); time and radius are -inf
    when recovery is impossible (and then no gap is free)."""
    lookahead = p[P_LOOKAHEAD]
    nmac = p[P_NMAC]
    nmac_v = p[P_NMAC_V]
    ce = np.empty_like(we)
    cx = np.empty_like(wx)
    nfactor = 0
    _cylinder_lines(rel, nmac, ce, cx)
    if not _any_free_gap(members, horizons, count, ce, cx, ce, cx, False, tsk, maxk, tstep,
                         0.0, lookahead):
        gaps[:] = False
        return -math.inf, -math.inf, nfactor
    h = p[P_MIN_H_RECOVERY]
    v = p[P_MIN_V_RECOVERY]
    factor = 1.0 - p[P_CA_FACTOR]
    while h > nmac or v > nmac_v:
        _cylinder_lines(rel, h, ce, cx)
        if _any_free_gap(members, horizons, count, ce, cx, ce, cx, False, tsk, maxk, tstep,
                         0.0, lookahead):
            lo, hi = _pivot_windows(members, horizons, count, we, wx, ce, cx, tsk, maxk,
                                    lookahead)
            cyl_gaps = np.empty((count, 2 * maxk), dtype=np.bool_)
            cyl_done = np.zeros(count, dtype=np.bool_)
            examined = np.full((count, 2), -1, dtype=np.int64)
            red = 0.0
            green = lookahead + 1.0
            pivot = green - 1.0
            while green - red > p[P_REC_RESOLUTION]:
                if _free_at_pivot(pivot, members, horizons, count, we, wx, ce, cx, tsk, maxk,
                                  tstep, lookahead, lo, hi, cyl_gaps, cyl_done, examined,
                                  work):
                    green = pivot
                else:
                    red = pivot
                pivot = (red + green) / 2.0
            rtime = min(lookahead, green + p[P_REC_STABILITY]) if green <= lookahead else red
            if _region_gaps(gaps, members, horizons, count, we, wx, ce, cx, True, tsk, maxk,
                            tstep, rtime, lookahead, work):
                return rtime, h, nfactor
        nfactor += 1
        h = max(nmac, h * factor)
        v = max(nmac_v, v * factor)
    gaps[:] = False
    return -math.inf, -math.inf, nfactor


# ------------------------------------------------------------------------------------------
# The whole computation.


@njit(cache=True)
def _members(levels: np.ndarray, iv: np.ndarray, we: np.ndarray, wx: np.ndarray,
             tsk: np.ndarray, level: int, alert_time: float, early_time: float,
             p: np.ndarray, pts: np.ndarray | None = None,
             cnt: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray, int]:
    """Aircraft of the region of ``level``: conflict aircraft (horizon = lookahead) then
    peripheral aircraft (horizon = alerting time). A conflict aircraft's conflict starts
    before the alerting time, or before the early alerting time while ``level`` is the level
    shown for it (DaidalusCore.conflict_aircraft with hysteresis)."""
    n = levels.shape[0]
    members = np.empty(n, dtype=np.int64)
    horizons = np.empty(n, dtype=np.float64)
    is_conflict = np.zeros(n, dtype=np.bool_)
    count = 0
    lookahead = p[P_LOOKAHEAD]
    for a in range(n):
        t = early_time if levels[a] == level else alert_time
        if conflict_before(iv[a, 0], iv[a, 1], t):
            is_conflict[a] = True
            members[count] = a
            horizons[count] = lookahead
            count += 1
    for a in range(n):
        if is_conflict[a]:
            continue
        if pts is None or cnt is None:
            kinematic = _kinematic_conflict(we[a], wx[a], tsk, alert_time, lookahead)
        else:
            kinematic = _kinematic_conflict_pts(we, wx, a, pts, cnt, tsk, alert_time, lookahead)
        if kinematic:
            members[count] = a
            horizons[count] = alert_time
            count += 1
    return members, horizons, count


@njit(cache=True)
def band_gaps(own: np.ndarray, traffic: np.ndarray, levels: np.ndarray,
              p: np.ndarray) -> tuple[np.ndarray, int, bool, bool, float, float, int]:
    """Region of every lattice gap.

    Returns ``(gap_regions, maxk, closed, recovery, recovery_time, recovery_distance,
    n_factor)``. Gap ``g < 2 maxk`` spans offsets ``g - maxk`` to ``g - maxk + 1`` steps from
    the current track; an open lattice (step not dividing 180 deg) has one more, the back gap.
    ``recovery`` tells whether recovery bands were computed (then the time and distance are
    set, -inf when impossible; otherwise NaN)."""
    maxk = _maxk(p)
    step = p[P_STEP]
    closed = almost_equals(2 * maxk * step, TWO_PI)
    ng = 2 * maxk if closed else 2 * maxk + 1
    tstep = step / p[P_TURN_RATE]
    lat, tsk = _lattice(own, p, maxk)
    we, wx = _wcv_lines_of(lat, traffic, p[P_DTHR], p[P_TTHR])
    iv = conflict_intervals(own, traffic, p)
    lookahead = p[P_LOOKAHEAD]
    pts, cnt = _points(we, wx, _window_end(lookahead, tstep))
    work = np.empty(2 * maxk + 1, dtype=np.bool_)
    near = np.empty(ng, dtype=np.bool_)
    mid = np.empty(ng, dtype=np.bool_)
    rec = np.zeros(ng, dtype=np.bool_)
    regions = np.zeros(ng, dtype=np.int64)

    m3, h3, c3 = _members(levels, iv, we, wx, tsk, 3, p[P_ALERT3], p[P_EARLY3], p, pts, cnt)
    near_ok = _region_gaps_pts(near, m3, h3, c3, we, wx, pts, cnt, tsk, maxk, tstep,
                               lookahead, work)
    m2, h2, c2 = _members(levels, iv, we, wx, tsk, 2, p[P_ALERT2], p[P_EARLY2], p, pts, cnt)
    recovery = False
    rtime, rdist, nfactor = math.nan, math.nan, -1
    if not near_ok:
        recovery = True
        rel = _relative(lat, traffic)  # only the recovery's cylinders need it
        rtime, rdist, nfactor = _recovery(rec, m2, h2, c2, rel, we, wx, tsk, maxk, tstep, p,
                                          work)
        for g in range(ng):
            regions[g] = RECOVERY if rec[g] else NEAR
        return regions, maxk, closed, recovery, rtime, rdist, nfactor
    mid_ok = _region_gaps_pts(mid, m2, h2, c2, we, wx, pts, cnt, tsk, maxk, tstep,
                              lookahead, work)
    if not mid_ok:
        recovery = True
        rel = _relative(lat, traffic)  # only the recovery's cylinders need it
        rtime, rdist, nfactor = _recovery(rec, m2, h2, c2, rel, we, wx, tsk, maxk, tstep, p,
                                          work)
    for g in range(ng):
        if recovery and rec[g]:
            regions[g] = RECOVERY
        elif not near[g]:
            regions[g] = NEAR
        elif not mid[g] or recovery:
            regions[g] = MID
        else:
            regions[g] = NONE
    return regions, maxk, closed, recovery, rtime, rdist, nfactor


@njit(cache=True)
def may_band(own: np.ndarray, traffic: np.ndarray, iv: np.ndarray, p: np.ndarray) -> np.ndarray:
    """A cheap sufficient test per intruder that it takes no part in the bands (False): it is
    no conflict aircraft even at the early alerting times, and it cannot enter the well-clear
    volume within any peripheral window (the longest turn plus the level-2 alerting time, plus
    a step). Inside the volume ``r <= DTHR + TTHR |v_rel|`` with ``|v_rel| <= |v_own| +
    |v_int|``; whatever the ownship's manoeuvre it stays within ``|v_own| t`` of where it is, so
    the range at ``t`` is at least ``|d + v_int t| - |v_own| t`` (``d`` the intruder's offset),
    a convex function of ``t`` that decreases all along when ``|v_int| <= |v_own|`` (then its
    minimum is at the window's end; otherwise the cruder ``|d| - (|v_own| + |v_int|) t``).
    Intruders for which it is False can be left out of :func:`band_gaps` without changing any
    region (they are neither members nor recovery aircraft)."""
    n = traffic.shape[0]
    out = np.ones(n, dtype=np.bool_)
    early = max(p[P_EARLY2], p[P_EARLY3], p[P_ALERT2], p[P_ALERT3])
    horizon = max(p[P_ALERT2], p[P_ALERT3]) + p[P_MAX_RIGHT] / p[P_TURN_RATE] \
        + 2.0 * p[P_STEP] / p[P_TURN_RATE] + 1.0
    gs = math.hypot(own[2], own[3])
    for a in range(n):
        if conflict_before(iv[a, 0], iv[a, 1], early):
            continue
        gi = math.hypot(traffic[a, 2], traffic[a, 3])
        dx, dy = traffic[a, 0] - own[0], traffic[a, 1] - own[1]
        if gi <= gs:
            closest = math.hypot(dx + traffic[a, 2] * horizon,
                                 dy + traffic[a, 3] * horizon) - gs * horizon
        else:
            closest = math.hypot(dx, dy) - (gs + gi) * horizon
        if closest > p[P_DTHR] + (gs + gi) * p[P_TTHR] + 1.0:
            out[a] = False
    return out


@njit(cache=True)
def current_track_clear(own: np.ndarray, traffic: np.ndarray, levels: np.ndarray,
                        p: np.ndarray) -> bool:
    """A cheap sufficient test that the current track is not MID or worse (so there is no
    resolution to compute): no intruder is a conflict aircraft, and the tracks one step
    either side are free of every intruder over the level-2 alerting time (the longest
    horizon a peripheral aircraft can have)."""
    n = traffic.shape[0]
    if n == 0:
        return True
    iv = conflict_intervals(own, traffic, p)
    for a in range(n):
        if levels[a] >= 2 or conflict_before(iv[a, 0], iv[a, 1], p[P_ALERT2]):
            return False
    lat, tsk = _lattice(own, p, 1)
    rel = _relative(lat, traffic)
    we, wx = _wcv_lines(rel, p[P_DTHR], p[P_TTHR])
    tstep = p[P_STEP] / p[P_TURN_RATE]
    work = np.empty(3, dtype=np.bool_)
    for a in range(n):
        _free_points(work, we, wx, we, wx, a, False, tsk, 1, tstep, 0.0, p[P_ALERT2],
                     p[P_LOOKAHEAD])
        if not (work[0] and work[1] and work[2]):
            return False
    return True


@njit(cache=True)
def ranges_from_gaps(regions: np.ndarray, trk: float, step: float, maxk: int,
                     closed: bool) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Bands as ranges ``(low, high, region)`` covering [0, 2 pi) in increasing order, split
    at 0 as DAIDALUS does (BandsRange.makeRangesFromColorValues)."""
    ng = regions.shape[0]
    lo = np.empty(ng + 2, dtype=np.float64)
    hi = np.empty(ng + 2, dtype=np.float64)
    rg = np.empty(ng + 2, dtype=np.int64)
    start = -1
    for g in range(ng):
        if regions[g] != regions[g - 1]:
            start = g
            break
    if start < 0:
        lo[0], hi[0], rg[0] = 0.0, TWO_PI, regions[0]
        return lo[:1], hi[:1], rg[:1]
    # Arcs of equal region in unwrapped angles, starting at a region change.
    n = 0
    g = start
    arc_lo = np.empty(ng, dtype=np.float64)
    arc_hi = np.empty(ng, dtype=np.float64)
    arc_rg = np.empty(ng, dtype=np.int64)
    done = 0
    while done < ng:
        r = regions[g]
        a0 = _gap_start(g, trk, step, maxk)
        length = 0.0
        while done < ng and regions[g] == r:
            length += _gap_length(g, step, maxk, closed)
            g = g + 1 if g + 1 < ng else 0
            done += 1
        arc_lo[n] = a0
        arc_hi[n] = a0 + length
        arc_rg[n] = r
        n += 1
    # Wrap into [0, 2 pi), splitting the arc that crosses 0.
    count = 0
    for j in range(n):
        a = arc_lo[j] % TWO_PI
        b = a + (arc_hi[j] - arc_lo[j])
        if b > TWO_PI and not almost_equals(b, TWO_PI):
            lo[count], hi[count], rg[count] = a, TWO_PI, arc_rg[j]
            count += 1
            lo[count], hi[count], rg[count] = 0.0, b - TWO_PI, arc_rg[j]
            count += 1
        else:
            lo[count], hi[count], rg[count] = a, min(b, TWO_PI), arc_rg[j]
            count += 1
    order = np.argsort(lo[:count])
    olo = lo[:count][order]
    ohi = hi[:count][order]
    org = rg[:count][order]
    # Drop slivers, close the seams exactly and pin the ends at 0 and 2 pi.
    keep = 0
    for j in range(count):
        if ohi[j] - olo[j] > 1e-9:
            olo[keep], ohi[keep], org[keep] = olo[j], ohi[j], org[j]
            keep += 1
    # A last range starting within DAIDALUS' band tolerance of 2 pi is absorbed by the one
    # before it (ColorValue.insert skips an interval whose ends are almost equal).
    if keep > 1 and _eq5(olo[keep - 1], TWO_PI):
        keep -= 1
    olo[0] = 0.0
    ohi[keep - 1] = TWO_PI
    for j in range(1, keep):
        olo[j] = ohi[j - 1]
    return olo[:keep], ohi[:keep], org[:keep]


@njit(cache=True, inline="always")
def _gap_start(g: int, trk: float, step: float, maxk: int) -> float:
    return trk + (g - maxk) * step


@njit(cache=True, inline="always")
def _gap_length(g: int, step: float, maxk: int, closed: bool) -> float:
    if g < 2 * maxk:
        return step
    return TWO_PI - 2 * maxk * step


# ------------------------------------------------------------------------------------------
# Resolutions from the ranges (BandsRange.index_of, BandsHysteresis.bandsHysteresis, raw).


@njit(cache=True)
def _conflict_order(r: int) -> int:
    """BandsRegion.orderOfConflictRegion: NONE and RECOVERY 0, FAR 1, MID 2, NEAR 3."""
    if r in (NONE, RECOVERY):
        return 0
    return r


@njit(cache=True)
def _eq5(a: float, b: float) -> bool:
    """Equal to DAIDALUS' band tolerance (ALMOST_ = PRECISION5 ulps)."""
    return almost_equals_ulps(a, b, PRECISION5)


@njit(cache=True)
def _lt5(a: float, b: float) -> bool:
    return a < b and not _eq5(a, b)


@njit(cache=True)
def _leq5(a: float, b: float) -> bool:
    return a < b or _eq5(a, b)


@njit(cache=True)
def _index_of(lo: np.ndarray, hi: np.ndarray, rg: np.ndarray, val: float) -> int:
    val = val % TWO_PI
    last = lo.shape[0] - 1
    for i in range(last + 1):
        inside = _leq5(lo[i], val) and _leq5(val, hi[i])
        if inside or (i == last and _eq5((hi[i] - val) % TWO_PI, 0.0)):
            if rg[i] == NONE or rg[i] == RECOVERY:
                return i
            if _eq5(val, lo[i]):
                prev = i - 1 if i > 0 else last
                if prev > 0:
                    return i if _conflict_order(rg[i]) <= _conflict_order(rg[prev]) else prev
                return prev
            if _lt5(val, hi[i]):
                return i
            nxt = i + 1 if i < last else 0
            if nxt > 0:
                return i if _conflict_order(rg[i]) <= _conflict_order(rg[nxt]) else nxt
            return nxt
    return -1


@njit(cache=True)
def _to_the_left(a: float, b: float) -> bool:
    if _eq5(a, b):
        return True
    return _lt5((b - a) % TWO_PI, math.pi)


@njit(cache=True)
def _corrective_or_worse(r: int) -> bool:
    return r in (MID, NEAR)


@njit(cache=True)
def resolution_indices(lo: np.ndarray, hi: np.ndarray, rg: np.ndarray, val: float,
                       idx: int) -> tuple[float, float, int, int]:
    """(right, left, index of the right's range, of the left's) from the range ``idx`` holding
    ``val`` (BandsHysteresis.bandsHysteresis, raw): NaN when that range is not MID or worse,
    +inf / -inf when none exists that way."""
    last = lo.shape[0] - 1
    if not (0 <= idx <= last and _corrective_or_worse(rg[idx])):
        return math.nan, math.nan, idx, idx
    il = idx
    left = -math.inf
    while il >= 0 and _corrective_or_worse(rg[il]):
        il = (last if il == 0 else il - 1) if _to_the_left(lo[il], val) else -1
        if il == idx:
            il = -1
    if il >= 0:
        left = 0.0 if il == last else hi[il]
    iu = idx
    right = math.inf
    while iu <= last and _corrective_or_worse(rg[iu]):
        iu = (0 if iu == last else iu + 1) if _to_the_left(val, hi[iu]) else last + 1
        if iu == idx:
            iu = last + 1
    if iu <= last:
        right = lo[iu]
    return right, left, iu, il


@njit(cache=True)
def resolutions_from_ranges(lo: np.ndarray, hi: np.ndarray, rg: np.ndarray,
                            val: float) -> tuple[float, float]:
    """(right, left) resolution tracks in rad: the nearest range edge, turning each way from
    ``val``, into a region below corrective; +inf / -inf when none exists; NaN, NaN when the
    current track is not MID or worse."""
    right, left, _, _ = resolution_indices(lo, hi, rg, val, _index_of(lo, hi, rg, val))
    return right, left


@njit(cache=True)
def bands_core(own: np.ndarray, traffic: np.ndarray, levels: np.ndarray, p: np.ndarray):
    """Everything a caller needs: ``(lo, hi, region, right, left, recovery, recovery_time,
    recovery_distance, n_factor)`` with angles in rad (see :func:`band_gaps`)."""
    regions, maxk, closed, recovery, rtime, rdist, nfactor = band_gaps(own, traffic, levels, p)
    trk = _track(own[2], own[3])
    lo, hi, rg = ranges_from_gaps(regions, trk, p[P_STEP], maxk, closed)
    right, left = resolutions_from_ranges(lo, hi, rg, trk)
    return lo, hi, rg, right, left, recovery, rtime, rdist, nfactor


# ------------------------------------------------------------------------------------------
# The Python view.


@dataclass(frozen=True)
class Recovery:
    """Recovery information: time (s, -inf when impossible), cylinder radius (m, -inf when
    impossible) and the number of shrink rounds."""

    time_s: float
    horizontal_distance_m: float
    n_factor: int


@dataclass(frozen=True)
class DirectionBands:
    """Alert levels, conflict intervals, track bands and resolutions for one ownship.

    ``bands`` are ``(low_deg, high_deg, region)`` covering [0, 360); ``right_deg``/``left_deg``
    are None when not computed (current track not MID or worse) and +inf / -inf when none
    exists; ``recovery`` is None unless recovery bands were computed."""

    levels: tuple[int, ...]
    intervals: tuple[tuple[float, float] | None, ...]
    bands: tuple[tuple[float, float, str], ...]
    right_deg: float | None
    left_deg: float | None
    recovery: Recovery | None


def direction_bands(own: np.ndarray, traffic: np.ndarray, p: np.ndarray,
                    levels: np.ndarray | None = None) -> DirectionBands:
    """Stateless DAIDALUS-compatible bands for ``own`` (4,) against ``traffic`` (n, 4) with
    parameters ``p``; ``levels`` default to the stateless alert levels."""
    own = np.ascontiguousarray(own, dtype=np.float64)
    traffic = np.ascontiguousarray(np.asarray(traffic, dtype=np.float64).reshape(-1, 4))
    if levels is None:
        levels = alert_levels_raw(own, traffic, p)
    levels = np.ascontiguousarray(levels, dtype=np.int64)
    iv = conflict_intervals(own, traffic, p)
    lo, hi, rg, right, left, recovery, rtime, rdist, nfactor = bands_core(own, traffic, levels,
                                                                           p)
    intervals = tuple((float(a), float(b)) if conflict(a, b) else None for a, b in iv)

    def deg(x: float) -> float | None:
        if math.isnan(x):
            return None
        return math.degrees(x) if math.isfinite(x) else float(x)

    return DirectionBands(
        levels=tuple(int(v) for v in levels),
        intervals=intervals,
        bands=tuple((math.degrees(a), math.degrees(b), REGION_NAMES[int(r)])
                    for a, b, r in zip(lo, hi, rg, strict=True)),
        right_deg=deg(right),
        left_deg=deg(left),
        recovery=Recovery(float(rtime), float(rdist), int(nfactor)) if recovery else None,
    )
