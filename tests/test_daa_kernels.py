"""DAA kernels: analytic encounters, invariances of the bands, and the alerting hysteresis."""

import math
from functools import cache

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from aamverify.daa import kernels as kx
from aamverify.daa.bands import NEAR, REGION_NAMES, bands_core
from aamverify.daa.conformance import _bands_match
from aamverify.daa.wellclear import taumod_interval
from aamverify.model import NMI_M, load_model


@cache
def params(dthr: float = 0.66):
    m = load_model(None)
    return kx.params_array(m.daa, dthr, m.aircraft.ground_speed_mps, m.aircraft.turn_rate_deg_s)


def bands_deg(own, traffic, p):
    levels = kx.alert_levels_raw(own, traffic, p)
    lo, hi, rg, right, left, rec, rtime, rdist, nf = bands_core(own, traffic, levels, p)
    bands = [[math.degrees(a), math.degrees(b), REGION_NAMES[r]]
             for a, b, r in zip(lo, hi, rg, strict=True)]
    return levels, bands, right, left, (rec, rtime, nf)


HEAD_ON = (np.array([0.0, 0.0, 0.0, 44.4]), np.array([[0.0, 8000.0, 0.0, -44.4]]))


def test_head_on_conflict_interval():
    p = params()
    iv = kx.conflict_intervals(*HEAD_ON, p)
    assert iv[0] == pytest.approx([50.33, 103.85], abs=0.01)
    assert list(kx.alert_levels_raw(*HEAD_ON, p)) == [2]


def test_head_on_closed_form_matches_the_spec():
    """t_in = (-b - sqrt(b^2 - 4ac)) / 2a and the exit of the DTHR circle, as daa-spec.md."""
    d, tthr, s, v = 0.66 * NMI_M, 35.0, -8000.0, 88.8
    a, b, c = v * v, 2 * s * v + tthr * v * v, s * s + tthr * s * v - d * d
    t_in = (-b - math.sqrt(b * b - 4 * a * c)) / (2 * a)
    t_out = (-s * v + math.sqrt(d * d * v * v)) / (v * v)
    assert taumod_interval(0.0, s, 0.0, v, d, tthr, 180.0) == pytest.approx((t_in, t_out))


def test_head_on_bands_at_18_degrees():
    """The instantaneous edges, 8000 sin(theta/2) = DTHR (theta ~ 17.6 deg), show as +-18 deg
    on the 1 deg lattice; the resolutions are those edges."""
    theta = math.degrees(2 * math.asin(0.66 * NMI_M / 8000))
    assert theta == pytest.approx(17.58, abs=0.01)
    levels, bands, right, left, rec = bands_deg(*HEAD_ON, params())
    assert [(round(a, 6), round(b, 6), r) for a, b, r in bands] == [
        (0.0, 18.0, "MID"), (18.0, 342.0, "NONE"), (342.0, 360.0, "MID")]
    assert math.degrees(right) == pytest.approx(18.0)
    assert math.degrees(left) == pytest.approx(342.0)
    assert rec[0] is False


def test_no_traffic_is_all_clear():
    p = params()
    own = np.array([0.0, 0.0, 30.0, 30.0])
    levels, bands, right, left, _ = bands_deg(own, np.zeros((0, 4)), p)
    assert len(levels) == 0 and bands == [[0.0, 360.0, "NONE"]]
    assert math.isnan(right) and math.isnan(left)


def test_loss_of_well_clear_gives_recovery():
    p = params()
    own = np.array([0.0, 0.0, 0.0, 44.4])
    crossing = np.array([[0.0, 1000.0, 30.0, 0.0]])  # inside DTHR: recovery, cylinder shrunk
    levels, bands, right, left, (rec, rtime, nf) = bands_deg(own, crossing, p)
    assert list(levels) == [3] and rec is True and nf == 5 and 0 < rtime < 180
    assert [r for _, _, r in bands] == ["NEAR", "RECOVERY", "NEAR"]
    head_on = np.array([[0.0, 600.0, 0.0, -44.4]])  # NMAC unavoidable: no recovery track
    levels, bands, right, left, (rec, rtime, nf) = bands_deg(own, head_on, p)
    assert rec is True and rtime == -math.inf and bands == [[0.0, 360.0, "NEAR"]]
    assert right == math.inf and left == -math.inf
    assert kx.resolutions(own, head_on, levels, p) == (math.inf, math.inf)


