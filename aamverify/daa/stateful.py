"""Stateful DAA: DAIDALUS's hysteresis of bands and resolutions, as numba kernels.

The closed loop's default (docs/daa.md, "Hysteresis of bands and resolutions"). One ownship's
DAIDALUS object is three things, all kept by the caller in arrays made here:

* ``alert``: one alert-hysteresis row per intruder (:mod:`aamverify.daa.alerting`);
* ``scal``: the band state's scalars (``B_*`` below: last call time, remembered conflict band,
  shown resolutions, their n_factors, the preferred direction);
* ``edges``: the M-of-N band filter, a sorted table of absolute track angles (rows
  ``[angle, left history (N), right history (N)]``; ``scal[B_NEDGES]`` rows are in use).

Each call (:func:`stateful_step`): alert levels with hysteresis; the stateless bands with the
stateful conflict-aircraft rule; M-of-N per segment; band persistence; raw resolutions from the
filtered ranges; resolution persistence; preferred direction. Region codes are DAIDALUS's order
(NONE 0, FAR 1, MID 2, NEAR 3, RECOVERY 4); -1 is UNKNOWN (an empty history slot). Comparisons
of angles use DAIDALUS's band tolerance (``ALMOST_`` = 2^40 ulps).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from aamverify.daa.alerting import (
    MAX_N,
    S_INIT_TIME,
    conflict_intervals,
    hysteresis_init,
    hysteresis_step,
)
from aamverify.daa.bands import (
    FAR,
    MID,
    NEAR,
    NONE,
    RECOVERY,
    TWO_PI,
    _eq5,
    _index_of,
    _lt5,
    _to_the_left,
    _track,
    band_gaps,
    may_band,
    ranges_from_gaps,
    resolution_indices,
)
from aamverify.daa.params import (
    P_BANDS_PERSISTENCE,
    P_HYST_TIME,
    P_M,
    P_N,
    P_PERSISTENCE,
    P_PREF_DELTA,
    P_STEP,
)
from aamverify.daa.wellclear import almost_equals

__all__ = [
    "B_CR",
    "B_CR_HI",
    "B_CR_LO",
    "B_LAST_TIME",
    "B_NEDGES",
    "B_NF_L",
    "B_NF_R",
    "B_PREF",
    "B_RAW_L",
    "B_RAW_R",
    "B_RES_L",
    "B_RES_R",
    "B_T_CR",
    "B_T_DIR",
    "EDGE_WIDTH",
    "MAX_EDGES",
    "NB",
    "band_state_init",
    "band_state_reset",
    "stateful_step",
]

UNKNOWN = -1
B_LAST_TIME, B_CR, B_CR_LO, B_CR_HI, B_T_CR = 0, 1, 2, 3, 4
B_RES_R, B_RES_L, B_NF_R, B_NF_L, B_PREF, B_T_DIR = 5, 6, 7, 8, 9, 10
B_RAW_R, B_RAW_L, B_NEDGES = 11, 12, 13
NB = 14
"""Length of the band state's scalar vector."""
MAX_EDGES = 2048
"""Capacity of the M-of-N edge table (a call adds its raw edges; equal-history edges leave)."""
EDGE_WIDTH = 1 + 2 * MAX_N
"""Width of one edge row: angle, then the left and right histories (N slots used each)."""


@njit(cache=True)
def band_state_init() -> tuple[np.ndarray, np.ndarray]:
    """A fresh band state ``(scal, edges)`` of one ownship (never called)."""
    scal = np.empty(NB, dtype=np.float64)
    edges = np.full((MAX_EDGES, EDGE_WIDTH), -1.0, dtype=np.float64)
    band_state_reset(scal)
    return scal, edges


@njit(cache=True)
def band_state_reset(scal: np.ndarray) -> None:
    """BandsHysteresis.reset: forget the filter, the remembered band and the resolutions."""
    scal[B_LAST_TIME] = math.nan
    scal[B_CR] = UNKNOWN
    scal[B_CR_LO] = math.nan
    scal[B_CR_HI] = math.nan
    scal[B_T_CR] = math.nan
    scal[B_RES_R] = math.nan
    scal[B_RES_L] = math.nan
    scal[B_NF_R] = 0
    scal[B_NF_L] = 0
    scal[B_PREF] = 0
    scal[B_T_DIR] = math.nan
    scal[B_RAW_R] = math.nan
    scal[B_RAW_L] = math.nan
    scal[B_NEDGES] = 0


