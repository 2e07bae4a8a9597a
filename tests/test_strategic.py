"""Strategic planner: checker and Z3 reject broken plans; engines agree; symmetry; seeded bugs."""

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import aamverify.strategic.prove as prove_mod
from aamverify.airspace import HexLattice
from aamverify.scenarios import Mission, Scenario, UniformFamily
from aamverify.strategic.encodings import (
    solve_cpsat,
    time_expansion,
    z3_check_plan,
    z3_no_plan_within,
)
from aamverify.strategic.explicit import optimal_plan
from aamverify.strategic.plan import Plan, check_plan, lower_bound
from aamverify.strategic.prove import candidate_plan, map_plan, plan_scenario, prove_set

LAT = HexLattice(2)
PAPER = UniformFamily(LAT)
SLOW = settings(max_examples=12, deadline=None, suppress_health_check=[HealthCheck.too_slow])

# Two aircraft flying 7 -> 13 and 13 -> 7 along the same meridian: head-on.
HEAD_ON = Scenario((Mission(7, 13), Mission(13, 7)))
DETOUR = (13, 14, 5, 6, 18, 7)  # V1 around the west: one cell more than its distance
# V0 7 -> 13 down the meridian while V1 12 -> 18 crosses it through the centre
CROSSING = Scenario((Mission(7, 13), Mission(12, 18)))


def test_valid_plan_passes_both_checkers():
    plan = Plan(((7, 1, 0, 4, 13), DETOUR))
    assert check_plan(LAT, HEAD_ON, plan) == []
    assert z3_check_plan(LAT, HEAD_ON, plan) == []


@pytest.mark.parametrize("scenario,plan,kind,z3_label", [
    # a swap across the edge 0|4: V0 0->4 while V1 4->0
    (CROSSING, Plan(((7, 1, 0, 4, 13), (12, 3, 4, 0, 6, 18))), "swap", "no-swap"),
    # a shared cell: both in the centre cell 0 in slot 2
    (HEAD_ON, Plan(((7, 1, 0, 4, 13), (13, 4, 0, 1, 7))), "shared-cell", "exclusive"),
    # a non-neighbour move 7 -> 0 (two cells in one slot)
    (HEAD_ON, Plan(((7, 0, 4, 13), DETOUR)), "move", "move"),
    # flying on through its own destination
    (HEAD_ON, Plan(((7, 1, 0, 4, 13, 14, 13), DETOUR)), "early-arrival",
     ("one-cell", "arrive")),
    # not starting at the origin
    (HEAD_ON, Plan(((8, 1, 0, 4, 13), DETOUR)), "start", "start"),
])
def test_broken_plans_are_rejected_by_checker_and_z3(scenario, plan, kind, z3_label):
    assert {v.kind for v in check_plan(LAT, scenario, plan)} == {kind}
    broken = z3_check_plan(LAT, scenario, plan)
    assert broken and any(label.startswith(z3_label) for label in broken), broken


def test_head_on_pair_needs_a_detour_and_all_engines_agree():
    lb = lower_bound(LAT, HEAD_ON)
    explicit = optimal_plan(LAT, HEAD_ON)
    outcome = plan_scenario(LAT, HEAD_ON)
    assert outcome.verdict == "PROVED" and outcome.method == "cpsat+z3"
    assert outcome.objective == explicit.objective > lb
    assert z3_no_plan_within(LAT, HEAD_ON, outcome.objective - 1) == "unsat"
    assert z3_no_plan_within(LAT, HEAD_ON, outcome.objective) == "sat"


def test_the_flown_plan_is_the_plan_the_proof_proves():
    """Campaigns fly ``candidate_plan`` (no Z3 per orbit); it must be the plan that
    ``plan_scenario`` then proves optimal, for a detour (CP-SAT) and a shortest-path case."""
    for scenario in (HEAD_ON, PAPER.unrank(0), PAPER.unrank(150)):
        flown = candidate_plan(LAT, scenario)
        proved = plan_scenario(LAT, scenario)
        assert proved.verdict == "PROVED"
        assert flown.plan == proved.plan and flown.method == proved.method
    assert [candidate_plan(LAT, s).status for s in (HEAD_ON, PAPER.unrank(150))] == [
        "OPTIMAL", "SHORTEST"]


@st.composite
def small_scenarios(draw, n):
    return UniformFamily(LAT, n).unrank(draw(st.integers(0, UniformFamily(LAT, n).count - 1)))


