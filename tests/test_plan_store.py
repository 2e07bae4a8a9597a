"""The plan store is the planner's answer, the flights fly it, and ``prove strategic`` refuses a
stored plan it cannot prove."""

from __future__ import annotations

import random

import numpy as np
import pytest

import aamverify.flight.schedules as schedules
import aamverify.strategic.prove as prove_mod
from aamverify.airspace import HexLattice
from aamverify.errors import InputError
from aamverify.scenarios import UniformFamily
from aamverify.strategic import store
from aamverify.strategic.plan import Plan, check_plan
from aamverify.strategic.prove import plan_representatives, prove_set

LAT = HexLattice(2)
STRATEGIC = UniformFamily(LAT)  # strategic_u's family
REGULAR = UniformFamily(LAT, 3)  # the recovery sets' regular triples
FAMILIES = (STRATEGIC, REGULAR)


@pytest.mark.parametrize("family", FAMILIES, ids=("strategic_u", "regulars"))
def test_the_store_holds_every_representative_with_a_valid_plan(family):
    held = store.stored_plans(family)
    reps = store.representatives(family)
    assert sorted(held) == reps and len(reps) == {4: 10310, 3: 1176}[family.n_aircraft]
    for rep in random.Random(3).sample(reps, 300):
        assert check_plan(LAT, family.unrank(rep), held[rep]) == []


def test_a_sample_planned_again_is_the_stored_plan():
    """40 representatives of each family, CP-SAT ones among them, planned afresh."""
    for family in FAMILIES:
        reps = random.Random(family.n_aircraft).sample(store.representatives(family), 40)
        planned = plan_representatives(family, reps)
        assert {c.status for c in planned.values()} == {"SHORTEST", "OPTIMAL"}
        held = store.stored_plans(family)
        assert [r for r in reps if planned[r].plan != held[r]] == []


@pytest.mark.slow
@pytest.mark.parametrize("family", FAMILIES, ids=("strategic_u", "regulars"))
def test_every_representative_planned_again_is_the_stored_plan(family):
    reps = store.representatives(family)
    planned = plan_representatives(family, reps, workers=2)
    held = store.stored_plans(family)
    assert [r for r in reps if planned[r].plan != held[r]] == []


def test_the_flights_read_the_store_and_plan_what_it_lacks(monkeypatch, tmp_path):
    schedules._REP_PLANS.clear()
    monkeypatch.setattr(schedules, "candidate_plan", _no_planner)
    rep = store.representatives(STRATEGIC)[17]
    assert schedules.strategic_plan(STRATEGIC, rep) == store.stored_plan(STRATEGIC, rep)
    other = UniformFamily(LAT, 2)  # no store file: planned
    assert store.stored_plans(other) == {}
    with pytest.raises(RuntimeError, match="planner called"):
        schedules.strategic_plan(other, 5)
    schedules._REP_PLANS.clear()


def _no_planner(*a, **k):
    raise RuntimeError("planner called")


def test_a_corrupt_stored_plan_stops_the_flight(monkeypatch):
    rep = store.representatives(STRATEGIC)[5]
    good = store.stored_plan(STRATEGIC, rep)
    bad = Plan((good.paths[1],) + good.paths[1:])  # V0 given V1's path
    schedules._REP_PLANS.clear()
    monkeypatch.setattr(schedules, "stored_plan", lambda fam, r: bad)
    with pytest.raises(InputError, match="fails the checker"):
        schedules.strategic_plan(STRATEGIC, rep)
    schedules._REP_PLANS.clear()


def _worse(plan: Plan) -> Plan:
    """V0 held one slot at its origin: one slot more than the optimum."""
    p = plan.paths[0]
    return Plan(((p[0], p[0]) + p[1:],) + plan.paths[1:])


def test_prove_strategic_refuses_a_stored_plan_it_cannot_prove(monkeypatch):
    ids = [0, 1, 2, 150]
    reps = sorted(set(STRATEGIC.orbit_table(LAT.symmetry_table, np.array(ids))[0].tolist()))
    clean = prove_set(STRATEGIC, ids)
    assert clean.verdict == "PROVED"
    held = {r: store.stored_plan(STRATEGIC, r) for r in reps}

    later = {r: _worse(p) for r, p in held.items()}
    monkeypatch.setattr(prove_mod, "stored_plan", lambda fam, r: later.get(r))
    report = prove_set(STRATEGIC, ids)
    assert report.verdict == "COUNTEREXAMPLE"
    assert all("plan store" in r.detail and "not the proved optimum" in r.detail
               for r in report.records)

    # aircraft sharing a cell, at the optimum's objective
    swapped = {r: Plan((p.paths[1],) + p.paths[1:]) for r, p in held.items()}
    monkeypatch.setattr(prove_mod, "stored_plan", lambda fam, r: swapped.get(r))
    report = prove_set(STRATEGIC, ids)
    assert report.verdict == "COUNTEREXAMPLE"