# ------------------------------------------------------------------------------------------
# Regions and angles.


@njit(cache=True, inline="always")
def _conflict_band(r: int) -> bool:
    return r in (FAR, MID, NEAR)


@njit(cache=True, inline="always")
def _resolution_band(r: int) -> bool:
    return r in (NONE, RECOVERY)


@njit(cache=True, inline="always")
def _conflict_order(r: int) -> int:
    return 0 if _resolution_band(r) else r


@njit(cache=True, inline="always")
def _modulo(val: float, mod: float) -> float:
    """Util.modulo: ``val - floor(val / mod) * mod``, 0 when almost ``mod``."""
    r = val - math.floor(val / mod) * mod
    return 0.0 if almost_equals(r, mod) else r


# ------------------------------------------------------------------------------------------
# Color values: points with the region on their left and on their right (ColorValue).


@njit(cache=True)
def _cv_insert_at(val: np.ndarray, cl: np.ndarray, cr: np.ndarray, n: int, j: int, v: float,
                  left: int, right: int) -> int:
    for k in range(n, j, -1):
        val[k] = val[k - 1]
        cl[k] = cl[k - 1]
        cr[k] = cr[k - 1]
    val[j] = v
    cl[j] = left
    cr[j] = right
    return n + 1


@njit(cache=True)
def _cv_paint(val: np.ndarray, cl: np.ndarray, cr: np.ndarray, n: int, lb: float, ub: float,
              color: int) -> int:
    """ColorValue.insert: paint (lb, ub) with ``color`` where the region is less severe."""
    if n == 0 or not _lt5(lb, ub) or not _lt5(val[0], ub) or not _lt5(lb, val[n - 1]):
        return n
    lb = max(lb, val[0])
    ub = min(ub, val[n - 1])
    lo, hi = 0, n - 1
    while lo + 1 < hi:
        mid = (lo + hi) // 2
        if _lt5(lb, val[mid]):
            hi = mid
        elif _lt5(val[mid], lb):
            lo = mid
        else:
            lo = mid
            hi = mid + 1
    i = lo
    if i < n - 1 and not _eq5(val[i], lb) and cr[i] != UNKNOWN and cr[i] < color:
        ext = cr[i]
        n = _cv_insert_at(val, cl, cr, n, i + 1, lb, ext, ext)
        i += 1
    while i < n - 1 and (val[i + 1] < ub or _eq5(val[i + 1], ub)):
        if cr[i] != UNKNOWN and cr[i] < color:
            cr[i] = color
            cl[i + 1] = color
        i += 1
    if i < n - 1 and not _eq5(val[i], ub) and cr[i] != UNKNOWN and cr[i] < color:
        ext = cr[i]
        cr[i] = color
        n = _cv_insert_at(val, cl, cr, n, i + 1, ub, color, ext)
    if cl[0] != UNKNOWN:
        cl[0] = cl[n - 1]
    if cr[n - 1] != UNKNOWN:
        cr[n - 1] = cr[0]
    return n


@njit(cache=True)
def _cv_region_of(val: np.ndarray, cl: np.ndarray, cr: np.ndarray, n: int, x: float) -> int:
    """ColorValue.region_of: the region at ``x``; at a point, the less severe side."""
    i = 0
    while i < n and _lt5(val[i], x):
        i += 1
    if i >= n:
        return UNKNOWN
    if not _eq5(val[i], x):
        return cl[i]
    if _resolution_band(cr[i]) or cl[i] == UNKNOWN:
        return cr[i]
    if (_resolution_band(cl[i]) or cr[i] == UNKNOWN
            or _conflict_order(cl[i]) < _conflict_order(cr[i])):
        return cl[i]
    return cr[i]


