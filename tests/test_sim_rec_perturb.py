"""The recovery kernel's perturbation inputs (:func:`aamverify.flight.recovery.fly_recovery` with a
:class:`~aamverify.flight.kinematics.Perturbation`): zero flies bit for bit as the kernel before
them; a
regular on plan flies exactly the perturbed cell flight of its plan; each input does what it
says; bad perturbations are one clear error."""

from __future__ import annotations

import importlib.util
import json
import math
from pathlib import Path

import numpy as np
import pytest

from aamverify.errors import InputError
from aamverify.flight.cells import fly_schedules
from aamverify.flight.kinds import fly_case, setup_of
from aamverify.flight.kinematics import Perturbation, fly
from aamverify.flight.recovery import MODE_PLAN, RecoveryRules, fly_recovery, measure_recovery
from aamverify.flight.schedules import recovery_schedules
from aamverify.model import load_model

MODEL = load_model(None)
DATA = Path(__file__).parent / "data"
SETUP = setup_of(MODEL, "daa_rec1.00nmi")
LAT = SETUP.family.lattice
FP = SETUP.flight


def _recorder():
    spec = importlib.util.spec_from_file_location("rec0", DATA / "record_rec_zero_perturbation.py")
    assert spec is not None and spec.loader is not None
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def _scenario(sid: int):
    sc = SETUP.family.unrank(sid)
    scheds = recovery_schedules(SETUP.family, sid, LAT.spacing / FP.speed_mps)
    c = LAT.centroids
    return scheds, (c[sc.missions[-1].origin], c[sc.missions[-1].destination])


def test_zero_perturbation_flies_bit_for_bit_as_the_kernel_before_it():
    rec = _recorder()
    recorded = json.loads((DATA / "rec_zero_perturbation_digests.json").read_text())
    assert set(recorded["digests"]) == {rec.key(c) for c in rec.CASES}
    for case in rec.CASES:
        f = fly_case(MODEL, rec.rec_case(case))
        flight, m = f.recovery, f.metrics
        assert rec.digest(flight, m) == recorded["digests"][rec.key(case)], (
            f"{rec.key(case)}: differs from commit {recorded['recorded_at_commit']}")


def test_an_explicit_zero_perturbation_is_no_perturbation():
    scheds, intr = _scenario(5867)
    base = fly_recovery(LAT, scheds, intr, FP, SETUP.daa_params)
    z = (0.0,) * 4
    zero = fly_recovery(LAT, scheds, intr, FP, SETUP.daa_params, RecoveryRules(),
                        Perturbation(z, z, z, z, z, (0.0, 0.0), 77))
    for a, b in ((base.trajectory.state, zero.trajectory.state), (base.mode, zero.mode),
                 (base.trajectory.turn_time, zero.trajectory.turn_time),
                 (base.trajectory.speed, zero.trajectory.speed)):
        assert a.tobytes() == b.tobytes()


def _far_intruder():
    """An intruder 200 km away, appearing at the last moment: the regulars never see an alert
    they must obey before it, so they fly their plans."""
    return (np.array([2e5, 2e5]), np.array([2e5 + 5000.0, 2e5]))


@pytest.mark.parametrize("pert", [
    Perturbation(delay_s=(0.0, 37.2, 0.0, 0.0)),
    Perturbation(speed_error_mps=(2.0, -3.0, 0.5, 0.0)),
    Perturbation(heading_error_rad=(0.2, -0.1, 0.0, 0.0)),
    Perturbation(wind_mps=(3.0, -4.0)),
    Perturbation(delay_s=(10.0, 0.0, 20.5, 0.0), speed_error_mps=(1.0, 1.0, -1.0, 0.0),
                 wind_mps=(-2.0, 1.0)),
])
def test_regulars_on_plan_fly_exactly_the_perturbed_cell_flight_of_their_plans(pert):
    """While a regular is on plan the recovery kernel tracks its plan exactly as sim_cells
    flies the same schedule under the same perturbation (late, fast or slow, in a wind)."""
    scheds, _ = _scenario(0)  # regulars of scenario 0: no alert between them is obeyed alone
    flight = fly_recovery(LAT, scheds, _far_intruder(), FP, SETUP.daa_params,
                          RecoveryRules(appear_time_s=999.0), pert)
    cells = fly_schedules(LAT, scheds, FP, Perturbation(
        delay_s=pert.delay_s[:3], speed_error_mps=pert.speed_error_mps[:3],
        heading_error_rad=pert.heading_error_rad[:3], wind_mps=pert.wind_mps))
    tr, tc = flight.trajectory, cells.trajectory
    assert not flight.deviated.any()
    for i in range(3):
        on = flight.mode[:, i] == MODE_PLAN
        k = np.flatnonzero(on)
        assert k.size > 100
        k = k[k < tc.state.shape[0]]
        assert np.array_equal(tr.state[k, i], tc.state[k, i])
        assert tr.start_step[i] == tc.start_step[i]
        assert tr.end_step[i] == tc.end_step[i] and tr.arrived[i] == tc.arrived[i]