# ------------------------------------------------------------------------------------------
# Invariances (Hypothesis).

coord = st.floats(-6000, 6000, allow_nan=False)
speed = st.floats(20, 70)
angle = st.floats(0, 2 * math.pi, exclude_max=True)


# An ownship track a whole degree plus 0.1-0.9 deg: DAIDALUS treats a band edge (or the
# track) within 0.056 deg below 360 as 360 and one above 0 as not 0, which is not mirror
# symmetric (docs/daa.md); the lattice then keeps clear of that.
own_track = st.builds(lambda d, f: math.radians(d + f), st.integers(0, 359), st.floats(0.1, 0.9))


@st.composite
def encounters(draw, own_angle=angle):
    def state(x, y, s, a):
        return [x, y, s * math.sin(a), s * math.cos(a)]

    own = state(0.0, 0.0, draw(speed), draw(own_angle))
    n = draw(st.integers(1, 3))
    traffic = [state(draw(coord), draw(coord), draw(speed), draw(angle)) for _ in range(n)]
    return np.array(own), np.array(traffic)


def rotate(rows, phi):
    c, s = math.cos(phi), math.sin(phi)
    out = rows.copy()
    # Rotating the plane clockwise by phi adds phi to every track.
    for i, j in ((0, 1), (2, 3)):
        x, y = rows[..., i], rows[..., j]
        out[..., i] = c * x + s * y
        out[..., j] = -s * x + c * y
    return out


def shift_bands(bands, deg):
    """Bands rotated by ``deg``, re-expressed over [0, 360)."""
    pieces = []
    for lo, hi, r in bands:
        a, b = lo + deg, hi + deg
        k = math.floor(a / 360.0)
        a, b = a - 360 * k, b - 360 * k
        if b > 360:
            pieces += [[a, 360.0, r], [0.0, b - 360.0, r]]
        else:
            pieces.append([a, b, r])
    return sorted(p for p in pieces if p[1] - p[0] > 1e-9)


SETTINGS = settings(max_examples=40, deadline=None, derandomize=True)


@SETTINGS
@given(encounters(), coord, coord)
def test_translation_moves_nothing(enc, dx, dy):
    own, traffic = enc
    p = params()
    a = bands_deg(own, traffic, p)
    move = np.array([dx, dy, 0.0, 0.0])
    b = bands_deg(own + move, traffic + move, p)
    assert list(a[0]) == list(b[0])
    assert _bands_match(a[1], b[1], 1.01)


@SETTINGS
@given(encounters(), angle)
def test_rotation_rotates_the_bands(enc, phi):
    own, traffic = enc
    p = params()
    a = bands_deg(own, traffic, p)
    b = bands_deg(rotate(own, phi), rotate(traffic, phi), p)
    assert list(a[0]) == list(b[0])
    assert _bands_match(shift_bands(a[1], math.degrees(phi)), b[1], 1.01)


def mirror(rows):
    out = rows.copy()
    out[..., 0] *= -1
    out[..., 2] *= -1
    return out


