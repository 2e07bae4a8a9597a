"""The simulator's perturbation inputs (departure delay, speed and heading errors, wind, sensor
noise, decision period): zero is the unperturbed kernel bit for bit; each input does what it
says."""

import json
import math
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from aamverify.daa.kernels import params_array
from aamverify.flight.daa_loop import simulate
from aamverify.flight.kinds import fly_scenario, setup_of
from aamverify.flight.kinematics import Guidance, Perturbation, flight_params, fly
from aamverify.flight.metrics import MetricParams, measure
from aamverify.model import load_model

MODEL = load_model(None)
ALERT_ONLY = replace(MODEL, daa=replace(MODEL.daa, bands_hysteresis=False))
FP = flight_params(MODEL)
P100 = params_array(MODEL.daa, 1.0, MODEL.aircraft.ground_speed_mps,
                    MODEL.aircraft.turn_rate_deg_s)
DATA = Path(__file__).parent / "data"
FIELDS = ("state", "turn", "turn_time", "end_step", "arrived", "alert")
# a head-on pair and a crossing third aircraft, 16 km legs
O3 = np.array([[0.0, -8000.0], [0.0, 8000.0], [-8000.0, 0.0]])
D3 = np.array([[0.0, 8000.0], [0.0, -8000.0], [8000.0, 0.0]])


def _same(a, b) -> bool:
    return all(getattr(a, f).tobytes() == getattr(b, f).tobytes() for f in FIELDS)


def test_zero_perturbation_matches_the_kernel_before_the_perturbation_inputs():
    """Recorded at 588a373, the loop with alert hysteresis only: the ``bands_hysteresis =
    false`` variant must still fly it bit for bit (the stateful default differs on purpose)."""
    import importlib.util

    spec = importlib.util.spec_from_file_location("rec", DATA / "record_zero_perturbation.py")
    rec = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(rec)
    recorded = json.loads((DATA / "zero_perturbation_digests.json").read_text())
    for key, want in recorded["digests"].items():
        set_name, sid = key.split(":")
        got = rec.digest(fly_scenario(setup_of(ALERT_ONLY, set_name), int(sid)).trajectory)
        assert got == want, (f"{key}: trajectory differs from commit "
                             f"{recorded['recorded_at_commit']} (re-record only if the DAA "
                             "changed on purpose)")


def test_explicit_zero_perturbation_is_no_perturbation():
    zero = Perturbation((0.0,) * 3, (0.0,) * 3, (0.0,) * 3, (0.0,) * 3, (0.0,) * 3, (0.0, 0.0), 99)
    assert _same(simulate(O3, D3, FP, Guidance.DAA, P100),
                 simulate(O3, D3, FP, Guidance.DAA, P100, zero))


def _check_self_consistent(traj):
    """Every decision state is the previous one flown over the interval (airspeed, wind)."""
    p = traj.params
    for i in range(traj.n_aircraft):
        for k in range(int(traj.start_step[i]), int(traj.end_step[i])):
            x, y, psi = traj.state[k, i]
            got = fly(x, y, psi, int(traj.turn[k, i]), float(traj.turn_time[k, i]),
                      float(traj.speed[i]), p.turn_rate_rad_s, traj.wind[0], traj.wind[1],
                      p.decision_period_s)
            assert np.allclose(got[:2], traj.state[k + 1, i, :2], atol=1e-9, rtol=0)


def test_departure_delay_makes_an_aircraft_absent_until_its_departure_instant():
    pert = Perturbation(delay_s=(0.0, 30.5, 0.0))
    traj = simulate(O3, D3, FP, Guidance.DAA, P100, pert)
    assert list(traj.start_step) == [0, 31, 0]  # rounded up to a decision instant
    assert np.isnan(traj.state[:31, 1]).all() and not np.isnan(traj.state[31, 1]).any()
    assert np.allclose(traj.state[31, 1, :2], O3[1])
    assert (traj.alert[:31, 1] == 0).all()
    _check_self_consistent(traj)
    m = measure(traj, MetricParams())
    # flown from departure only: an unimpeded aircraft would have ~zero extra distance
    assert m.flown_m[1] == pytest.approx((traj.end_step[1] - 31) * FP.speed_mps
                                         + np.hypot(*(traj.state[traj.end_step[1], 1, :2]
                                                      - D3[1])))
    # the delayed aircraft's absent points never count in a separation
    _, xy = traj.dense(4)
    assert np.isnan(xy[: 31 * 4, 1]).all()
    assert math.isfinite(m.hmd_m)