def _self_consistent(tr):
    p = tr.params
    for i in range(tr.n_aircraft):
        for k in range(int(tr.start_step[i]), int(tr.end_step[i])):
            x, y, psi = tr.state[k, i]
            got = fly(x, y, psi, int(tr.turn[k, i]), float(tr.turn_time[k, i]),
                      float(tr.speed[i]), p.turn_rate_rad_s, tr.wind[0], tr.wind[1],
                      p.decision_period_s)
            assert np.allclose(got[:2], tr.state[k + 1, i, :2], atol=1e-9, rtol=0)


def test_a_delayed_regular_is_absent_until_its_departure_then_on_its_late_reference():
    scheds, intr = _scenario(5)
    flight = fly_recovery(LAT, scheds, intr, FP, SETUP.daa_params, RecoveryRules(),
                          Perturbation(delay_s=(0.0, 40.5, 0.0, 0.0)))
    tr = flight.trajectory
    assert list(tr.start_step) == [0, 41, 0, 30]  # rounded up; the intruder at 30 s
    assert np.isnan(tr.state[:41, 1]).all() and not np.isnan(tr.state[41, 1]).any()
    assert (flight.mode[:41, 1] == -1).all() and flight.mode[41, 1] != -1
    # at its departure it is where its plan, 40.5 s late, puts it 0.5 s after the origin
    c0 = LAT.centroids[scheds[1].cells[0]]
    assert math.hypot(*(tr.state[41, 1, :2] - c0)) == pytest.approx(0.5 * FP.speed_mps,
                                                                    abs=1e-6)
    _self_consistent(tr)
    m = measure_recovery(flight, SETUP.metrics)
    assert m.flight_time_s[1] == pytest.approx(tr.end_time_s[1] - 41.0)


def test_speed_heading_and_wind_reach_the_flight_and_what_the_daa_sees():
    scheds, intr = _scenario(5)
    pert = Perturbation(speed_error_mps=(3.0, 0.0, 0.0, -2.0),
                        heading_error_rad=(0.0, 0.0, 0.0, 0.25), wind_mps=(4.0, -3.0))
    flight = fly_recovery(LAT, scheds, intr, FP, SETUP.daa_params, RecoveryRules(), pert)
    tr = flight.trajectory
    assert list(tr.speed) == [FP.speed_mps + 3.0, FP.speed_mps, FP.speed_mps,
                              FP.speed_mps - 2.0]
    assert tr.wind == (4.0, -3.0)
    psi0 = math.atan2(*(intr[1] - intr[0])) % (2 * math.pi)
    assert tr.state[30, 3, 2] == pytest.approx((psi0 + 0.25) % (2 * math.pi))
    _self_consistent(tr)


def test_sensor_noise_is_seeded_and_changes_only_what_the_daa_sees():
    scheds, intr = _scenario(5)

    def run(seed, sigma=80.0):
        return fly_recovery(LAT, scheds, intr, FP, SETUP.daa_params, RecoveryRules(),
                            Perturbation(position_noise_m=(sigma,) * 4,
                                         velocity_noise_mps=(2.0,) * 4, noise_seed=seed))

    a, b, c = run(1), run(1), run(2)
    assert a.trajectory.state.tobytes() == b.trajectory.state.tobytes()
    base = fly_recovery(LAT, scheds, intr, FP, SETUP.daa_params)
    # before any DAA decision uses noise (regulars on plan ignore their alerts) the flights
    # agree; with it the alerts, and so the flights, differ
    assert np.array_equal(a.trajectory.state[:30], base.trajectory.state[:30], equal_nan=True)
    assert not np.array_equal(a.trajectory.alert, base.trajectory.alert)
    assert not np.array_equal(a.trajectory.alert, c.trajectory.alert)
    _self_consistent(a.trajectory)


@pytest.mark.parametrize("pert, fragment", [
    (Perturbation(delay_s=(0.0, 0.0, 0.0, 5.0)), "intruder delay"),
    (Perturbation(delay_s=(0.0, 0.0)), "2 values for 4 aircraft"),
    (Perturbation(speed_error_mps=(-50.0, 0.0, 0.0, 0.0)), "speed <= 0"),
    (Perturbation(delay_s=(1000.0, 0.0, 0.0, 0.0)), "delay_s must be in"),
    (Perturbation(wind_mps=(math.inf, 0.0)), "finite"),
])
def test_bad_perturbations_are_one_clear_error(pert, fragment):
    scheds, intr = _scenario(5)
    with pytest.raises(InputError, match=fragment):
        fly_recovery(LAT, scheds, intr, FP, SETUP.daa_params, RecoveryRules(), pert)