@SETTINGS
@given(encounters(own_track))
def test_mirror_swaps_left_and_right(enc):
    own, traffic = enc
    p = params()
    a = bands_deg(own, traffic, p)
    b = bands_deg(mirror(own), mirror(traffic), p)
    assert list(a[0]) == list(b[0])
    mirrored = sorted([360.0 - hi, 360.0 - lo, r] for lo, hi, r in a[1])
    assert _bands_match(mirrored, b[1], 1.01)
    for x, y in ((a[2], b[3]), (a[3], b[2])):  # right <-> left
        if math.isnan(x) or math.isinf(x):
            assert (math.isnan(x) and math.isnan(y)) or (math.isinf(x) and math.isinf(y))
        else:
            d = abs((2 * math.pi - x) - y) % (2 * math.pi)
            assert min(d, 2 * math.pi - d) <= math.radians(1.01)


# ------------------------------------------------------------------------------------------
# Hysteresis on hand-built sequences of conflict intervals.

NO_CONFLICT = (180.0, 0.0)


def run_sequence(steps):
    """steps: (t, (t_in, t_out)) for one intruder; returns the displayed levels."""
    p = params()
    state = kx.hysteresis_init(1)
    shown = []
    for t, iv in steps:
        shown.append(int(kx.hysteresis_step(state, np.array([iv], dtype=np.float64), t, p)[0]))
    return shown


def test_first_call_passes_m_of_n():
    assert run_sequence([(0.0, (10.0, 60.0))]) == [3]
    assert run_sequence([(0.0, (40.0, 90.0))]) == [2]
    assert run_sequence([(0.0, NO_CONFLICT)]) == [0]


def test_m_of_n_needs_two_of_the_last_four():
    steps = [(0.0, NO_CONFLICT), (1.0, NO_CONFLICT), (2.0, (10.0, 60.0)), (3.0, (10.0, 60.0))]
    assert run_sequence(steps) == [0, 0, 0, 3]
    spike = [(0.0, NO_CONFLICT), (1.0, NO_CONFLICT), (2.0, (10.0, 60.0)), (3.0, NO_CONFLICT),
             (4.0, NO_CONFLICT)]
    assert run_sequence(spike) == [0, 0, 0, 0, 0]


def test_persistence_holds_a_level_for_4_s():
    # Shown 3 from t = 0; raw 0 from t = 1, which M-of-N passes at once: persistence keeps 3
    # until 4 s after it was first shown.
    steps = [(0.0, (10.0, 60.0))] + [(float(t), NO_CONFLICT) for t in range(1, 7)]
    assert run_sequence(steps) == [3, 3, 3, 3, 0, 0, 0]


def test_early_alerting_time_keeps_a_shown_level():
    later = (60.0, 110.0)  # starts after the 55 s alerting time, before the 75 s early one
    assert run_sequence([(0.0, later)]) == [0]
    assert run_sequence([(0.0, (40.0, 90.0)), (1.0, later), (2.0, later)]) == [2, 2, 2]


def test_gap_of_more_than_5_s_resets():
    steps = [(0.0, (10.0, 60.0)), (6.0, NO_CONFLICT)]
    assert run_sequence(steps) == [3, 0]
    # A reset seeds M-of-N with the new value; without one, a single raw 3 is not enough.
    assert run_sequence([(0.0, NO_CONFLICT), (5.0, (10.0, 60.0))]) == [0, 0]
    assert run_sequence([(0.0, NO_CONFLICT), (5.5, (10.0, 60.0))]) == [0, 3]


def test_same_time_twice_changes_nothing():
    steps = [(0.0, NO_CONFLICT), (1.0, (10.0, 60.0)), (1.0, (10.0, 60.0)), (2.0, (10.0, 60.0))]
    assert run_sequence(steps) == [0, 0, 0, 3]


def test_kernels_run_inside_njit():
    from numba import njit

    @njit
    def loop(own, traffic, p):
        state = kx.hysteresis_init(traffic.shape[0])
        right = left = 0.0
        for t in range(3):
            iv = kx.conflict_intervals(own, traffic, p)
            levels = kx.hysteresis_step(state, iv, float(t), p)
            right, left = kx.resolutions(own, traffic, levels, p)
        return right, left, kx.alert_levels_raw(own, traffic, p)

    right, left, raw = loop(*HEAD_ON, params())
    assert math.degrees(right) == pytest.approx(18.0)
    assert math.degrees(left) == pytest.approx(342.0)
    assert list(raw) == [2] and NEAR == 3


