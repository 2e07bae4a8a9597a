"""CP-SAT engine: agrees with the explicit engine on small families, finds every mutant's
violation with a witness that replays to it, counts the family exactly, reports UNKNOWN on a
tiny time limit."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from ortools.sat.python import cp_model

from aamverify.airspace import HexLattice
from aamverify.collaborative.bounded import cpsat_engine as ce
from aamverify.collaborative.configs import Configs, build, mission_cells, offsets_table
from aamverify.collaborative.explicit import engine as xe
from aamverify.collaborative.explicit import semantics as sem
from aamverify.collaborative.protocol import load_protocol
from aamverify.scenarios import UniformFamily
from aamverify.verdict import Verdict

MODELS = Path(__file__).resolve().parents[1] / "models"
FAITHFUL = load_protocol(MODELS / "collaborative.toml")
SAFE = load_protocol(MODELS / "collaborative-safe.toml")
MUTANTS = {p.stem: load_protocol(p) for p in sorted((MODELS / "mutants").glob("*.toml"))}
FEW = settings(max_examples=5, deadline=None, suppress_health_check=[HealthCheck.too_slow])


def small(protocol, n: int) -> Configs:
    """The uniform family of ``n`` aircraft on the protocol's lattice, every weak order."""
    fam = UniformFamily(HexLattice(protocol.model.airspace.radius), n)
    offs = offsets_table(protocol, n)
    return Configs("small", fam, mission_cells(fam), None, offs[:, :, None],
                   tuple(map(str, offs)), np.zeros(n, dtype=np.int64),
                   protocol.priority_ranks(n)[None, :], "weak orders", "file")


def restrict(configs: Configs, rows, timing=None) -> Configs:
    rows = np.asarray(rows)
    att = configs.attempts if timing is None else configs.attempts[timing:timing + 1]
    return dataclasses.replace(configs, missions=configs.missions[rows],
                               plans=None if configs.plans is None else configs.plans[rows],
                               attempts=att)


def statuses(protocol, configs):
    return xe.explore(protocol, configs.missions, configs.attempts, configs.is_intruder,
                            configs.ranks, configs.plans).status


def expected(protocol, configs) -> dict[str, Verdict]:
    status = statuses(protocol, configs)
    seen = {sem.PROPERTY_OF[int(k)] for k in np.unique(status) if k != sem.OK}
    return {p: Verdict.COUNTEREXAMPLE if p in seen else Verdict.PROVED for p in ce.PROPERTIES}


def replay(protocol, configs, witness) -> str | None:
    s = witness["configuration"]
    assert s is not None
    assert configs.missions[s].tolist() == witness["missions"]
    status = statuses(protocol, restrict(configs, [s]))[0, witness["timing"],
                                                        witness["priority"]]
    return sem.PROPERTY_OF.get(int(status))


def slice_with_violations(protocol, configs, k: int = 2, clean: int = 1):
    """Rows: ``k`` configurations violating something under the timing row with most
    violations, and ``clean`` that do not; with that one timing row."""
    status = statuses(protocol, configs)[:, :, 0]
    w = int(np.argmax((status != sem.OK).sum(axis=0)))
    bad = np.nonzero(status[:, w] != sem.OK)[0][:k]
    good = np.nonzero(status[:, w] == sem.OK)[0][:clean]
    return restrict(configs, np.sort(np.concatenate([bad, good])), w)


@pytest.mark.parametrize("protocol", [pytest.param(FAITHFUL, marks=pytest.mark.slow), SAFE],
                         ids=["faithful", "safe"])
def test_agrees_with_explicit_on_a_two_aircraft_slice(protocol):
    cfg = small(protocol, 2)
    sl = restrict(cfg, np.arange(0, cfg.count, 211))  # 5 configurations x 3 timings
    res = ce.check(protocol, sl, time_limit_s=120)
    assert res.verdicts == expected(protocol, sl)


@pytest.mark.slow
def test_agrees_with_explicit_on_a_three_aircraft_slice_with_stuck():
    cfg = small(FAITHFUL, 3)
    sl = slice_with_violations(FAITHFUL, cfg)
    res = ce.check(FAITHFUL, sl, time_limit_s=120)
    assert res.verdicts == expected(FAITHFUL, sl)
    assert replay(FAITHFUL, sl, res.witnesses["termination"]) == "termination"