@SLOW
@given(st.integers(2, 3).flatmap(small_scenarios))
def test_cpsat_z3_and_explicit_search_agree(scenario):
    explicit = optimal_plan(LAT, scenario)
    assert explicit is not None and check_plan(LAT, scenario, explicit) == []
    outcome = plan_scenario(LAT, scenario)
    assert outcome.verdict == "PROVED"
    assert outcome.objective == explicit.objective
    assert check_plan(LAT, scenario, outcome.plan) == []
    assert z3_check_plan(LAT, scenario, outcome.plan) == []
    assert z3_no_plan_within(LAT, scenario, explicit.objective - 1) == "unsat"
    # CP-SAT with generous horizons finds the same optimum
    d = max(LAT.distance(m.origin, m.destination) for m in scenario.missions)
    status, plan = solve_cpsat(LAT, scenario, time_expansion(
        LAT, scenario, (d + 6,) * scenario.n_aircraft))
    assert status == "OPTIMAL" and plan.objective == explicit.objective


@SLOW
@given(st.integers(0, PAPER.count - 1), st.integers(0, 11))
def test_symmetric_scenario_gets_mapped_plan_with_same_objective(i, g):
    scenario = PAPER.unrank(i)
    cmap = LAT.symmetry_table[g]
    image = Scenario(tuple(sorted(Mission(int(cmap[m.origin]), int(cmap[m.destination]))
                                  for m in scenario.missions)))
    here, there = plan_scenario(LAT, scenario), plan_scenario(LAT, image)
    assert here.verdict == there.verdict == "PROVED"
    assert here.objective == there.objective
    mapped = map_plan(here.plan, cmap)
    assert check_plan(LAT, image, mapped) == [] and mapped.objective == there.objective


def test_four_aircraft_optimum_matches_explicit_search():
    scenario = PAPER.unrank(1)  # V1 and V2 share destination 13 at equal distance
    outcome = plan_scenario(LAT, scenario)
    assert outcome.method == "cpsat+z3"
    assert outcome.objective == optimal_plan(LAT, scenario).objective == 17


def test_prove_set_sample_is_proved_and_covers_every_id():
    ids = list(range(0, PAPER.count, 4001))
    report = prove_set(PAPER, ids, workers=1)
    assert report.verdict == "PROVED"
    assert [r.scenario_id for r in report.records] == ids
    assert report.summary()["verdicts"] == {"PROVED": len(ids)}


# --- seeded bugs: the prover must fail, not pass --------------------------------------------


def test_seeded_suboptimal_solver_is_caught_by_z3(monkeypatch):
    worse = Plan(((7, 8, 1, 0, 4, 13), DETOUR))  # valid, but one cell more than optimal
    assert check_plan(LAT, HEAD_ON, worse) == [] and worse.objective == 10
    monkeypatch.setattr(prove_mod, "solve_cpsat", lambda *a, **k: ("OPTIMAL", worse))
    outcome = plan_scenario(LAT, HEAD_ON)
    assert outcome.verdict == "COUNTEREXAMPLE"
    assert "Z3 finds a plan with objective < 10" in outcome.detail


def test_seeded_invalid_solver_plan_is_caught(monkeypatch):
    monkeypatch.setattr(prove_mod, "solve_cpsat", lambda *a, **k: (
        "OPTIMAL", Plan(((7, 1, 0, 4, 13), (13, 4, 0, 1, 7)))))
    outcome = plan_scenario(LAT, HEAD_ON)
    assert outcome.verdict == "COUNTEREXAMPLE" and "both in cell 0" in outcome.detail


def test_seeded_broken_shortest_path_table_is_caught(monkeypatch):
    from aamverify.strategic import shortest

    monkeypatch.setattr(shortest.ShortestPathTable, "find",
                        lambda self, s: Plan(((7, 1, 0, 4, 13), (13, 4, 0, 1, 7))))
    assert plan_scenario(LAT, HEAD_ON).verdict == "COUNTEREXAMPLE"


def test_seeded_longer_lower_bound_plan_is_not_proved_optimal(monkeypatch):
    from aamverify.strategic import shortest

    longer = Plan(((7, 8, 1, 0, 4, 13), DETOUR))  # valid, but not at the lower bound
    monkeypatch.setattr(shortest.ShortestPathTable, "find", lambda self, s: longer)
    outcome = plan_scenario(LAT, HEAD_ON)
    assert outcome.verdict == "COUNTEREXAMPLE" and "not the bound" in outcome.detail


def test_solver_limits_are_unknown_never_proved(monkeypatch):
    monkeypatch.setattr(prove_mod, "solve_cpsat", lambda *a, **k: ("UNKNOWN", None))
    assert plan_scenario(LAT, HEAD_ON).verdict == "UNKNOWN"
    monkeypatch.undo()
    monkeypatch.setattr(prove_mod, "z3_no_plan_within", lambda *a, **k: "unknown")
    assert plan_scenario(LAT, HEAD_ON).verdict == "UNKNOWN"


