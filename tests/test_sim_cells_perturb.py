"""Perturbed cell flights (:func:`aamverify.flight.cells.fly_schedules` with a Perturbation): zero
flies bit for bit as before perturbations existed; a delay, a speed error, a heading error and
a wind do what they say."""

import hashlib
import math

import numpy as np
import pytest

from aamverify.flight.cells import CellSchedule, contract_excess, fly_schedules, measure_flight
from aamverify.flight.kinds import cell_schedules, setup_of
from aamverify.flight.kinematics import Perturbation
from aamverify.model import load_model

MODEL = load_model(None)
SETUPS = {s: setup_of(MODEL, s) for s in ("strategic_u", "collab_u", "collab_rec")}
LATTICE = SETUPS["strategic_u"].family.lattice
FP = SETUPS["strategic_u"].flight
T = MODEL.cell_time_s
IDS = (0, 5, 12345, 99991, 300001)
# sha256 of the flights below as flown by the code before perturbations existed (commit
# 1a6e916, the same script on that checkout): zero perturbation must not move a bit. The
# extra distance is left out: a late intruder's was shortened twice by its appearance time
# before the fix that followed (test_sim_cells checks the flown distance).
PRE_PERTURBATION_DIGEST = "f0c0d4ebde50bce679e7421aaa3bbecdb86c55152978b3af55c19cbd2f0bf0aa"


def _digest(perturbation: Perturbation | None) -> str:
    h = hashlib.sha256()
    for setup in SETUPS.values():
        for sid in IDS:
            _, sch = cell_schedules(setup, sid % setup.family.count)
            f = fly_schedules(setup.family.lattice, sch, setup.flight, perturbation)
            t = f.trajectory
            for a in (t.state, t.turn, t.turn_time, t.end_step, t.arrived, t.speed):
                h.update(np.ascontiguousarray(a).tobytes())
            m = measure_flight(f, setup.metrics)
            h.update(np.array([m.hmd_m, f.track_error_m, *m.flight_time_s]).tobytes())
            h.update(contract_excess(setup.family.lattice, f).tobytes())
    return h.hexdigest()


def test_zero_perturbation_flies_bit_for_bit_as_before():
    assert _digest(None) == PRE_PERTURBATION_DIGEST
    assert _digest(Perturbation()) == PRE_PERTURBATION_DIGEST
    zeros = (0.0,) * 4
    assert _digest(Perturbation(delay_s=zeros, speed_error_mps=zeros,
                                heading_error_rad=zeros)) == PRE_PERTURBATION_DIGEST


def _walk(t0: float = 0.0) -> CellSchedule:
    """A straight three-cell walk through the centre then a 60° turn."""
    c = LATTICE.neighbours(0)
    nxt = [n for n in LATTICE.neighbours(c[0]) if n != 0 and n not in c][0]
    cells = (c[3], 0, c[0], nxt)
    return CellSchedule(cells, tuple(t0 + k * T for k in range(len(cells))))


def test_a_delay_flies_the_same_path_later():
    base = fly_schedules(LATTICE, (_walk(),), FP).trajectory
    late = fly_schedules(LATTICE, (_walk(),), FP, Perturbation(delay_s=(30.0,))).trajectory
    assert int(late.start_step[0]) == 30 and np.isnan(late.state[:30, 0, 0]).all()
    assert np.allclose(late.state[30:30 + len(base.state), 0], base.state[:, 0], atol=1e-6)
    assert late.end_step[0] == base.end_step[0] + 30
    # the plan still holds the cells at the planned times: the contract is broken
    flight = fly_schedules(LATTICE, (_walk(),), FP, Perturbation(delay_s=(30.0,)))
    assert flight.schedules == (_walk(),) and contract_excess(LATTICE, flight)[0] > 500.0


@pytest.mark.parametrize("err", [-4.0, 4.0])
def test_a_speed_error_runs_ahead_of_or_behind_the_schedule(err):
    base = fly_schedules(LATTICE, (_walk(),), FP).trajectory
    f = fly_schedules(LATTICE, (_walk(),), FP, Perturbation(speed_error_mps=(err,)))
    t = f.trajectory
    assert t.arrived.all() and t.speed[0] == FP.speed_mps + err
    ratio = FP.speed_mps / (FP.speed_mps + err)
    assert abs(float(t.end_time_s[0]) - float(base.end_time_s[0]) * ratio) <= 2.0
    assert f.track_error_m < 50.0  # it follows the path, at its own pace


def test_a_heading_error_is_flown_out():
    f = fly_schedules(LATTICE, (_walk(),), FP, Perturbation(heading_error_rad=(0.25,)))
    base = fly_schedules(LATTICE, (_walk(),), FP).trajectory
    assert abs(f.trajectory.state[0, 0, 2] - base.state[0, 0, 2] - 0.25) < 1e-12
    assert f.trajectory.arrived.all() and 1.0 < f.track_error_m < 100.0


def test_a_crosswind_is_crabbed_through_on_the_straight_legs():
    sched = _walk()
    f = fly_schedules(LATTICE, (sched,), FP, Perturbation(wind_mps=(5.0, 5.0)))
    t = f.trajectory
    assert t.wind == (5.0, 5.0) and t.arrived.all()
    # inside the first cell time the aircraft is on the first leg's line
    a, b = LATTICE.centroids[sched.cells[0]], LATTICE.centroids[sched.cells[1]]
    u = (b - a) / np.hypot(*(b - a))
    xy = t.state[5:40, 0, :2] - a
    cross = np.abs(xy[:, 0] * u[1] - xy[:, 1] * u[0])
    assert cross.max() < 30.0
    # its heading is not its ground track: it crabs into the wind
    psi = t.state[20, 0, 2]
    track = math.atan2(*(t.state[21, 0, :2] - t.state[20, 0, :2]))
    assert abs((psi - track + math.pi) % (2 * math.pi) - math.pi) > 0.02


def test_noise_and_bad_values_are_refused():
    with pytest.raises(ValueError, match="noise"):
        fly_schedules(LATTICE, (_walk(),), FP, Perturbation(position_noise_m=(10.0,)))
    with pytest.raises(ValueError, match="delay"):
        fly_schedules(LATTICE, (_walk(),), FP, Perturbation(delay_s=(-1.0,)))
    with pytest.raises(ValueError, match="1 aircraft"):
        fly_schedules(LATTICE, (_walk(),), FP, Perturbation(delay_s=(1.0, 2.0)))