@pytest.mark.slow
@FEW
@given(data=st.data())
def test_per_configuration_answer_matches_the_kernel(data):
    name = data.draw(st.sampled_from(["faithful", "early-release", "edge-off"]))
    protocol = FAITHFUL if name == "faithful" else MUTANTS[name]
    n = data.draw(st.sampled_from([2, 3]))
    cfg = small(protocol, n)
    s = data.draw(st.integers(0, cfg.count - 1))
    w = data.draw(st.integers(0, cfg.attempts.shape[0] - 1))
    want = replay(protocol, cfg, {"configuration": s, "missions": cfg.missions[s].tolist(),
                                  "timing": w, "priority": 0})
    assert ce.first_violation(protocol, cfg, s, w, 0) == want


# found by the explicit engine (collab_u id 13 under weak order 6; collab_rec ids 219-221)
SILENT_IDS = [13, 14]
SILENT_TIMING = 6
NO_WAIT_IDS = [219]

SMALL_MUTANTS = ["early-release", "edge-off", "hover", "leave-lattice", "non-neighbour"]
#: the one seeded fault the not-slow loop keeps (the others take over 15 s each on 2 shared cores)
FAST_MUTANT = "early-release"


@pytest.mark.parametrize("name", [n if n == FAST_MUTANT else pytest.param(n, marks=pytest.mark.slow)
                                  for n in SMALL_MUTANTS])
def test_mutant_found_with_a_replaying_witness(name):
    protocol = MUTANTS[name]
    # within-2 doubles the candidates (12): two aircraft and one violating configuration
    n, k, clean = (2, 1, 0) if name == "non-neighbour" else (3, 1, 1)
    sl = slice_with_violations(protocol, small(protocol, n), k, clean)
    want = expected(protocol, sl)
    res = ce.check(protocol, sl, time_limit_s=120)
    assert res.verdicts == want
    for prop, verdict in res.verdicts.items():
        if verdict == Verdict.COUNTEREXAMPLE:
            assert replay(protocol, sl, res.witnesses[prop]) == prop


@pytest.mark.slow
def test_silent_rescue_found_on_four_aircraft():
    protocol = MUTANTS["silent-rescue"]
    cfg = build(protocol, "collab_u", ids=np.array(SILENT_IDS))
    sl = restrict(cfg, np.arange(cfg.count), SILENT_TIMING)
    want = expected(protocol, sl)
    assert Verdict.COUNTEREXAMPLE in want.values()
    res = ce.check(protocol, sl, time_limit_s=120)
    assert res.verdicts == want
    for prop, verdict in res.verdicts.items():
        if verdict == Verdict.COUNTEREXAMPLE:
            assert replay(protocol, sl, res.witnesses[prop]) == prop


@pytest.mark.slow
def test_intruder_no_wait_found_on_collab_rec():
    protocol = MUTANTS["intruder-no-wait"]
    cfg = build(protocol, "collab_rec", ids=np.array(NO_WAIT_IDS))
    want = expected(protocol, cfg)
    assert Verdict.COUNTEREXAMPLE in want.values()
    res = ce.check(protocol, cfg, time_limit_s=120)
    assert res.verdicts == want
    for prop, verdict in res.verdicts.items():
        if verdict == Verdict.COUNTEREXAMPLE:
            assert replay(protocol, cfg, res.witnesses[prop]) == prop


@pytest.mark.slow
def test_safe_recovery_slice_proved():
    cfg = build(SAFE, "collab_rec", ids=np.arange(3))
    res = ce.check(SAFE, cfg, time_limit_s=120)
    assert res.verdicts == expected(SAFE, cfg)


@pytest.mark.parametrize("n", [2, 3])
def test_family_constraint_counts_the_family(n):
    cfg = small(SAFE, n)
    model, bools = ce.family_model(SAFE, cfg)

    class Count(cp_model.CpSolverSolutionCallback):
        def __init__(self):
            super().__init__()
            self.n = 0

        def on_solution_callback(self):
            self.n += 1

    solver = cp_model.CpSolver()
    solver.parameters.enumerate_all_solutions = True
    solver.parameters.num_workers = 1
    counter = Count()
    assert solver.solve(model, counter) == cp_model.OPTIMAL
    assert counter.n == cfg.family.count == cfg.count


def test_tiny_time_limit_is_unknown():
    res = ce.check(SAFE, small(SAFE, 3), time_limit_s=1e-3)
    assert set(res.verdicts.values()) == {Verdict.UNKNOWN}
    assert all(w is None for w in res.witnesses.values())
