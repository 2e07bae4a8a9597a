"""Alert levels (DO-365B Phase I, equal altitude), stateless and with hysteresis (numba).

Levels: 3 (warning, region NEAR) when the well-clear conflict starts before the level-3 alerting
time; 2 (corrective, MID) before the level-2 alerting time; else 0. Level 1 (preventive) has the
same horizontal thresholds and alerting time as level 2, so at equal altitude it never shows.

Hysteresis (DAIDALUS HysteresisData + MofN) keeps one state row of ``K`` float64 per
ownship-intruder pair:

=====================  ======================================================================
``S_LAST_TIME`` (0)    time of the last update (NaN: never updated)
``S_INIT_TIME`` (1)    time at which the level now shown was first reached (NaN: none)
``S_LAST_VALUE`` (2)   level now shown (-1 before the first update)
``S_MAX`` (3)          largest raw level seen since the last reset (M-of-N bookkeeping)
``S_QUEUE`` (4 ...)    the last N raw levels, oldest first (N = p[P_N] <= MAX_N); -1 = empty
=====================  ======================================================================
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from aamverify.daa.params import (
    MAX_N,
    P_ALERT2,
    P_ALERT3,
    P_DTHR,
    P_EARLY2,
    P_EARLY3,
    P_HYST_TIME,
    P_LOOKAHEAD,
    P_M,
    P_N,
    P_PERSISTENCE,
    P_TTHR,
)
from aamverify.daa.wellclear import conflict_before, wcv_interval

__all__ = [
    "K",
    "MAX_N",
    "S_INIT_TIME",
    "S_LAST_TIME",
    "S_LAST_VALUE",
    "S_MAX",
    "S_QUEUE",
    "alert_levels_raw",
    "conflict_intervals",
    "hysteresis_init",
    "hysteresis_step",
    "level_of_interval",
]

S_LAST_TIME, S_INIT_TIME, S_LAST_VALUE, S_MAX, S_QUEUE = 0, 1, 2, 3, 4
K = S_QUEUE + MAX_N
"""Width of one hysteresis state row."""


@njit(cache=True)
def conflict_intervals(own: np.ndarray, traffic: np.ndarray, p: np.ndarray) -> np.ndarray:
    """Well-clear violation interval ``[t_in, t_out]`` of each intruder over ``[0, lookahead]``
    (rows of ``(n, 2)``, seconds; ``t_in > t_out`` or almost equal when there is none).

    ``own`` is ``[x, y, vx, vy]`` (m, m/s); ``traffic`` rows likewise."""
    n = traffic.shape[0]
    out = np.empty((n, 2), dtype=np.float64)
    for i in range(n):
        tin, tout = wcv_interval(own[0] - traffic[i, 0], own[1] - traffic[i, 1],
                                 own[2] - traffic[i, 2], own[3] - traffic[i, 3],
                                 p[P_DTHR], p[P_TTHR], 0.0, p[P_LOOKAHEAD])
        out[i, 0] = tin
        out[i, 1] = tout
    return out


@njit(cache=True)
def level_of_interval(t_in: float, t_out: float, alert3: float, alert2: float) -> int:
    """Level 3 if the conflict starts before ``alert3``, 2 if before ``alert2``, else 0."""
    if conflict_before(t_in, t_out, alert3):
        return 3
    if conflict_before(t_in, t_out, alert2):
        return 2
    return 0


@njit(cache=True)
def alert_levels_raw(own: np.ndarray, traffic: np.ndarray, p: np.ndarray) -> np.ndarray:
    """Stateless alert level (0, 2 or 3) of each intruder; rows ``[x, y, vx, vy]`` (m, m/s)."""
    iv = conflict_intervals(own, traffic, p)
    n = traffic.shape[0]
    out = np.zeros(n, dtype=np.int64)
    for i in range(n):
        out[i] = level_of_interval(iv[i, 0], iv[i, 1], p[P_ALERT3], p[P_ALERT2])
    return out


@njit(cache=True)
def hysteresis_init(n: int) -> np.ndarray:
    """``n`` fresh hysteresis state rows (never updated)."""
    state = np.full((n, K), -1.0, dtype=np.float64)
    for i in range(n):
        state[i, S_LAST_TIME] = math.nan
        state[i, S_INIT_TIME] = math.nan
    return state


@njit(cache=True)
def _mofn_reset(row: np.ndarray, val: int, m: int, n: int) -> None:
    row[S_MAX] = val
    for j in range(n):
        row[S_QUEUE + j] = val if j < m else -1.0
    row[S_INIT_TIME] = math.nan
    row[S_LAST_TIME] = math.nan
    row[S_LAST_VALUE] = -1.0


@njit(cache=True)
def _mofn(row: np.ndarray, value: int, m: int, n: int) -> int:
    """Push ``value`` and return the largest level reached by at least m of the last n."""
    if value > row[S_MAX]:
        row[S_MAX] = value
    for j in range(n - 1):
        row[S_QUEUE + j] = row[S_QUEUE + j + 1]
    row[S_QUEUE + n - 1] = value
    top = int(row[S_MAX])
    if top < 0:
        return top
    for level in range(top, -1, -1):
        count = 0
        for j in range(n):
            if row[S_QUEUE + j] >= level:
                count += 1
        if count >= m:
            return level
    return -1


@njit(cache=True)
def hysteresis_step(state: np.ndarray, intervals: np.ndarray, t: float,
                    p: np.ndarray) -> np.ndarray:
    """Update the state rows in place at time ``t`` (s) and return the displayed levels.

    ``intervals`` are the intruders' conflict intervals from :func:`conflict_intervals`, in the
    same order as the state rows. A level already shown is kept while the conflict starts before
    its early alerting time; M-of-N, persistence and the reset after a gap of more than the
    hysteresis time (or a step back in time) follow DAIDALUS' HysteresisData. A second call
    at the same ``t`` returns the levels of the first and changes nothing."""
    m = int(p[P_M])
    n = int(p[P_N])
    hyst = p[P_HYST_TIME]
    persistence = p[P_PERSISTENCE]
    count = intervals.shape[0]
    out = np.zeros(count, dtype=np.int64)
    for i in range(count):
        row = state[i]
        last_time = row[S_LAST_TIME]
        shown = int(row[S_LAST_VALUE])
        if last_time == t:
            # Already updated at this time: the level stands (isUpdatedAtCurrentTime).
            out[i] = shown
            continue
        fresh = not math.isnan(last_time) and last_time < t
        a3 = p[P_EARLY3] if fresh and shown == 3 else p[P_ALERT3]
        a2 = p[P_EARLY2] if fresh and shown == 2 else p[P_ALERT2]
        tin = intervals[i, 0]
        tout = intervals[i, 1]
        if conflict_before(tin, tout, a3):
            raw = 3
        elif conflict_before(tin, tout, a2):
            raw = 2
        else:
            raw = 0
        if math.isnan(last_time) or t <= last_time or t - last_time > hyst:
            _mofn_reset(row, raw, m, n)
        value = _mofn(row, raw, m, n)
        init_time = row[S_INIT_TIME]
        last_value = int(row[S_LAST_VALUE])
        if value < 0:
            row[S_LAST_VALUE] = raw
            row[S_INIT_TIME] = math.nan
        elif (not math.isnan(init_time) and last_value > 0 and value < last_value
              and t >= init_time and t - init_time < persistence):
            pass
        else:
            if value > 0 and value > last_value:
                row[S_INIT_TIME] = t
            row[S_LAST_VALUE] = max(0, value)
        row[S_LAST_TIME] = t
        out[i] = int(row[S_LAST_VALUE])
    return out
