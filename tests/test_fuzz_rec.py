"""Recovery cases (the ``daa-recovery`` kind of :mod:`aamverify.flight.kinds`): the zero
perturbation is the campaign's flight bit for bit, the intruder's appearance time and the
decision period do what they say, fewer regulars fly fewer aircraft, and bad cases are one
clear error."""

import math
from dataclasses import replace

import numpy as np
import pytest

from aamverify.errors import InputError
from aamverify.exchange.replay import trajectory_digest
from aamverify.exchange.sources import fly_source, scenario_source
from aamverify.falsify.margins import evaluate, outcome_of
from aamverify.flight.kinds import Case, case_from_json, fly_case, fly_scenario, setup_of, zero_case
from aamverify.flight.perturbations import RECOVERY
from aamverify.model import load_model

MODEL = load_model(None)
ZERO = {n: ((s.zero,) * (3 + (not s.per_regular)) if s.per_aircraft else s.zero)
        for n, s in RECOVERY.items()}


def RecCase(set_name, scenario, regulars, values=None, noise_seed=0):  # noqa: N802
    """A ``daa-recovery`` case (the old constructor's argument order)."""
    return Case("daa-recovery", set_name, scenario, regulars, values or {}, noise_seed)


def fly_rec_case(model, case):
    """``(setup, the full scenario, the recovery flight, metrics)`` of a case."""
    f = fly_case(model, case)
    return f.setup, f.setup.family.unrank(case.scenario), f.recovery, f.metrics


@pytest.mark.parametrize("set_name, sid", [("daa_rec1.00nmi", 5), ("daa_rec1.00nmi", 123456),
                                           ("daa_rec0.66nmi", 0), ("daa_rec0.66nmi", 373679)])
def test_zero_perturbation_is_the_campaigns_flight_bit_for_bit(set_name, sid):
    f = fly_scenario(setup_of(MODEL, set_name), sid)
    flight, m = f.recovery, f.metrics
    want = trajectory_digest(flight.trajectory)
    for case in (RecCase(set_name, sid, (0, 1, 2)), RecCase(set_name, sid, (0, 1, 2), ZERO),
                 zero_case(setup_of(MODEL, set_name), sid)):
        _, _, again, m2 = fly_rec_case(MODEL, case)
        assert trajectory_digest(again.trajectory) == want
        assert np.array_equal(again.mode, flight.mode) and m2.hmd_m == m.hmd_m
    # and the export of the unperturbed scenario flies the recovery loop too (the intruder late)
    flown = fly_source(MODEL, scenario_source(MODEL, set_name, sid))
    assert trajectory_digest(flown.trajectory) == want
    assert flown.trajectory.start_step[-1] == 30 and len(flown.names) == 4


@pytest.mark.parametrize("t, dt", [(0.0, 1.0), (71.3, 1.0), (300.0, 2.0), (45.2, 0.5)])
def test_the_intruder_appears_at_the_perturbed_time_rounded_up_to_a_decision(t, dt):
    case = RecCase("daa_rec1.00nmi", 5, (0, 1, 2),
                   {"appear_time_s": t, "decision_period_s": dt})
    _, _, flight, _ = fly_rec_case(MODEL, case)
    tr = flight.trajectory
    assert tr.params.decision_period_s == dt
    assert tr.params.capture_radius_m == pytest.approx(tr.params.speed_mps * dt)
    assert tr.start_step[-1] == math.ceil(t / dt - 1e-9)
    assert (tr.start_step[:-1] == 0).all()


def test_fewer_regulars_fly_fewer_aircraft_and_the_intruder_always():
    _, scenario, flight, m = fly_rec_case(MODEL, RecCase("daa_rec0.66nmi", 9, (2,)))
    assert flight.trajectory.n_aircraft == 2
    c = flight.trajectory.origins
    lat = setup_of(MODEL, "daa_rec0.66nmi").family.lattice
    assert np.array_equal(c[0], lat.centroids[scenario.missions[2].origin])
    assert np.array_equal(c[1], lat.centroids[scenario.missions[-1].origin])
    assert m.arrived.shape == (2,)
    out = evaluate(MODEL, RecCase("daa_rec0.66nmi", 9, (2,)))
    assert set(out.margins) == {"hmd", "nmac", "timeout", "excursion"}


def test_json_round_trip_and_bad_cases():
    case = RecCase("daa_rec1.00nmi", 7, (0, 2), {"appear_time_s": 55.5})
    assert case_from_json(MODEL, case.to_json()) == case
    with pytest.raises(InputError, match="unknown perturbation 'gust_mps'"):
        case_from_json(MODEL, {"set_name": "daa_rec1.00nmi", "scenario": 1, "regulars": [0],
                           "values": {"gust_mps": 3.0}})
    with pytest.raises(InputError, match="allowed a list of numbers, one per aircraft"):
        case_from_json(MODEL, {"set_name": "daa_rec1.00nmi", "scenario": 1, "regulars": [0],
                           "values": {"delay_s": 3.0}})
    with pytest.raises(InputError, match="allowed one per flying regular"):
        fly_rec_case(MODEL, RecCase("daa_rec1.00nmi", 1, (0,), {"delay_s": (3.0, 1.0)}))
    with pytest.raises(InputError, match="allowed one per flying aircraft"):
        fly_rec_case(MODEL, RecCase("daa_rec1.00nmi", 1, (0,), {"speed_error_mps": (1.0,)}))
    with pytest.raises(InputError, match="noise_seed"):
        case_from_json(MODEL, {"set_name": "daa_rec1.00nmi", "scenario": 1, "regulars": [0],
                           "noise_seed": "x"})
    noisy = RecCase("daa_rec1.00nmi", 7, (1,), {"delay_s": (4.0,),
                                                "speed_error_mps": (1.0, -2.0),
                                                "position_noise_m": 30.0}, 123)
    assert case_from_json(MODEL, noisy.to_json()) == noisy
    for regs in ((), (3,), (0, 0)):
        with pytest.raises(InputError, match="allowed distinct indices 0..2"):
            fly_rec_case(MODEL, RecCase("daa_rec1.00nmi", 1, regs))
    with pytest.raises(InputError, match="allowed a number"):
        case_from_json(MODEL, {"set_name": "daa_rec1.00nmi", "scenario": 1, "regulars": [0],
                           "values": {"appear_time_s": "soon"}})
    with pytest.raises(InputError, match="allowed 0 <= appearance <"):
        fly_rec_case(MODEL, RecCase("daa_rec1.00nmi", 1, (0,), {"appear_time_s": 1000.0}))
    with pytest.raises(InputError, match="recovery case of daa_u1.00nmi: allowed a fuzz case"):
        fly_rec_case(MODEL, RecCase("daa_u1.00nmi", 1, (0,)))


