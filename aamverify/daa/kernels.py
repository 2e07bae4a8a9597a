"""The DAA kernels a numba-jitted simulator calls: a stable contract.

Units and conventions (SI inside): positions in m, velocities in m/s, times in s, angles in rad;
x East, y North; track angles clockwise from North in [0, 2 pi). A state row is
``[x, y, vx, vy]`` (float64); ``own`` is one such row (shape (4,)), ``traffic`` an array of rows
(shape (n, 4), n >= 0, C-contiguous float64). ``p`` is the float64 parameter vector from
:func:`params_array` (indices ``P_*``, documented in :mod:`aamverify.daa.params`).

Contract (all but ``params_array`` are ``@njit(cache=True)`` and callable from nopython code):

``params_array(daa, dthr_nmi, speed_mps, turn_rate_deg_s) -> float64[NP]``
    Python only. ``daa`` is ``load_model(...).daa``; ``dthr_nmi`` one of ``daa.dthr_nmi``;
    ``speed_mps``/``turn_rate_deg_s`` usually ``model.aircraft.ground_speed_mps`` /
    ``turn_rate_deg_s``. The kernels turn at ``p[P_TURN_RATE]`` with radius ``|v_own| / rate``.

``alert_levels_raw(own, traffic, p) -> int64[n]``
    Stateless alert level of each intruder: 3 (warning, NEAR), 2 (corrective, MID) or 0.

``conflict_intervals(own, traffic, p) -> float64[n, 2]``
    Companion of the hysteresis: each intruder's well-clear violation interval
    ``[t_in, t_out]`` over ``[0, lookahead]`` (t_in >= t_out when there is none).

``hysteresis_init(n) -> float64[n, K]``
    ``n`` fresh hysteresis state rows, one per (ownship, intruder) pair. Layout (``K`` = 24):
    ``S_LAST_TIME`` 0 (NaN = never updated), ``S_INIT_TIME`` 1, ``S_LAST_VALUE`` 2 (level shown,
    -1 before the first update), ``S_MAX`` 3, ``S_QUEUE`` 4..4+N-1 (last N raw levels, oldest
    first). Keep a row per pair and pass the rows of one ownship's intruders, in order.

``hysteresis_step(state, intervals, t, p) -> int64[n]``
    Updates ``state`` (float64[n, K]) in place at time ``t`` and returns the displayed levels:
    early alerting times for a level being shown (75 s level 2, 55 s level 3), M-of-N (2 of 4,
    seeded so the first call passes), 4 s persistence before lowering, reset after a gap of more
    than 5 s. ``intervals`` is :func:`conflict_intervals` of the same intruders.

``resolutions(own, traffic, levels, p) -> (float, float)``
    Right and left resolution tracks (rad, clockwise from North, in [0, 2 pi)); ``np.inf``
    (positive, on either side) when none exists on that side -- the full bands and the
    conformance files say ``-inf`` for the left; ``np.nan`` (both) when not computed because
    the current track is not MID or worse. ``levels`` (int64[n]) are the alert levels in
    force (raw from ``alert_levels_raw``, or displayed from ``hysteresis_step``): an intruder
    is a conflict aircraft of region L when its conflict starts before level L's alerting
    time, or before the early alerting time while L is its level, as DAIDALUS does with
    hysteresis. Equal to the full bands' ``resolution_deg`` (a test holds them together).
    The ownship's ground speed must be > 0 (its track defines the lattice).

``band_state_init() -> (scal float64[NB], edges float64[MAX_EDGES, EDGE_WIDTH])``,
``band_state_reset(scal)``, ``stateful_step(alert, rows, scal, edges, own, traffic, t, p)``
    One ownship's stateful DAIDALUS (bands and resolutions with hysteresis, the closed-loop
    default): see :mod:`aamverify.daa.stateful`. ``alert`` is the ownship's table of
    hysteresis rows (one per intruder it may meet), ``rows`` the row of each traffic aircraft.

``bands_core(own, traffic, levels, p)``
    The full bands: ``(low, high, region, right, left, recovery, recovery_time,
    recovery_distance, n_factor)`` (see :mod:`aamverify.daa.bands`).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from aamverify.daa.alerting import (
    S_INIT_TIME,
    S_LAST_TIME,
    S_LAST_VALUE,
    S_MAX,
    S_QUEUE,
    K,
    alert_levels_raw,
    conflict_intervals,
    hysteresis_init,
    hysteresis_step,
)
from aamverify.daa.bands import (
    _track,
    band_gaps,
    bands_core,
    current_track_clear,
    ranges_from_gaps,
    resolutions_from_ranges,
)
from aamverify.daa.params import (
    NP,
    P_ALERT2,
    P_ALERT3,
    P_BANDS_HYSTERESIS,
    P_BANDS_PERSISTENCE,
    P_CA_FACTOR,
    P_DTHR,
    P_EARLY2,
    P_EARLY3,
    P_HYST_TIME,
    P_LOOKAHEAD,
    P_M,
    P_MAX_LEFT,
    P_MAX_RIGHT,
    P_MIN_H_RECOVERY,
    P_MIN_V_RECOVERY,
    P_N,
    P_NMAC,
    P_NMAC_V,
    P_PERSISTENCE,
    P_PREF_DELTA,
    P_REC_RESOLUTION,
    P_REC_STABILITY,
    P_SPEED,
    P_STEP,
    P_TTHR,
    P_TURN_RATE,
    params_array,
)
from aamverify.daa.stateful import (
    EDGE_WIDTH,
    MAX_EDGES,
    NB,
    band_state_init,
    band_state_reset,
    stateful_step,
)

__all__ = [
    "EDGE_WIDTH",
    "K",
    "MAX_EDGES",
    "NB",
    "P_BANDS_HYSTERESIS",
    "P_BANDS_PERSISTENCE",
    "P_PREF_DELTA",
    "NP",
    "P_ALERT2",
    "P_ALERT3",
    "P_CA_FACTOR",
    "P_DTHR",
    "P_EARLY2",
    "P_EARLY3",
    "P_HYST_TIME",
    "P_LOOKAHEAD",
    "P_M",
    "P_MAX_LEFT",
    "P_MAX_RIGHT",
    "P_MIN_H_RECOVERY",
    "P_MIN_V_RECOVERY",
    "P_N",
    "P_NMAC",
    "P_NMAC_V",
    "P_PERSISTENCE",
    "P_REC_RESOLUTION",
    "P_REC_STABILITY",
    "P_SPEED",
    "P_STEP",
    "P_TTHR",
    "P_TURN_RATE",
    "S_INIT_TIME",
    "S_LAST_TIME",
    "S_LAST_VALUE",
    "S_MAX",
    "S_QUEUE",
    "alert_levels_raw",
    "band_state_init",
    "band_state_reset",
    "bands_core",
    "conflict_intervals",
    "hysteresis_init",
    "hysteresis_step",
    "params_array",
    "resolutions",
    "stateful_step",
]


@njit(cache=True)
def resolutions(own: np.ndarray, traffic: np.ndarray, levels: np.ndarray,
                p: np.ndarray) -> tuple[float, float]:
    """(right, left) resolution tracks in rad; inf when none exists; NaN when not computed.

    Fast path: when no intruder is a conflict aircraft and the tracks one step either side
    are free, the current track is NONE and (NaN, NaN) is returned without the bands."""
    if current_track_clear(own, traffic, levels, p):
        return np.nan, np.nan
    regions, maxk, closed, _, _, _, _ = band_gaps(own, traffic, levels, p)
    trk = _track(own[2], own[3])
    lo, hi, rg = ranges_from_gaps(regions, trk, p[P_STEP], maxk, closed)
    right, left = resolutions_from_ranges(lo, hi, rg, trk)
    return right, abs(left)
