"""The DAA parameter vector that every numba kernel takes, built from the model's ``Daa`` table.

Kernels compiled with numba cannot take a frozen dataclass, so the parameters travel as one
float64 vector ``p`` (SI units: m, s, rad). The ``P_*`` constants below index it; the vector is
built once per DTHR variant by :func:`params_array` and is read-only afterwards.
"""

from __future__ import annotations

import math

import numpy as np

from aamverify.errors import InputError
from aamverify.model import FT_M, NMI_M, Daa

__all__ = [
    "MAX_N",
    "NP",
    "P_ALERT2",
    "P_BANDS_HYSTERESIS",
    "P_BANDS_PERSISTENCE",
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
    "P_PREF_DELTA",
    "P_REC_RESOLUTION",
    "P_REC_STABILITY",
    "P_SPEED",
    "P_STEP",
    "P_TTHR",
    "P_TURN_RATE",
    "params_array",
]

P_DTHR = 0
"""Well-clear distance threshold DTHR (m); also the recovery cylinder (min_horizontal_recovery)."""
P_TTHR = 1
"""Modified-tau threshold TTHR (s)."""
P_LOOKAHEAD = 2
"""Lookahead time of detection and bands (s)."""
P_ALERT2 = 3
"""Alerting time of level 2, corrective, region MID (s)."""
P_ALERT3 = 4
"""Alerting time of level 3, warning, region NEAR (s)."""
P_EARLY2 = 5
"""Early alerting time of level 2, used by hysteresis (s)."""
P_EARLY3 = 6
"""Early alerting time of level 3, used by hysteresis (s)."""
P_STEP = 7
"""Track step of the bands (rad)."""
P_TURN_RATE = 8
"""Turn rate of the kinematic turn (rad/s); the turn radius is ground speed / turn rate."""
P_SPEED = 9
"""Nominal ground speed of the model's aircraft (m/s). Informative only: the kernels use each
ownship's actual ground speed |v|, as DAIDALUS does."""
P_REC_STABILITY = 10
"""Recovery stability time added to the earliest recovery time (s)."""
P_NMAC = 11
"""Horizontal NMAC distance, the floor of the shrinking recovery cylinder (m)."""
P_MIN_H_RECOVERY = 12
"""Initial radius of the recovery cylinder, min_horizontal_recovery (m) = DTHR here."""
P_CA_FACTOR = 13
"""Fraction by which the recovery cylinder shrinks per round (collision-avoidance factor)."""
P_M = 14
"""M of the M-of-N alert filter."""
MAX_N = 20
"""Largest N of the M-of-N filter that the alert state layout holds."""
P_N = 15
"""N of the M-of-N alert filter (at most :data:`MAX_N`)."""
P_PERSISTENCE = 16
"""Persistence time before a lower alert level replaces a higher one (s)."""
P_HYST_TIME = 17
"""Hysteresis time: a gap longer than this between updates resets the alert state (s)."""
P_MAX_LEFT = 18
"""How far to the left of the current track the bands reach (rad; pi = all round)."""
P_MAX_RIGHT = 19
"""How far to the right of the current track the bands reach (rad)."""
P_REC_RESOLUTION = 20
"""Resolution of the binary search for the earliest recovery time (s)."""
P_MIN_V_RECOVERY = 21
"""Vertical size of the recovery cylinder (m); DO-365B's 450 ft. It never bounds anything at
equal altitude, but it takes part in the loop that shrinks the cylinder, as in DAIDALUS."""
P_NMAC_V = 22
"""Vertical NMAC (m); DO-365B's 100 ft, the floor of the vertical recovery size."""
P_BANDS_PERSISTENCE = 23
"""1.0 when a conflict band holding the current track persists (DAIDALUS bands_persistence)."""
P_PREF_DELTA = 24
"""Preferred-direction and resolution persistence margin (rad; DAIDALUS
persistence_preferred_hdir)."""
P_BANDS_HYSTERESIS = 25
"""1.0 when the closed loop runs the stateful bands and resolutions (the default), 0.0 for the
alert-hysteresis-only variant (stateless bands)."""
NP = 26
"""Length of the parameter vector."""

# DAIDALUS DO-365B constants that the paper's model leaves implicit (horizontal plane).
_RECOVERY_SEARCH_RESOLUTION_S = 0.5
_MIN_VERTICAL_RECOVERY_FT = 450.0
_VERTICAL_NMAC_FT = 100.0
_HALF_TURN_RAD = math.pi


def params_array(daa: Daa, dthr_nmi: float, speed_mps: float, turn_rate_deg_s: float) -> np.ndarray:
    """The float64 parameter vector for one DTHR variant of ``daa`` (see the ``P_*`` indices).

    ``dthr_nmi`` must be one of ``daa.dthr_nmi``; ``speed_mps`` and ``turn_rate_deg_s`` usually
    come from the model's ``[aircraft]`` table (``ground_speed_mps``, ``turn_rate_deg_s``).
    """
    daa.check_dthr(dthr_nmi)
    if not (turn_rate_deg_s > 0 and math.isfinite(turn_rate_deg_s)):
        raise InputError(f"turn rate {turn_rate_deg_s!r} deg/s is out of range: allowed > 0")
    if not (speed_mps > 0 and math.isfinite(speed_mps)):
        raise InputError(f"speed {speed_mps!r} m/s is out of range: allowed > 0")
    m, n = daa.m_of_n
    if n > MAX_N:
        raise InputError(f"[daa] m_of_n N = {n} is out of range: allowed <= {MAX_N}")
    dthr = dthr_nmi * NMI_M
    p = np.zeros(NP, dtype=np.float64)
    p[P_DTHR] = dthr
    p[P_TTHR] = daa.tthr_s
    p[P_LOOKAHEAD] = daa.lookahead_s
    p[P_ALERT2] = daa.alert_time_level2_s
    p[P_ALERT3] = daa.alert_time_level3_s
    p[P_EARLY2] = daa.early_alert_time_level2_s
    p[P_EARLY3] = daa.early_alert_time_level3_s
    p[P_STEP] = math.radians(daa.step_deg)
    p[P_TURN_RATE] = math.radians(turn_rate_deg_s)
    p[P_SPEED] = speed_mps
    p[P_REC_STABILITY] = daa.recovery_stability_s
    p[P_NMAC] = daa.nmac_m
    p[P_MIN_H_RECOVERY] = dthr
    p[P_CA_FACTOR] = daa.recovery_shrink_factor
    p[P_M] = m
    p[P_N] = n
    p[P_PERSISTENCE] = daa.persistence_s
    p[P_HYST_TIME] = daa.hysteresis_reset_s
    p[P_MAX_LEFT] = _HALF_TURN_RAD
    p[P_MAX_RIGHT] = _HALF_TURN_RAD
    p[P_REC_RESOLUTION] = _RECOVERY_SEARCH_RESOLUTION_S
    p[P_MIN_V_RECOVERY] = _MIN_VERTICAL_RECOVERY_FT * FT_M
    p[P_NMAC_V] = _VERTICAL_NMAC_FT * FT_M
    p[P_BANDS_PERSISTENCE] = 1.0 if daa.bands_persistence else 0.0
    p[P_PREF_DELTA] = math.radians(daa.preferred_direction_persistence_deg)
    p[P_BANDS_HYSTERESIS] = 1.0 if daa.bands_hysteresis else 0.0
    return p