def test_a_bad_recovery_counterexample_file_is_one_clear_error(tmp_path, capsys):
    import json

    from aamverify.cli import main

    f = tmp_path / "counterexample-0.json"
    for case in ({"set_name": "daa_rec1.00nmi", "scenario": 1, "regulars": [0],
                  "values": {"appear_time_s": "soon"}},
                 {"set_name": "daa_rec1.00nmi", "scenario": 1, "regulars": 0},
                 {"set_name": "daa_rec1.00nmi", "scenario": 10**9, "regulars": [0]}):
        f.write_text(json.dumps({"case": case, "property": "hmd"}))
        assert main(["export", str(f), "--format", "csv", "--out", str(tmp_path / "o.csv")]) == 2
        err = capsys.readouterr().err.strip()
        assert err and "\n" not in err and "Traceback" not in err


def _counted_oracle(traj, i, j, thr, substeps=64):
    """Independent oracle by dense sampling (no piecewise-linear minimum): a pair's separation
    on appearance, and its closest re-approach once it has reached ``thr`` and stopped
    opening (inf if it never does)."""
    _, xy = traj.dense(substeps)
    d = np.hypot(*(xy[:, i] - xy[:, j]).T)
    d = d[np.isfinite(d)]
    for q in range(len(d)):
        if d[q] >= thr:
            for r in range(q, len(d) - 1):
                if d[r + 1] < d[r]:
                    return d[0], d[r:].min()
            return d[0], math.inf
    return d[0], math.inf


@pytest.mark.parametrize("set_name", ["daa_rec1.00nmi", "daa_rec0.66nmi"])
def test_an_intruder_appearing_on_a_regular_is_appeared_in_conflict_not_a_violation(set_name):
    """At 270 s scenario 0's V0 is at the intruder's origin centroid: the pair starts metres
    apart. It is reported as appeared in conflict, with its separation on appearance, and its
    separation counts only once it has first reached the threshold."""
    case = RecCase(set_name, 0, (0,), {"appear_time_s": 270.0})
    _, _, flight, m = fly_rec_case(MODEL, case)
    out = evaluate(MODEL, case)
    mp = setup_of(MODEL, set_name).metrics
    assert out.hmd_m < mp.nmac_m  # the raw minimum is the pop-up itself
    for prop, thr in (("hmd", mp.hmd_violation_m), ("nmac", mp.nmac_m)):
        (pair,) = out.appeared_in_conflict[prop]
        assert pair[:2] == (0, 1)
        d0, after = _counted_oracle(flight.trajectory, 0, 1, thr)
        assert pair[2] == pytest.approx(d0, abs=1e-6) and pair[2] < thr
        assert pair[3] <= pair[2]
        want = (after if math.isfinite(after) else 1e9) - thr  # as the margins write inf
        assert out.margins[prop] == pytest.approx(want, abs=0.1)
    assert not out.violated("hmd") and not out.violated("nmac")


def test_an_intruder_appearing_just_clear_still_counts_its_violation():
    """Appearing at 241 s the intruder is beyond 0.66 nmi of V0 on appearance, then within it
    5 s later: a violation of the loop, reported as one (nothing appeared in conflict)."""
    case = RecCase("daa_rec1.00nmi", 0, (0,), {"appear_time_s": 241.0})
    _, _, flight, m = fly_rec_case(MODEL, case)
    out = evaluate(MODEL, case)
    mp = setup_of(MODEL, "daa_rec1.00nmi").metrics
    d0, _ = _counted_oracle(flight.trajectory, 0, 1, mp.hmd_violation_m)
    assert d0 >= mp.hmd_violation_m
    assert out.appeared_in_conflict == {}
    assert out.violated("hmd") and out.margins["hmd"] == m.hmd_m - mp.hmd_violation_m


@pytest.mark.parametrize("set_name, sid", [("daa_rec1.00nmi", 5), ("daa_rec0.66nmi", 0)])
def test_unperturbed_cases_have_nothing_appeared_in_conflict(set_name, sid):
    flight = fly_case(MODEL, RecCase(set_name, sid, (0, 1, 2)))
    out = evaluate(MODEL, RecCase(set_name, sid, (0, 1, 2)))
    assert out.appeared_in_conflict == {}
    # the same margins as without the appeared-in-conflict rule (as a daa flight counts them)
    plain = outcome_of(replace(flight, setup=replace(flight.setup, kind="daa")))
    assert out.margins == plain.margins