def test_a_delayed_pair_no_longer_meets_head_on():
    base = measure(simulate(O3[:2], D3[:2], FP, Guidance.DAA, P100), MetricParams())
    late = simulate(O3[:2], D3[:2], FP, Guidance.DAA, P100, Perturbation(delay_s=(0.0, 400.0)))
    m = measure(late, MetricParams())
    # V0 passes V1's origin (8 km away) at about 360 s, before V1 departs: no conflict at all
    assert base.hmd_m < 2000 and m.hmd_m > 2000 and late.arrived.all()


def test_speed_error_and_heading_error():
    o, d = O3[:1], D3[:1]
    fast = simulate(o, d, FP, Guidance.DAA, P100, Perturbation(speed_error_mps=(5.0,)))
    slow = simulate(o, d, FP, Guidance.DAA, P100, Perturbation(speed_error_mps=(-5.0,)))
    assert fast.arrived.all() and slow.arrived.all()
    assert fast.end_step[0] < slow.end_step[0]
    assert fast.speed[0] == FP.speed_mps + 5.0
    bent = simulate(o, d, FP, Guidance.DAA, P100, Perturbation(heading_error_rad=(0.3,)))
    assert bent.state[0, 0, 2] == pytest.approx(0.3)
    assert bent.turn[0, 0] == -1  # it turns back toward its destination
    _check_self_consistent(fast)
    _check_self_consistent(bent)


def test_wind_carries_the_aircraft_and_its_dense_path():
    pert = Perturbation(wind_mps=(6.0, -3.0))
    traj = simulate(O3, D3, FP, Guidance.DAA, P100, pert)
    assert traj.wind == (6.0, -3.0)
    _check_self_consistent(traj)
    calm = simulate(O3, D3, FP, Guidance.DAA, P100)
    assert not np.allclose(traj.state[10, :, :2], calm.state[10, :, :2])
    # dense points agree with the decision states at the instants (substep 0 of each interval)
    _, xy = traj.dense(4)
    k = 50
    assert np.allclose(xy[k * 4], traj.state[k, :, :2])


def test_sensor_noise_is_seeded_and_changes_only_what_the_daa_sees():
    noisy = Perturbation(position_noise_m=(50.0,) * 3, velocity_noise_mps=(2.0,) * 3,
                         noise_seed=7)
    a = simulate(O3, D3, FP, Guidance.DAA, P100, noisy)
    b = simulate(O3, D3, FP, Guidance.DAA, P100, noisy)
    c = simulate(O3, D3, FP, Guidance.DAA, P100, replace(noisy, noise_seed=8))
    assert _same(a, b) and not _same(a, c)
    # the noise enters the DAA's view only: the flight itself stays self-consistent
    _check_self_consistent(a)
    pert, _, noise = noisy.kernel_arrays(3, FP)
    assert noise.shape == (FP.n_steps, 3, 4)
    assert np.std(noise[:, :, 0]) == pytest.approx(50.0, rel=0.05)


def test_decision_period_is_a_flight_parameter():
    fp2 = replace(FP, decision_period_s=2.0, capture_radius_m=FP.speed_mps * 2.0)
    traj = simulate(O3, D3, fp2, Guidance.DAA, P100)
    assert traj.turn.shape[0] <= fp2.n_steps == 500
    _check_self_consistent(traj)


def test_bad_perturbations_are_rejected():
    with pytest.raises(ValueError, match="delay_s"):
        simulate(O3, D3, FP, Guidance.DAA, P100, Perturbation(delay_s=(-1.0, 0.0, 0.0)))
    with pytest.raises(ValueError, match="3 aircraft"):
        simulate(O3, D3, FP, Guidance.DAA, P100, Perturbation(delay_s=(1.0,)))
    with pytest.raises(ValueError, match="speed"):
        simulate(O3, D3, FP, Guidance.DAA, P100, Perturbation(speed_error_mps=(-50.0,) * 3))
    with pytest.raises(ValueError, match="DIRECT"):
        simulate(O3, D3, FP, Guidance.DIRECT, None, Perturbation(wind_mps=(1.0, 0.0)))