def test_seeded_broken_symmetry_mapping_is_caught_per_scenario(monkeypatch):
    """Plans mapped without the symmetry fail each member's own check: COUNTEREXAMPLE."""
    monkeypatch.setattr(prove_mod, "map_plan", lambda plan, cell_map: plan)
    rep = 0
    members = [i for i in set(PAPER.orbit(rep)) if i != rep]
    report = prove_set(PAPER, [rep, *members], workers=1)
    assert report.verdict == "COUNTEREXAMPLE"
    assert {r.verdict for r in report.records if r.scenario_id != rep} == {"COUNTEREXAMPLE"}


# --- more differential checks -----------------------------------------------------------------


@st.composite
def mutated_plans(draw):
    """A proven plan of a paper scenario with one random edit (or none)."""
    scenario = PAPER.unrank(draw(st.integers(0, PAPER.count - 1)))
    paths = [list(p) for p in plan_scenario(LAT, scenario).plan.paths]
    i = draw(st.integers(0, len(paths) - 1))
    edit = draw(st.sampled_from(["none", "cell", "drop", "append", "swap-aircraft"]))
    if edit == "cell":
        t = draw(st.integers(0, len(paths[i]) - 1))
        paths[i][t] = draw(st.integers(0, LAT.n_cells - 1))
    elif edit == "drop" and len(paths[i]) > 2:
        del paths[i][draw(st.integers(1, len(paths[i]) - 2))]
    elif edit == "append":
        paths[i].append(draw(st.sampled_from(LAT.neighbours(paths[i][-1]))))
    elif edit == "swap-aircraft":
        j = (i + 1) % len(paths)
        paths[i], paths[j] = paths[j], paths[i]
    return scenario, Plan(tuple(tuple(p) for p in paths))


@SLOW
@given(mutated_plans())
def test_checker_and_z3_agree_on_edited_plans(case):
    scenario, plan = case
    assert (check_plan(LAT, scenario, plan) == []) == (z3_check_plan(LAT, scenario, plan) == [])


@SLOW
@given(st.integers(0, PAPER.count - 1))
def test_pruning_removes_no_better_plan(i):
    scenario = PAPER.unrank(i)
    d = max(LAT.distance(m.origin, m.destination) for m in scenario.missions)
    horizons = (d + 3,) * scenario.n_aircraft
    pruned = solve_cpsat(LAT, scenario, time_expansion(LAT, scenario, horizons))
    full = solve_cpsat(LAT, scenario, time_expansion(LAT, scenario, horizons, prune=False))
    assert pruned[0] == full[0] == "OPTIMAL" and pruned[1].objective == full[1].objective


def test_results_do_not_depend_on_the_number_of_workers():
    ids = list(range(0, PAPER.count, 2999))
    one, two = prove_set(PAPER, ids, workers=1), prove_set(PAPER, ids, workers=2)
    assert one.records == two.records and one.verdict == "PROVED"


def test_other_aircraft_counts_and_radii():
    for radius, n in [(2, 2), (2, 3), (3, 4)]:
        fam = UniformFamily(HexLattice(radius), n)
        ids = sorted({0, fam.count // 2, fam.count - 1})
        report = prove_set(fam, ids, workers=1)
        assert report.verdict == "PROVED" and len(report.records) == len(ids)


# --- seeded faults in the encodings: a dropped rule must be caught by the other engines -------

# Paper scenario whose optimum (17) exceeds the optimum without the no-swap rule (16).
SWAP_MATTERS = 6881


@pytest.mark.parametrize("scenario_id,rule", [(SWAP_MATTERS, "no-swap"), (None, "exclusive")])
def test_cpsat_encoding_missing_a_rule_is_caught(monkeypatch, scenario_id, rule):
    from functools import partial

    scenario = HEAD_ON if scenario_id is None else PAPER.unrank(scenario_id)
    monkeypatch.setattr(prove_mod, "solve_cpsat", partial(solve_cpsat, omit=frozenset({rule})))
    outcome = plan_scenario(LAT, scenario)
    assert outcome.verdict == "COUNTEREXAMPLE" and "checker rejects" in outcome.detail


def test_z3_encoding_missing_no_swap_is_caught(monkeypatch):
    from functools import partial

    scenario = PAPER.unrank(SWAP_MATTERS)
    assert plan_scenario(LAT, scenario).verdict == "PROVED"
    monkeypatch.setattr(prove_mod, "z3_no_plan_within",
                        partial(z3_no_plan_within, omit=frozenset({"no-swap"})))
    outcome = plan_scenario(LAT, scenario)
    assert outcome.verdict == "COUNTEREXAMPLE" and "Z3 finds a plan" in outcome.detail