@njit(cache=True)
def _cv_ranges(val: np.ndarray, cl: np.ndarray, cr: np.ndarray, n: int,
               recovery: bool) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """BandsRange.makeRangesFromColorValues: NONE and RECOVERY become RECOVERY when this call
    computed recovery bands, else NONE; equal neighbours merge."""
    lo = np.empty(n, dtype=np.float64)
    hi = np.empty(n, dtype=np.float64)
    rg = np.empty(n, dtype=np.int64)
    free = RECOVERY if recovery else NONE
    count = 0
    nxt = 0
    for i in range(1, n):
        left = free if _resolution_band(cl[i]) else cl[i]
        right = free if _resolution_band(cr[i]) else cr[i]
        if left != right or i == n - 1:
            lo[count] = val[nxt]
            hi[count] = val[i]
            rg[count] = left
            count += 1
            nxt = i
    return lo[:count], hi[:count], rg[:count]


# ------------------------------------------------------------------------------------------
# M-of-N of the bands (BandsHysteresis.m_of_n over BandsMofN edges).


@njit(cache=True)
def _mofn_seed(edges: np.ndarray, e: int, off: int, code: int, m: int, n: int) -> None:
    for j in range(n):
        edges[e, off + j] = code if j < m else -1.0


@njit(cache=True)
def _mofn_push(edges: np.ndarray, e: int, off: int, code: int, m: int, n: int) -> int:
    """Push ``code`` into one history; return the M-th highest of its last N (-1 if none)."""
    for j in range(n - 1):
        edges[e, off + j] = edges[e, off + j + 1]
    edges[e, off + n - 1] = code
    top = -1
    for j in range(n):
        if edges[e, off + j] > top:
            top = int(edges[e, off + j])
    for level in range(top, -1, -1):
        count = 0
        for j in range(n):
            if edges[e, off + j] >= level:
                count += 1
        if count >= m:
            return level
    return -1


@njit(cache=True)
def _edge_insert_at(edges: np.ndarray, ne: int, i: int) -> int:
    if ne >= MAX_EDGES:
        raise ValueError("stateful DAA: the M-of-N band filter is full (MAX_EDGES)")
    for k in range(ne, i, -1):
        edges[k] = edges[k - 1]
    return ne + 1


@njit(cache=True)
def _m_of_n(scal: np.ndarray, edges: np.ndarray, val: np.ndarray, cl: np.ndarray,
            cr: np.ndarray, n: int, m_: int, n_: int) -> int:
    """Filter the raw color values in place by the stored histories; returns their count."""
    left, right = 1, 1 + n_
    ne = int(scal[B_NEDGES])
    if ne == 0:
        for j in range(n):
            edges[ne, 0] = val[j]
            _mofn_seed(edges, ne, left, cl[j], m_, n_)
            _mofn_seed(edges, ne, right, cr[j], m_, n_)
            ne += 1
    i = 0
    j = 0
    while i < ne and j < n:
        if _eq5(edges[i, 0], val[j]):
            cl[j] = _mofn_push(edges, i, left, cl[j], m_, n_)
            cr[j] = _mofn_push(edges, i, right, cr[j], m_, n_)
            i += 1
            j += 1
        elif _lt5(edges[i, 0], val[j]):
            n = _cv_insert_at(val, cl, cr, n, j, edges[i, 0], cl[j], cl[j])
        else:
            ne = _edge_insert_at(edges, ne, i)
            edges[i, 0] = val[j]
            for k in range(n_):
                edges[i, right + k] = edges[i + 1, left + k]
                edges[i, left + k] = edges[i + 1, left + k]
    i = 1
    while i < ne - 1:
        same = True
        for k in range(n_):
            if edges[i, left + k] != edges[i, right + k]:
                same = False
                break
        if same:
            for k in range(i, ne - 1):
                edges[k] = edges[k + 1]
            ne -= 1
        else:
            i += 1
    scal[B_NEDGES] = ne
    return n


# ------------------------------------------------------------------------------------------
# Band persistence (BandsHysteresis.bandsPersistence, conflict_region_persistence).


