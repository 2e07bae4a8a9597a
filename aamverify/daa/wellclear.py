"""Well-clear (WCV_TAUMOD) and cylinder detectors in the horizontal plane, as numba kernels.

All functions take the *relative* state of one ownship-intruder pair, ``s = s_own - s_int`` (m)
and ``v = v_own - v_int`` (m/s), and return plain floats or booleans; intervals are
``(t_in, t_out)`` pairs in seconds and are a conflict when :func:`conflict` holds. The formulas
are DAIDALUS v2.0.4's (WCV_TAUMOD, WCV_tvar, CD3D) at equal altitude, see docs/daa.md.
"""

from __future__ import annotations

import math

from numba import njit

__all__ = [
    "PRECISION13",
    "PRECISION5",
    "almost_equals",
    "almost_equals_ulps",
    "almost_less",
    "conflict",
    "conflict_before",
    "cylinder_interval",
    "cylinder_violation",
    "taumod_interval",
    "wcv_interval",
    "wcv_violation",
]

PRECISION13 = 16348
"""DAIDALUS' default tolerance of its "almost" comparisons, in units in the last place."""
PRECISION5 = 1 << 40
"""DAIDALUS' tolerance (ulps) for band edges and resolutions (DaidalusParameters.ALMOST_),
about 5 significant digits: 0.056 deg just below 360 deg."""
_TWO52 = 4503599627370496


# _lex and almost_equals_ulps are calls, not numba-inlined as the comparisons below are: inlined
# at every nested call site of the band kernels (some 60 copies in _any_free_gap alone), numba's
# IR inliner took 41 s to compile that one kernel and 211 s the closed loop's; 96 s now, and
# the loop runs as fast (benchmarks/campaign.py; the rare near-equal case pays one call).
@njit(cache=True)
def _lex(x: float) -> int:
    """The double's bit pattern as an ordered integer (negative numbers mirrored)."""
    if x == 0.0:
        return 0
    m, e = math.frexp(abs(x))
    bits = (e + 1022) * _TWO52 + int((2.0 * m - 1.0) * _TWO52)
    return bits if x > 0.0 else -bits


@njit(cache=True)
def almost_equals_ulps(a: float, b: float, ulps: int) -> bool:
    """a and b at most ``ulps`` representable doubles apart (Util.almost_equals)."""
    if a == b:
        return True
    if not (math.isfinite(a) and math.isfinite(b)):
        return False
    if abs(a - b) > 1e-3 * max(abs(a), abs(b)) or (a > 0.0) != (b > 0.0):
        return False
    return abs(_lex(a) - _lex(b)) <= ulps


@njit(cache=True, inline="always")
def almost_equals(a: float, b: float) -> bool:
    """a and b equal up to DAIDALUS' default tolerance (16348 ulps, about 4e-12 relative).
    The two common answers are decided here, inline, exactly as :func:`almost_equals_ulps`
    decides them (equal; farther apart than 1e-3 relative); NaN and inf fall through to it."""
    if a == b:
        return True
    if abs(a - b) > 1e-3 * max(abs(a), abs(b)):
        return False
    return almost_equals_ulps(a, b, PRECISION13)


@njit(cache=True, inline="always")
def almost_less(a: float, b: float) -> bool:
    """a < b and not almost equal."""
    if not a < b:
        return False
    if b - a > 1e-9 * (abs(a) + abs(b)):  # far beyond 16348 ulps: certainly not equal
        return True
    return not almost_equals(a, b)


@njit(cache=True, inline="always")
def conflict(t_in: float, t_out: float) -> bool:
    """An interval ``(t_in, t_out)`` is a conflict (LossData.conflict)."""
    return almost_less(t_in, t_out)


@njit(cache=True, inline="always")
def conflict_before(t_in: float, t_out: float, t: float) -> bool:
    """The conflict starts before ``t``, or at 0 (LossData.conflictBefore)."""
    return (t_in == 0.0 or almost_less(t_in, t)) and almost_less(t_in, t_out)


@njit(cache=True)
def _theta_exit(sx: float, sy: float, vx: float, vy: float, d: float) -> float:
    """Time at which straight relative motion leaves the circle of radius d (NaN if never)."""
    a = vx * vx + vy * vy
    b = sx * vx + sy * vy
    disc = d * d * a - (sx * vy - sy * vx) ** 2
    if a == 0.0 or disc < 0.0:
        return math.nan
    return (-b + math.sqrt(disc)) / a


