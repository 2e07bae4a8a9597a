"""Metrics on hand-built trajectories with known closest points of approach."""

import math

import numpy as np
import pytest

from aamverify.flight.daa_loop import simulate
from aamverify.flight.kinematics import FlightParams, Guidance, fly_commands
from aamverify.flight.metrics import MetricParams, measure, sample_std

V, W = 44.4, math.radians(6.5)
P = FlightParams(V, W, 1.0, 1000.0, V)
MP = MetricParams()


def fly(origins, dests, params=P):
    return simulate(np.array(origins, float), np.array(dests, float), params, Guidance.DIRECT)


def test_head_on_miss_distance_exact_and_sampled():
    traj = fly([[0, -5000], [100, 5000]], [[0, 5000], [100, -5000]])
    m = measure(traj, MP)
    assert m.hmd_m == pytest.approx(100.0, abs=1e-6)
    assert m.hmd_time_s == pytest.approx(5000 / V, abs=1e-6)
    # sampled every 2 s: at t = 112 s the along-track gap is 10000 - 2·v·112 = 54.4 m
    assert m.hmd_sampled_m == pytest.approx(math.hypot(100.0, 10000 - 2 * V * 112), abs=1e-6)
    assert m.hmd_violation and m.hmd_violation_sampled
    assert m.pairs_under_astm == 1 and m.pairs_under_nmac == 1
    c0, c1 = m.cpa
    assert c0.other == 1 and c1.other == 0 and c0.distance_m == c1.distance_m
    assert c0.own_xy == pytest.approx((0.0, 0.0), abs=1e-6)
    assert c0.other_xy == pytest.approx((100.0, 0.0), abs=1e-6)


def test_crossing_tracks_analytic_cpa():
    xb = 700.0
    traj = fly([[-5000, 0], [xb, -5000]], [[5000, 0], [xb, 5000]])
    m = measure(traj, MP)
    assert m.hmd_m == pytest.approx(xb / math.sqrt(2), abs=1e-6)
    assert m.hmd_time_s == pytest.approx((10000 + xb) / (2 * V), abs=1e-6)
    assert m.hmd_sampled_m >= m.hmd_m
    assert m.hmd_violation and m.pairs_under_astm == 1 and m.pairs_under_nmac == 0


def test_turning_minimum_within_the_stated_bound():
    # A turns right for 0.6 s of every second, B circles left: both always curving
    k = 120
    turn = np.tile(np.array([[1, -1]], np.int8), (k, 1))
    tt = np.tile(np.array([[0.6, 1.0]]), (k, 1))
    traj = fly_commands(np.array([[0.0, 0.0], [1500.0, 2500.0]]), np.array([0.3, 4.0]),
                        turn, tt, P)
    m = measure(traj, MP)
    assert m.hmd_m < 2000 and m.hmd_m <= m.hmd_sampled_m
    t, xy = traj.dense(400)  # brute force at 2.5 ms
    d = np.hypot(*(xy[:, 0] - xy[:, 1]).T)
    brute = np.nanmin(d)
    assert abs(m.hmd_m - brute) <= m.exact_error_bound_m + 1e-6
    assert m.exact_error_bound_m == pytest.approx(0.25**2 * V * W / 4)


def test_arrived_aircraft_no_longer_counts():
    # B arrives at its destination before A passes over that point
    traj = fly([[0, -3000], [2000, 0]], [[0, 3000], [50, 0]])
    m = measure(traj, MP)
    assert traj.arrived.all()
    assert m.hmd_m > 500.0  # A passes through (0, 0) at t≈67 s, long after B left at ≈44 s


def test_excursion_and_timeout_detected():
    m = measure(fly([[0, 9000]], [[0, -9000]]), MP)
    assert not m.excursion and not m.timeout
    m = measure(fly([[0, 9000]], [[0, 11000]]), MP)
    assert m.excursion and m.max_radius_m == pytest.approx(11000, abs=V)
    short = FlightParams(V, W, 1.0, 100.0, V)
    m = measure(fly([[0, 0], [0, 1000]], [[0, -9000], [0, 9000]], short), MP)
    assert m.timeout and not m.arrived.any()
    assert np.all(m.flight_time_s == 100.0)
    assert np.allclose(m.extra_m, 100.0 * V - np.array([9000.0, 8000.0]))


def test_extra_distance_zero_for_straight_flight_and_its_spread():
    m = measure(fly([[0, -5000], [3000, 5000]], [[0, 5000], [3000, -5000]]), MP)
    assert np.allclose(m.extra_m, 0.0, atol=1e-6)
    assert m.extra_mean_m == pytest.approx(0.0, abs=1e-6) and m.extra_std_m < 1e-6
    assert sample_std(np.array([1.0, 3.0])) == pytest.approx(math.sqrt(2.0))
    assert sample_std(np.array([5.0])) == 0.0