@njit(cache=True)
def _remember_band(scal: np.ndarray, lo: np.ndarray, hi: np.ndarray, rg: np.ndarray,
                   idx: int) -> None:
    last = lo.shape[0] - 1
    if 0 <= idx <= last and _conflict_band(rg[idx]):
        scal[B_CR] = rg[idx]
        if 0 < idx < last:
            scal[B_CR_LO] = lo[idx]
            scal[B_CR_HI] = hi[idx]
        elif idx == 0:
            scal[B_CR_HI] = hi[0]
            scal[B_CR_LO] = lo[last] if rg[0] == rg[last] else lo[0]
        else:
            scal[B_CR_LO] = lo[idx]
            scal[B_CR_HI] = hi[0] if rg[0] == rg[idx] else hi[idx]
    else:
        scal[B_T_CR] = math.nan
        scal[B_CR] = UNKNOWN
        scal[B_CR_LO] = math.nan
        scal[B_CR_HI] = math.nan


@njit(cache=True)
def _persistence(scal: np.ndarray, val: np.ndarray, cl: np.ndarray, cr: np.ndarray, n: int,
                 trk: float, t: float, p: np.ndarray) -> int:
    """Repaint the remembered conflict band while it is younger than the persistence time."""
    if p[P_BANDS_PERSISTENCE] > 0.0 and p[P_PERSISTENCE] > 0.0 and p[P_HYST_TIME] > 0.0:
        if math.isfinite(scal[B_CR_LO]) and math.isfinite(scal[B_CR_HI]):
            cur = _cv_region_of(val, cl, cr, n, trk)
            r0 = int(scal[B_CR])
            if cur != UNKNOWN and _conflict_band(r0):
                t0 = scal[B_T_CR]
                if (not math.isnan(t0) and cur < r0 and t >= t0
                        and t - t0 < p[P_PERSISTENCE]):
                    lo, hi = scal[B_CR_LO], scal[B_CR_HI]
                    if lo < hi:
                        n = _cv_paint(val, cl, cr, n, lo, hi, r0)
                    else:
                        n = _cv_paint(val, cl, cr, n, 0.0, hi, r0)
                        n = _cv_paint(val, cl, cr, n, lo, TWO_PI, r0)
                elif _conflict_band(cur) and cur > r0:
                    scal[B_T_CR] = t
        else:
            scal[B_T_CR] = t
    return n


# ------------------------------------------------------------------------------------------
# Resolutions (BandsHysteresis.bandsHysteresis, resolutionsHysteresis,
# preferredDirectionHysteresis).


@njit(cache=True, inline="always")
def _below_corrective(r: int) -> bool:
    return r != UNKNOWN and _conflict_order(r) < MID


@njit(cache=True)
def _contiguous(rg: np.ndarray, clockwise: bool, start: int, stop: int) -> bool:
    """Walking the ranges from ``start`` to ``stop`` meets only regions below corrective."""
    size = rg.shape[0]
    i = start
    while i != stop and 0 <= i < size and _below_corrective(rg[i]):
        if clockwise:
            i += 1
            if i == size:
                i = 0
        else:
            i -= 1
            if i == -1:
                i = size - 1
    return 0 <= i < size and _below_corrective(rg[i])


@njit(cache=True)
def _resolution_persistence(scal: np.ndarray, lo: np.ndarray, hi: np.ndarray, rg: np.ndarray,
                            trk: float, t: float, nfactor: int, iu: int, il: int,
                            p: np.ndarray) -> None:
    delta = p[P_PREF_DELTA]
    raw_r, raw_l = scal[B_RAW_R], scal[B_RAW_L]
    t_dir = scal[B_T_DIR]
    if p[P_HYST_TIME] <= 0.0 or math.isnan(t_dir) or t <= t_dir or delta <= 0.0:
        scal[B_RES_L] = raw_l
        scal[B_NF_L] = nfactor
        scal[B_RES_R] = raw_r
        scal[B_NF_R] = nfactor
        scal[B_T_DIR] = math.nan
        return
    pref = scal[B_PREF] > 0.0
    young = t - t_dir < p[P_PERSISTENCE]
    if not _keeps(lo, hi, rg, trk, scal[B_RES_R], raw_r, 1.0,
                  young or scal[B_NF_R] < nfactor, pref, iu, delta):
        scal[B_RES_R] = raw_r
        scal[B_NF_R] = nfactor
    if not _keeps(lo, hi, rg, trk, scal[B_RES_L], raw_l, -1.0,
                  young or scal[B_NF_L] < nfactor, pref, il, delta):
        scal[B_RES_L] = raw_l
        scal[B_NF_L] = nfactor


