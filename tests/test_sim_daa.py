"""The closed-loop DAA simulator (paper's Fig. 4 over the DAA kernels)."""

import json
import math

import numpy as np
import pytest

from aamverify.cli import main
from aamverify.daa.kernels import params_array
from aamverify.flight.daa_loop import simulate
from aamverify.flight.kinematics import Guidance, flight_params
from aamverify.flight.metrics import MetricParams, measure
from aamverify.model import load_model

MODEL = load_model(None)
FP = flight_params(MODEL)
P100 = params_array(MODEL.daa, 1.0, MODEL.aircraft.ground_speed_mps,
                    MODEL.aircraft.turn_rate_deg_s)


def test_head_on_pair_avoids_each_other_clockwise():
    o = np.array([[0.0, -8000.0], [0.0, 8000.0]])
    d = np.array([[0.0, 8000.0], [0.0, -8000.0]])
    traj = simulate(o, d, FP, Guidance.DAA, P100)
    m = measure(traj, MetricParams())
    assert traj.arrived.all()
    assert m.hmd_m > 1852.0 * 0.9  # kept close to DTHR = 1 nmi (blind, they would collide)
    assert (traj.alert >= 2).any()
    # the first manoeuvre of each is clockwise (the right-hand resolution exists head-on)
    first = [traj.turn[np.nonzero(traj.turn[:, i])[0][0], i] for i in range(2)]
    assert first == [1, 1]
    assert np.abs(np.diff(np.unwrap(traj.state[:, :, 2], axis=0), axis=0)).max() <= \
        FP.turn_rate_rad_s * FP.decision_period_s + 1e-12


def test_daa_run_is_deterministic():
    o = np.array([[0.0, -8000.0], [6000.0, -2000.0], [-6000.0, 3000.0]])
    d = np.array([[0.0, 8000.0], [-6000.0, 2000.0], [6000.0, -3000.0]])
    a = simulate(o, d, FP, Guidance.DAA, P100)
    b = simulate(o.copy(), d.copy(), FP, Guidance.DAA, P100.copy())
    for name in ("state", "turn", "turn_time", "end_step", "arrived", "alert"):
        assert np.array_equal(getattr(a, name), getattr(b, name)), name


def test_simulate_daa_cli_json_and_plot(capsys, tmp_path):
    png = tmp_path / "fig5.png"
    code = main(["simulate", "daa", "--scenario", "7", "--json", "--plot", str(png)])
    data = json.loads(capsys.readouterr().out)
    assert code == 0 and png.stat().st_size > 10_000
    assert data["set"] == "daa_u1.00nmi" and data["dthr_nmi"] == 1.0
    assert [a["id"] for a in data["aircraft"]] == ["V0", "V1", "V2", "V3"]
    a0 = data["aircraft"][0]
    assert a0["trajectory"]["columns"] == ["t_s", "x_m", "y_m", "track_deg", "alert"]
    assert a0["trajectory"]["rows"][0][0] == 0.0
    hmd = data["hmd_m"]
    assert hmd == pytest.approx(min(a["cpa"]["distance_m"] for a in data["aircraft"]))
    assert data["hmd_violation"] == (hmd < 1222.32)
    assert math.isclose(data["exact_min_error_bound_m"], 0.0787, abs_tol=1e-4)