def test_shown_level_uses_the_early_alerting_time_for_bands():
    """A conflict starting at ~60 s: no alert and no resolution when fresh; while level 2 is
    shown (hysteresis) it stays a conflict aircraft up to the 75 s early alerting time."""
    p = params()
    own = np.array([0.0, 0.0, 0.0, 44.4])
    traffic = np.array([[0.0, 8860.0, 0.0, -44.4]])
    t_in = kx.conflict_intervals(own, traffic, p)[0, 0]
    assert 55.0 < t_in < 75.0
    assert list(kx.alert_levels_raw(own, traffic, p)) == [0]
    fresh = kx.resolutions(own, traffic, np.array([0]), p)
    assert math.isnan(fresh[0]) and math.isnan(fresh[1])
    shown = kx.resolutions(own, traffic, np.array([2]), p)
    assert 0 < math.degrees(shown[0]) < 30 and 330 < math.degrees(shown[1]) < 360


# An encounter found by a random search over tiny speeds (1e-300 m/s): the intruder 1.49 km
# away (outside DTHR), the two all but stationary and closing, so |v_rel|² underflows to 0 while
# s·v stays negative; the TAUMOD entry time divided by that 0 (ZeroDivisionError in the
# compiled kernel; DAIDALUS, in IEEE arithmetic, gets +inf or NaN: no loss).
TINY_POS = (np.array([0.0, 0.0]), np.array([[1360.369, 604.656], [-89.881, 39.373]]))
TINY_VEL = np.array([[-27.094, -35.175]])  # the second intruder's velocity (m/s)


@pytest.mark.parametrize("tiny", [5e-324, 1e-300])
@pytest.mark.parametrize("who", ["ownship", "intruder", "both"])
def test_a_tiny_speed_gives_the_stationary_aircrafts_bands(tiny, who):
    """Alert levels and band gaps with a subnormal or tiny speed do not raise and are those of
    the same encounter with that aircraft exactly stationary (speed 0)."""
    p = params()

    def encounter(v: float):
        own = np.array([*TINY_POS[0], v if who != "intruder" else 44.4, 0.0])
        traffic = np.column_stack([TINY_POS[1], np.vstack([[0.0, v if who != "ownship"
                                                            else -44.4], TINY_VEL])])
        return own, np.ascontiguousarray(traffic)

    got, still = encounter(tiny), encounter(0.0)
    levels = kx.alert_levels_raw(*got, p)
    assert list(levels) == list(kx.alert_levels_raw(*still, p))
    from aamverify.daa.bands import band_gaps

    regions = band_gaps(*got, levels, p)
    expected = band_gaps(*still, levels, p)
    assert np.array_equal(regions[0], expected[0])
    assert regions[1:4] + regions[6:] == expected[1:4] + expected[6:]
    assert np.array_equal(regions[4:6], expected[4:6], equal_nan=True)
    got_b, still_b = bands_core(*got, levels, p), bands_core(*still, levels, p)
    for a, b in zip(got_b, still_b, strict=True):
        assert np.array_equal(a, b, equal_nan=True)


def test_two_stationary_aircraft_outside_dthr_never_lose_well_clear():
    """The mathematically right answer of the crashing case: at (near) zero relative speed a
    pair 1.49 km apart stays 1.49 km apart, so no alert and no conflict interval."""
    p = params()
    own = np.array([0.0, 0.0, 1e-300, 0.0])
    traffic = np.array([[1360.369, 604.656, 0.0, 1e-300]])
    assert list(kx.alert_levels_raw(own, traffic, p)) == [0]
    iv = kx.conflict_intervals(own, traffic, p)
    assert not (iv[0, 0] < iv[0, 1])