@njit(cache=True)
def _keeps(lo: np.ndarray, hi: np.ndarray, rg: np.ndarray, trk: float, res: float, raw: float,
           side: float, recent: bool, pref: bool, start: int, delta: float) -> bool:
    """Whether the shown resolution ``res`` on one side (``side`` +1 right, -1 left) stays:
    both it and the raw one exist, it is still on that side of the track, it is recent (young
    or of a smaller n_factor) or lies less than ``delta`` beyond the raw one, and the walk from
    the raw one's range (``start``) to its range in the preferred direction meets only free
    ranges."""
    if not (math.isfinite(raw) and math.isfinite(res)):
        return False
    on_side = _to_the_left(trk, res) if side > 0 else _to_the_left(res, trk)
    if not (on_side and (recent or _lt5(_modulo(side * (res - raw), TWO_PI), delta))):
        return False
    idx = _index_of(lo, hi, rg, res)
    return 0 <= idx < rg.shape[0] and _contiguous(rg, pref, start, idx)


@njit(cache=True)
def _switch_direction(scal: np.ndarray, right: bool, t: float, nfactor: int) -> None:
    scal[B_PREF] = 1.0 if right else 0.0
    scal[B_T_DIR] = t
    if nfactor <= scal[B_NF_L]:
        scal[B_RES_L] = scal[B_RAW_L]
    if nfactor <= scal[B_NF_R]:
        scal[B_RES_R] = scal[B_RAW_R]


@njit(cache=True)
def _preferred_direction(scal: np.ndarray, trk: float, t: float, nfactor: int,
                         p: np.ndarray) -> None:
    delta = p[P_PREF_DELTA]
    raw_r, raw_l = scal[B_RAW_R], scal[B_RAW_L]
    pref = scal[B_PREF] > 0.0
    if not math.isfinite(raw_r) and not math.isfinite(raw_l):
        scal[B_T_DIR] = math.nan
        scal[B_PREF] = 0.0
    elif not math.isfinite(raw_r):
        if pref:
            _switch_direction(scal, False, t, nfactor)
    elif not math.isfinite(raw_l):
        if not pref:
            _switch_direction(scal, True, t, nfactor)
    else:
        d_r = _modulo(raw_r - trk, TWO_PI)
        d_l = _modulo(trk - raw_l, TWO_PI)
        actual = d_r < d_l or _eq5(d_r, d_l)
        t_dir = scal[B_T_DIR]
        if p[P_HYST_TIME] <= 0.0 or math.isnan(t_dir) or t < t_dir or delta <= 0.0:
            scal[B_PREF] = 1.0 if actual else 0.0
            scal[B_T_DIR] = t
        else:
            # Kept while young, while both sides are within delta of each other, or when the
            # other side has the greater n_factor; otherwise a change of side switches.
            keep = (t - t_dir < p[P_PERSISTENCE] or abs(d_r - d_l) < delta
                    or (pref and scal[B_NF_L] > scal[B_NF_R])
                    or (not pref and scal[B_NF_R] > scal[B_NF_L]))
            if not keep and pref != actual:
                _switch_direction(scal, actual, t, nfactor)


# ------------------------------------------------------------------------------------------
# One call.


