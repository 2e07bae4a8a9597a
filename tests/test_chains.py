"""Timeout chains (paper Appendix A) classified on hand-built flights: linear, loop, other."""

import math

import numpy as np
import pytest

from aamverify.flight.chains import classify_chain, net_turn_rad
from aamverify.flight.kinds import scenario_row, setup_of
from aamverify.flight.kinematics import FlightParams, fly_commands
from aamverify.model import load_model

V, W = 44.4, math.radians(6.5)
P = FlightParams(V, W, 1.0, 300.0, V)  # a 300 s timeout keeps the flights short
K = P.n_steps
EXC = 10_400.0


def _fly(origins, tracks, turn, turn_time):
    return fly_commands(np.array(origins, float), np.array(tracks, float),
                        np.asarray(turn, np.int8), np.asarray(turn_time, float), P)


def test_two_aircraft_flying_out_side_by_side_is_linear():
    # 300 s straight East from near the centre: 13.3 km out, beyond the 10.4 km disc
    t = _fly([[0, 0], [0, 1800]], [math.pi / 2] * 2, np.zeros((K, 2)), np.zeros((K, 2)))
    assert classify_chain(t, EXC) == "linear"


def test_two_out_and_back_is_linear():
    # East from 5 km for 130 s (out to 10.8 km), a half turn, back West: inside at the timeout
    turn = np.zeros((K, 2))
    turn[130:158] = 1
    t = _fly([[5000, 0], [5000, 1800]], [math.pi / 2] * 2, turn, turn.copy())
    assert np.hypot(*t.state[-1, :, :2].T).max() < EXC
    assert classify_chain(t, EXC) == "linear"


def test_one_out_and_one_circling_is_a_loop():
    turn = np.zeros((K, 2))
    turn[:, 1] = 1  # the second circles clockwise the whole time: 1,950° net
    t = _fly([[0, 0], [0, 1800]], [math.pi / 2, 0.0], turn, turn.copy())
    assert net_turn_rad(t)[1] == pytest.approx(K * W)
    assert classify_chain(t, EXC) == "loop"


def test_weaving_inside_is_other():
    p = FlightParams(V, W, 1.0, 100.0, V)  # 100 s: 4.4 km of weaving stays inside the disc
    k = p.n_steps
    turn = np.tile(np.array([[1, -1]] * 10 + [[-1, 1]] * 10, np.int8), (k // 20, 1))
    t = fly_commands(np.array([[-3000.0, 0.0], [3000.0, 0.0]]), np.array([0.0, math.pi]),
                     turn, np.ones((k, 2)), p)
    assert abs(net_turn_rad(t)).max() < 2 * math.pi
    assert classify_chain(t, EXC) == "other"


def test_no_timeout_is_none():
    t = _fly([[0, 0]], [0.0], np.zeros((10, 1)), np.zeros((10, 1)))  # ended at 10 s
    assert classify_chain(t, EXC) == "none"


def test_cell_rows_have_no_chain():
    setup = setup_of(load_model(None), "strategic_u")
    row = scenario_row(setup, 3)
    assert row[setup.columns.index("chain")] == "none"
    assert row[setup.columns.index("timeout")] == 0
