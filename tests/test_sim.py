"""The flight model: exact arcs, the turn-rate limit, constant speed, arrival, determinism."""

import math

import numpy as np
import pytest

from aamverify.flight.daa_loop import simulate
from aamverify.flight.kinematics import FlightParams, Guidance, arc_end, flight_params
from aamverify.model import load_model
from aamverify.scenarios import family_of

V, W = 44.4, math.radians(6.5)
PARAMS = FlightParams(V, W, 1.0, 1000.0, V * 1.0)


def test_quarter_turn_ends_where_geometry_says():
    # heading North from the origin, a 90° right turn ends one radius East and one radius North
    r = V / W
    x, y, psi = arc_end(0.0, 0.0, 0.0, 1, V, W, (math.pi / 2) / W)
    assert (x, y) == pytest.approx((r, r), abs=1e-9)
    assert psi == pytest.approx(math.pi / 2)
    # a half turn to the left: two radii West, back on the start line, heading South
    x, y, psi = arc_end(0.0, 0.0, 0.0, -1, V, W, math.pi / W)
    assert (x, y) == pytest.approx((-2 * r, 0.0), abs=1e-9)
    assert psi == pytest.approx(math.pi)


def test_full_circle_returns_to_start():
    x, y, psi = arc_end(100.0, -50.0, 1.0, 1, V, W, 2 * math.pi / W)
    assert (x, y) == pytest.approx((100.0, -50.0), abs=1e-8)
    assert psi == pytest.approx(1.0)


def _scenario(i):
    model = load_model(None)
    fam = family_of(model, "daa_u1.00nmi")
    s = fam.unrank(i)
    lat = fam.lattice
    return lat.centroids[list(s.origins)], lat.centroids[list(s.destinations)], model


def test_direct_flight_is_straight_and_arrives():
    o, d, model = _scenario(0)
    traj = simulate(o, d, flight_params(model), Guidance.DIRECT)
    assert traj.arrived.all() and not traj.timed_out
    straight = np.hypot(*(d - o).T)
    # arrival within one decision period of straight distance / speed
    assert np.all(np.abs(traj.end_time_s - straight / V) < 1.0)
    assert np.all(traj.turn == 0)


def test_turn_rate_and_speed_respected_in_a_fishhook():
    # destination behind the aircraft: it must turn around at the rate limit
    o = np.array([[0.0, 0.0]])
    d = np.array([[300.0, -5000.0]])
    p = FlightParams(V, W, 1.0, 1000.0, V)
    traj = simulate(o, d, p, Guidance.DIRECT)
    assert traj.arrived.all()
    psi = traj.state[:, 0, 2]
    dpsi = np.abs((np.diff(psi) + np.pi) % (2 * np.pi) - np.pi)
    assert dpsi.max() <= W * 1.0 + 1e-12
    assert np.all(traj.turn_time <= 1.0 + 1e-12)
    # speed: dense points 1/8 s apart are never farther apart than v/8 (chords of arcs)
    _, xy = traj.dense(8)
    steps = np.hypot(*np.diff(xy[:, 0], axis=0).T)
    steps = steps[np.isfinite(steps)]
    assert steps.max() <= V / 8 + 1e-9 and steps.min() >= V / 8 * math.cos(W / 16) - 1e-9


def test_destination_inside_turn_circle_is_reached_by_a_fishhook():
    # 100 m to the right of an aircraft heading North: inside its 391 m turn circle
    o = np.array([[0.0, 0.0]])
    d = np.array([[100.0, 0.0]])
    traj = simulate(o, d, PARAMS, Guidance.DIRECT)
    assert traj.arrived.all() and traj.end_time_s[0] < 120


def test_arrival_rule_capture_radius():
    # flying straight at the destination it is captured within one step's distance, never
    # stepping over it, and leaves: its state freezes from its arrival on
    o = np.array([[0.0, 0.0], [0.0, 1000.0]])
    d = np.array([[0.0, 1000.3], [0.0, 9000.0]])
    traj = simulate(o, d, PARAMS, Guidance.DIRECT)
    e0 = traj.end_step[0]
    assert traj.arrived[0] and e0 == math.ceil((1000.3 - V) / V)
    gap = np.hypot(*(traj.state[e0, 0, :2] - d[0]))
    assert gap <= V
    assert np.all(traj.state[e0:, 0] == traj.state[e0, 0])


def test_timeout_when_the_horizon_is_too_short():
    o = np.array([[0.0, 0.0]])
    d = np.array([[0.0, 5000.0]])
    p = FlightParams(V, W, 1.0, 50.0, V)
    traj = simulate(o, d, p, Guidance.DIRECT)
    assert traj.timed_out and traj.end_step[0] == 50 and traj.state.shape[0] == 51


def test_deterministic_bit_for_bit():
    o, d, model = _scenario(12345)
    a = simulate(o, d, flight_params(model), Guidance.DIRECT)
    b = simulate(o.copy(), d.copy(), flight_params(model), Guidance.DIRECT)
    for name in ("state", "turn", "turn_time", "end_step", "arrived", "alert"):
        assert np.array_equal(getattr(a, name), getattr(b, name)), name