@njit(cache=True)
def stateful_step(alert: np.ndarray, rows: np.ndarray, scal: np.ndarray, edges: np.ndarray,
                  own: np.ndarray, traffic: np.ndarray, t: float, p: np.ndarray):
    """One call of one ownship's stateful DAIDALUS at time ``t`` (s).

    ``alert`` is the ownship's table of alert-hysteresis rows, one per intruder it has ever
    had; ``rows[q]`` is the row of ``traffic[q]``. ``alert``, ``scal`` and ``edges`` are
    updated in place. Returns ``(levels, lo, hi, region, res_right, res_left, raw_right,
    raw_left, preferred_right, recovery, recovery_time, recovery_distance, n_factor)``: the
    hysteresis alert levels, the filtered bands (rad), the persistent resolutions (Fig. 4 uses
    these; +inf / -inf when none, NaN when not computed), the raw ones, the preferred direction
    and the stateless recovery of this call."""
    last = scal[B_LAST_TIME]
    if not math.isnan(last) and t <= last:
        # A repeated or earlier time resets every intruder's alert state too.
        alert[:] = hysteresis_init(alert.shape[0])
    if math.isnan(last) or t <= last or t - last > p[P_HYST_TIME]:
        band_state_reset(scal)
    scal[B_LAST_TIME] = t
    m = rows.shape[0]
    pair = np.empty((m, alert.shape[1]))
    for q in range(m):
        pair[q] = alert[rows[q]]
    intervals = conflict_intervals(own, traffic, p)
    levels = hysteresis_step(pair, intervals, t, p)
    # The early alerting time counts for a conflict aircraft only once its level has been
    # shown at an earlier call (DaidalusCore.conflict_aircraft with hysteresis).
    band_levels = levels.copy()
    for q in range(m):
        alert[rows[q]] = pair[q]
        if not pair[q, S_INIT_TIME] < t:
            band_levels[q] = 0
    trk = _track(own[2], own[3])
    near = may_band(own, traffic, intervals, p)
    kept = 0
    for q in range(m):
        kept += near[q]
    if kept == 0:
        # No intruder can take part in any band: the raw bands are NONE all round.
        rlo = np.zeros(1)
        rhi = np.full(1, TWO_PI)
        rrg = np.full(1, NONE, dtype=np.int64)
        recovery, rtime, rdist, nfactor = False, math.nan, math.nan, -1
    else:
        # Intruders too far to take part are left out (the same regions, less work).
        sub = np.empty((kept, 4))
        sub_levels = np.empty(kept, dtype=np.int64)
        j = 0
        for q in range(m):
            if near[q]:
                sub[j] = traffic[q]
                sub_levels[j] = band_levels[q]
                j += 1
        regions, maxk, closed, recovery, rtime, rdist, nfactor = band_gaps(own, sub,
                                                                           sub_levels, p)
        rlo, rhi, rrg = ranges_from_gaps(regions, trk, p[P_STEP], maxk, closed)
    nr = rlo.shape[0]
    cap = nr + 8 + 2 * int(scal[B_NEDGES])
    val = np.empty(cap, dtype=np.float64)
    cl = np.empty(cap, dtype=np.int64)
    cr = np.empty(cap, dtype=np.int64)
    val[0], cl[0], cr[0] = 0.0, rrg[nr - 1], rrg[0]
    for j in range(1, nr):
        val[j], cl[j], cr[j] = rlo[j], rrg[j - 1], rrg[j]
    val[nr], cl[nr], cr[nr] = TWO_PI, rrg[nr - 1], rrg[0]
    n = nr + 1
    m_, n_ = int(p[P_M]), int(p[P_N])
    if p[P_HYST_TIME] > 0.0 and 0 < m_ <= n_:
        n = _m_of_n(scal, edges, val, cl, cr, n, m_, n_)
    n = _persistence(scal, val, cl, cr, n, trk, t, p)
    lo, hi, rg = _cv_ranges(val, cl, cr, n, recovery)
    idx = _index_of(lo, hi, rg, trk)
    if not math.isnan(scal[B_T_CR]):
        _remember_band(scal, lo, hi, rg, idx)
    raw_r, raw_l, iu, il = resolution_indices(lo, hi, rg, trk, idx)
    scal[B_RAW_R] = raw_r
    scal[B_RAW_L] = raw_l
    _resolution_persistence(scal, lo, hi, rg, trk, t, nfactor, iu, il, p)
    _preferred_direction(scal, trk, t, nfactor, p)
    return (levels, lo, hi, rg, scal[B_RES_R], scal[B_RES_L], raw_r, raw_l, scal[B_PREF] > 0.0,
            recovery, rtime, rdist, nfactor)
