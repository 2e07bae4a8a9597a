"""The coordination rules flown in the recovery sets (aamverify.flight.recovery,
docs/coordination.md "The recovery sets"): the order (regulars by their plans, the intruder last),
the paper's timeouts ended with the flights mapped, a regular keeping its plan under the priority
rule, the plan measure of the mapping, and the seeded faults seen in flight. Without the table the
loop flies the committed study bit for bit (tests/test_sim_rec_perturb.py's digests and
test_without_the_table_the_recovery_rows_are_the_committed_study)."""

from pathlib import Path

import numpy as np
import pytest
from committed_rows import assert_flies_the_committed_rows, committed

from aamverify.flight import kinds
from aamverify.flight.coordination import map_flight
from aamverify.flight.recovery import MODE_PLAN
from aamverify.model import load_model

ROOT = Path(__file__).resolve().parents[1]
MODELS = ROOT / "models"
SET = "daa_rec1.00nmi"
#: Scenarios the paper's DAA times out in (the committed study's rows say so, checked below);
#: under both rules each holds an aircraft at a shared destination.
PAPER_TIMEOUTS = (8444, 10528, 19636)


def _setup(path: Path) -> kinds.FlightSetup:
    return kinds.setup_of(load_model(path), SET)


def test_without_the_table_the_recovery_rows_are_the_committed_study() -> None:
    setup = _setup(MODELS / "paper.toml")
    assert setup.abstraction is None
    assert_flies_the_committed_rows(setup, PAPER_TIMEOUTS)


def test_both_rules_end_the_paper_timeouts_and_the_flights_map() -> None:
    setup = _setup(MODELS / "coordination.toml")
    assert setup.abstraction is not None
    assert committed(SET, PAPER_TIMEOUTS)["timeout"].all()
    for sid in PAPER_TIMEOUTS:
        f = kinds.fly_scenario(setup, sid)
        assert not f.metrics.timeout and f.trajectory.arrived.all(), sid
        assert f.mapping is not None and f.mapping.ok, (sid, f.mapping)
        seen = [e.kind for e in f.events]
        assert seen.count("depart") == seen.count("arrive") == 4
        assert "hold" in seen, sid
        row = dict(zip(setup.columns, kinds.scenario_row(setup, sid), strict=True))
        assert row["coord_mapped"] == 1 and row["coord_violation"] == ""


def test_the_regulars_rank_by_their_plans_and_the_intruder_last() -> None:
    setup = _setup(MODELS / "coordination.toml")
    for sid in PAPER_TIMEOUTS:
        f = kinds.fly_scenario(setup, sid)
        rank = {e.aircraft: e.rank for e in f.events if e.kind == "depart"}
        assert rank[3] == 3  # the intruder: no plan, it gives way
        eta = [r[-1, 0] for r in f.recovery.references]  # each plan at its destination
        assert sorted(range(3), key=lambda i: (eta[i], i)) == sorted(range(3), key=rank.get)
        intruder = next(e for e in f.events if e.kind == "depart" and e.aircraft == 3)
        assert intruder.t == pytest.approx(f.recovery.appear_s)


def test_a_regular_outranking_its_intruders_keeps_its_plan() -> None:
    """The priority rule: an obeyed alert of level >= 2 that leaves a regular on its plan (the
    paper's loop would have made it deviate), and fewer regulars deviate than there."""
    coord = kinds.fly_scenario(_setup(MODELS / "coordination.toml"), 3345)
    paper = kinds.fly_scenario(_setup(MODELS / "paper.toml"), 3345)
    rec = coord.recovery
    assert rec is not None and paper.recovery is not None
    steps = rec.mode.shape[0] - 1
    alert = coord.trajectory.alert[:steps]
    kept = rec.obey[:steps] & (alert >= 2) & (rec.mode[:steps] == MODE_PLAN)
    assert kept.any()
    assert rec.deviated.sum() < paper.recovery.deviated.sum()


def test_the_mapping_measures_a_regular_on_plan_by_its_plan() -> None:
    setup = _setup(MODELS / "coordination.toml")
    f = kinds.fly_scenario(setup, PAPER_TIMEOUTS[0])
    ab, spacing = setup.abstraction, setup.model.airspace.cell_spacing_m
    on_plan = f.recovery.mode == MODE_PLAN
    eta = np.array([r[-1, 0] for r in f.recovery.references] + [np.nan])
    assert map_flight(ab, f.trajectory, f.events, spacing, spacing, on_plan, eta).ok
    # a plan that would still be flying reach_cells + 1 cell times later: beyond reach (A3)
    cell_time = spacing / f.trajectory.params.speed_mps
    late = eta + (ab.reach + 1) * cell_time
    got = map_flight(ab, f.trajectory, f.events, spacing, spacing, on_plan, late)
    assert not got.ok and "cell times of plan left, more than reach_cells" in got.violation
    # a plan that has (nearly) arrived while its aircraft is still uncleared: inside the hold
    early = eta - 20 * cell_time
    got = map_flight(ab, f.trajectory, f.events, spacing, spacing, on_plan, early)
    assert not got.ok and "uncleared, fewer than hold_cells" in got.violation
    # and without the plan measure the on-plan leaders' corners break A2's distance check
    flat = map_flight(ab, f.trajectory, f.events, spacing, spacing)
    assert flat.ok or flat.violation.startswith(("A2", "A3"))


@pytest.mark.parametrize("mutant, expect", [
    ("occupied.toml", "timeout"),  # a later aircraft admitted into an occupied destination
    ("reorder.toml", "C1"),  # the order changed at a conflict: flights leave the proof
])
def test_the_seeded_faults_show_in_the_recovery_flights(mutant: str, expect: str) -> None:
    setup = _setup(MODELS / "mutants" / "coordination" / mutant)
    variant = _setup(MODELS / "coordination.toml")
    ids = (8444, 10528, 19636, 36624)  # the paper's DAA times out in each
    flights = [kinds.fly_scenario(setup, sid) for sid in ids]
    if expect == "timeout":
        assert not any(kinds.fly_scenario(variant, sid).metrics.timeout for sid in ids)
        assert any(f.metrics.timeout for f in flights)
    else:
        reordered = [f for f in flights if any(e.kind == "reorder" for e in f.events)]
        assert reordered
        assert all(not f.mapping.ok and f.mapping.violation.startswith(expect)
                   for f in reordered)


def test_a_coordinated_recovery_flight_is_deterministic() -> None:
    """A coordinated recovery flight flown twice gives the same log (the campaign row, the
    export and the replay all fly it again)."""
    setup = _setup(MODELS / "coordination.toml")
    a = kinds.fly_scenario(setup, PAPER_TIMEOUTS[1])
    b = kinds.fly_scenario(setup, PAPER_TIMEOUTS[1])
    assert a.events == b.events and a.mapping == b.mapping
    assert np.array_equal(a.trajectory.state, b.trajectory.state, equal_nan=True)
