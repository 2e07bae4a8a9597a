"""The band scans on the points that matter (``_points``, ``_*_pts``) and the fused well-clear
lines give bit for bit what the dense scans over every lattice point give, on random
geometries (Hypothesis) and on the DAIDALUS conformance encounters."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from numba import njit
from test_daa_conformance import cases_of, params

from aamverify.daa import bands as bx
from aamverify.daa.alerting import conflict_intervals
from aamverify.daa.kernels import P_LOOKAHEAD, P_STEP, P_TURN_RATE, alert_levels_raw


@njit
def _differences(own: np.ndarray, traffic: np.ndarray, levels: np.ndarray,
                 p: np.ndarray) -> np.ndarray:
    """Counts of (checks, lines differ, members differ, region gaps differ)."""
    out = np.zeros(4, dtype=np.int64)
    maxk = bx._maxk(p)
    tstep = p[P_STEP] / p[P_TURN_RATE]
    look = p[P_LOOKAHEAD]
    lat, tsk = bx._lattice(own, p, maxk)
    we, wx = bx._wcv_lines(bx._relative(lat, traffic), p[bx.P_DTHR], p[bx.P_TTHR])
    fe, fx = bx._wcv_lines_of(lat, traffic, p[bx.P_DTHR], p[bx.P_TTHR])
    for a in range(we.shape[0]):
        for i in range(we.shape[1]):
            same_e = fe[a, i] == we[a, i] or (math.isnan(fe[a, i]) and math.isnan(we[a, i]))
            same_x = fx[a, i] == wx[a, i] or (math.isnan(fx[a, i]) and math.isnan(wx[a, i]))
            out[1] += not (same_e and same_x)
    pts, cnt = bx._points(we, wx, bx._window_end(look, tstep))
    iv = conflict_intervals(own, traffic, p)
    ng = 2 * maxk
    work = np.empty(2 * maxk + 1, dtype=np.bool_)
    dense = np.empty(ng, dtype=np.bool_)
    sparse = np.empty(ng, dtype=np.bool_)
    for level in (2, 3):
        alert = p[bx.P_ALERT2] if level == 2 else p[bx.P_ALERT3]
        early = p[bx.P_EARLY2] if level == 2 else p[bx.P_EARLY3]
        m0, h0, c0 = bx._members(levels, iv, we, wx, tsk, level, alert, early, p)
        m1, h1, c1 = bx._members(levels, iv, we, wx, tsk, level, alert, early, p, pts, cnt)
        out[0] += 1
        out[2] += c0 != c1 or not (np.array_equal(m0[:c0], m1[:c1])
                                   and np.array_equal(h0[:c0], h1[:c1]))
        # every intruder alone, with the conflict and the peripheral horizons, then the region
        for a in range(traffic.shape[0]):
            for th in (alert, early, look):
                one = np.array([a])
                hz = np.array([th])
                r0 = bx._region_gaps(dense, one, hz, 1, we, wx, we, wx, False, tsk, maxk,
                                     tstep, 0.0, look, work)
                r1 = bx._region_gaps_pts(sparse, one, hz, 1, we, wx, pts, cnt, tsk, maxk,
                                         tstep, look, work)
                out[0] += 1
                out[3] += r0 != r1 or not np.array_equal(dense, sparse)
        r0 = bx._region_gaps(dense, m0, h0, c0, we, wx, we, wx, False, tsk, maxk, tstep, 0.0,
                             look, work)
        r1 = bx._region_gaps_pts(sparse, m0, h0, c0, we, wx, pts, cnt, tsk, maxk, tstep, look,
                                 work)
        out[0] += 1
        out[3] += r0 != r1 or not np.array_equal(dense, sparse)
    return out


def _check(own, traffic, levels, p):
    d = _differences(own, traffic, levels, p)
    assert d[0] > 0
    assert list(d[1:]) == [0, 0, 0]


# No subnormal inputs: a velocity component of 1e-308 makes band_gaps divide by zero, before
# and after the sparse scans alike.
coord = st.floats(-9000.0, 9000.0, allow_nan=False, allow_subnormal=False)
speed = st.sampled_from([44.4, 0.0, 20.0, 44.4, 60.0]) | st.floats(0.0, 70.0,
                                                                    allow_subnormal=False)
angle = st.integers(0, 10**6).map(lambda k: k * 2 * math.pi / 10**6)
intruder = st.tuples(coord, coord, speed, angle)


@settings(max_examples=300, deadline=None)
@given(heading=angle, others=st.lists(intruder, min_size=1, max_size=4),
       levels=st.lists(st.sampled_from([0, 2, 3]), min_size=4, max_size=4),
       dthr=st.sampled_from([0.66, 1.0]))
def test_sparse_scans_equal_dense_on_random_geometries(heading, others, levels, dthr):
    own = np.array([0.0, 0.0, 44.4 * math.sin(heading), 44.4 * math.cos(heading)])
    traffic = np.array([[x, y, v * math.sin(h), v * math.cos(h)] for x, y, v, h in others])
    _check(own, traffic, np.array(levels[: len(others)], dtype=np.int64), params(dthr))


@pytest.mark.parametrize("dthr", [0.66, 1.0])
def test_sparse_scans_equal_dense_on_the_conformance_encounters(dthr):
    p = params(dthr)
    for case in cases_of(dthr)[::5]:
        own, traffic = case.arrays()
        if traffic.shape[0] == 0:
            continue
        _check(own, traffic, alert_levels_raw(own, traffic, p), p)


def test_the_stored_turn_table_is_the_computed_one():
    """The 1 deg table made in Python at import equals the kernel's own recurrence bit for bit,
    so the lattice is the same with either (other steps compute theirs)."""
    p = params(1.0)
    maxk = bx._maxk(p)
    assert p[P_STEP] == bx._TABLE_STEP and maxk < bx._TABLE.shape[1]
    assert np.array_equal(bx._turn_table(bx._TABLE_STEP, 180), bx._TABLE)
    rng = np.random.default_rng(3)
    for _ in range(50):
        h = rng.uniform(0, 2 * math.pi)
        own = np.array([*rng.uniform(-5e3, 5e3, 2), 44.4 * math.sin(h), 44.4 * math.cos(h)])
        a = np.empty((4, 2 * maxk + 1))
        ta = np.empty(2 * maxk + 1)
        b, tb = a.copy(), ta.copy()
        bx._fill_lattice(a, ta, own, p, maxk, bx._TABLE)
        bx._fill_lattice(b, tb, own, p, maxk, bx._turn_table(p[P_STEP], maxk).copy())
        assert np.array_equal(a, b) and np.array_equal(ta, tb)