@njit(cache=True)
def taumod_interval(sx: float, sy: float, vx: float, vy: float, dthr: float, tthr: float,
                    t: float) -> tuple[float, float]:
    """Interval of well-clear violation over ``[0, t]`` (WCV_TAUMOD.horizontal_WCV_interval)."""
    sqs = sx * sx + sy * sy
    sdotv = sx * vx + sy * vy
    sqd = dthr * dthr
    a = vx * vx + vy * vy
    b = 2.0 * sdotv + tthr * a
    c = sqs + tthr * sdotv - sqd
    if almost_equals(a, 0.0) and sqs <= sqd:
        return 0.0, t
    if sqs <= sqd:
        return 0.0, min(t, _theta_exit(sx, sy, vx, vy, dthr))
    discr = b * b - 4.0 * a * c
    if sdotv >= 0.0 or discr < 0.0 or a == 0.0:
        # a == 0 with s·v < 0: a relative speed so small (below 1e-154 m/s) that |v|² is 0;
        # outside DTHR such a pair never gets in. DAIDALUS's entry time is then +inf or NaN
        # (IEEE division by 0), never <= t: no loss, as here (the kernel would raise)
        return t, 0.0
    tin = (-b - math.sqrt(discr)) / (2.0 * a)
    delta = sqd * a - (sx * vy - sy * vx) ** 2
    if delta >= 0.0 and tin <= t:
        return max(0.0, tin), min(t, _theta_exit(sx, sy, vx, vy, dthr))
    return t, 0.0


@njit(cache=True)
def wcv_violation(sx: float, sy: float, vx: float, vy: float, dthr: float, tthr: float) -> bool:
    """Loss of well-clear now: |s| <= DTHR, or dcpa <= DTHR and 0 <= tau_mod <= TTHR."""
    if math.sqrt(sx * sx + sy * sy) <= dthr:
        return True
    a = vx * vx + vy * vy
    sdotv = sx * vx + sy * vy
    tcpa = 0.0 if almost_equals(a, 0.0) else -sdotv / a
    dcpa = math.sqrt((sx + tcpa * vx) ** 2 + (sy + tcpa * vy) ** 2)
    if dcpa <= dthr:
        taumod = (dthr * dthr - (sx * sx + sy * sy)) / sdotv if sdotv < 0.0 else -1.0
        return 0.0 <= taumod <= tthr
    return False


@njit(cache=True)
def wcv_interval(sx: float, sy: float, vx: float, vy: float, dthr: float, tthr: float,
                 b: float, t: float) -> tuple[float, float]:
    """Interval of well-clear violation over ``[b, t]`` of the straight relative motion whose
    state at time 0 is ``(s, v)`` (WCV_tvar.WCV_interval; empty when it is not a conflict)."""
    if almost_equals(b, t):
        if wcv_violation(sx + b * vx, sy + b * vy, vx, vy, dthr, tthr):
            return b, t
        return t, b
    tin, tout = taumod_interval(sx + b * vx, sy + b * vy, vx, vy, dthr, tthr, t - b)
    return tin + b, tout + b


@njit(cache=True)
def cylinder_violation(sx: float, sy: float, d: float) -> bool:
    """Inside the (infinitely tall, at equal altitude) cylinder of radius d: |s| < d."""
    return sx * sx + sy * sy < d * d


@njit(cache=True)
def cylinder_interval(sx: float, sy: float, vx: float, vy: float, d: float,
                      b: float, t: float) -> tuple[float, float]:
    """Interval inside the cylinder of radius d over ``[b, t]`` (CD3D.detection at equal
    altitude)."""
    if not (b >= 0.0 and b < t):
        return t + 1.0, b
    sqs = sx * sx + sy * sy
    a = vx * vx + vy * vy
    if almost_equals(a, 0.0):
        if not almost_equals(sqs, d * d) and sqs < d * d:
            return b, t
        return t + 1.0, b
    sdotv = sx * vx + sy * vy
    delta = d * d * a - (sx * vy - sy * vx) ** 2
    if delta > 0.0:
        root = math.sqrt(delta)
        td1 = (-sdotv - root) / a
        td2 = (-sdotv + root) / a
        return min(max(td1, b), t), max(min(td2, t), b)
    return t + 1.0, b
