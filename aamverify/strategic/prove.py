"""Plan every scenario of a set and prove each plan feasible, exclusive and optimal.

Per orbit representative (the lattice's 12 dihedral symmetries map plans onto plans and keep
``Σ F_i``, since the Strategic model has no handedness):

1. a conflict-free choice of shortest paths meets the lower bound ``Σ dist`` — optimal by itself
   (the plain-Python checker and the Z3 encoding must both accept the plan);
2. otherwise CP-SAT minimises over horizons ``d_i + k`` with ``Σ F_i ≤ LB + k`` for
   ``k = 2, 4, 8, 16`` — those horizons hold every plan within the budget, so OPTIMAL there is
   optimal outright — and Z3 must answer UNSAT to "a plan with ``Σ F_i ≤ OPT − 1``" (a query whose
   horizons cover every such plan), and the Z3 encoding must accept the plan itself.

Every scenario's own plan — the representative's plan mapped through the symmetry — is then
re-checked by the plain-Python checker. Verdicts: PROVED, COUNTEREXAMPLE (a plan the checker or
Z3 rejects, or Z3 finding a plan better than CP-SAT's optimum), UNKNOWN (a solver limit).
"""

from __future__ import annotations

import time
from collections import Counter
from collections.abc import Callable, Iterable
from contextlib import closing
from dataclasses import dataclass, replace
from importlib.metadata import version

import numpy as np
import z3

from aamverify.airspace import HexLattice
from aamverify.execution.pool import pool_map
from aamverify.scenarios import Scenario, UniformFamily
from aamverify.strategic.encodings import (
    solve_cpsat,
    time_expansion,
    z3_check_plan,
    z3_no_plan_within,
)
from aamverify.strategic.plan import Plan, check_plan, lower_bound
from aamverify.strategic.shortest import ShortestPathTable
from aamverify.strategic.store import stored_plan
from aamverify.verdict import Verdict

__all__ = [
    "BUDGET_STEPS",
    "COUNTEREXAMPLE",
    "Candidate",
    "ScenarioProof",
    "PROVED",
    "ProofReport",
    "ScenarioRecord",
    "UNKNOWN",
    "candidate_plan",
    "map_plan",
    "plan_representatives",
    "plan_scenario",
    "prove_set",
]

PROVED, COUNTEREXAMPLE, UNKNOWN = Verdict.PROVED, Verdict.COUNTEREXAMPLE, Verdict.UNKNOWN
BUDGET_STEPS = (2, 4, 8, 16)


@dataclass(frozen=True)
class ScenarioProof:
    """How one scenario's plan was obtained and what was established about it."""

    verdict: Verdict
    plan: Plan | None
    lower_bound: int
    method: str  # "lower-bound" or "cpsat+z3"
    detail: str = ""

    @property
    def objective(self) -> int | None:
        return None if self.plan is None else self.plan.objective


@dataclass(frozen=True)
class Candidate:
    """The plan :func:`plan_scenario` examines, before any proof: a conflict-free choice of
    shortest paths, or CP-SAT's answer over the budgets of step 2 (``status`` is CP-SAT's,
    ``"OPTIMAL"`` when it proved its optimum, or ``"SHORTEST"`` for step 1)."""

    plan: Plan | None
    lower_bound: int
    status: str
    budget_step: int | None = None

    @property
    def method(self) -> str:
        return "lower-bound" if self.status == "SHORTEST" else "cpsat+z3"


def candidate_plan(lattice: HexLattice, scenario: Scenario,
                   table: ShortestPathTable | None = None,
                   time_limit_s: float = 30.0) -> Candidate:
    """Steps 1 and 2 without the cross-checks: the plan a campaign flies (``prove strategic``
    proves the same plan optimal with Z3 over the whole set)."""
    table = table or ShortestPathTable(lattice, tuple(scenario.missions))
    lb = lower_bound(lattice, scenario)
    plan = table.find(scenario)
    if plan is not None:
        return Candidate(plan, lb, "SHORTEST")
    dists = [lattice.distance(m.origin, m.destination) for m in scenario.missions]
    for k in BUDGET_STEPS:
        tx = time_expansion(lattice, scenario, tuple(d + k for d in dists))
        status, plan = solve_cpsat(lattice, scenario, tx, budget=lb + k, time_limit_s=time_limit_s)
        if status != "INFEASIBLE":
            return Candidate(plan, lb, status, k)
    return Candidate(None, lb, "INFEASIBLE", BUDGET_STEPS[-1])


def plan_scenario(lattice: HexLattice, scenario: Scenario, table: ShortestPathTable | None = None,
                  time_limit_s: float = 30.0) -> ScenarioProof:
    """Plan one scenario and establish optimality as the module docstring describes."""
    c = candidate_plan(lattice, scenario, table, time_limit_s)
    plan, lb = c.plan, c.lower_bound
    if c.status == "SHORTEST":
        assert plan is not None
        problem = (f"shortest-path plan has objective {plan.objective}, not the bound {lb}"
                   if plan.objective != lb else _rejection(lattice, scenario, plan))
        if problem:
            return ScenarioProof(COUNTEREXAMPLE, plan, lb, "lower-bound", problem)
        return ScenarioProof(PROVED, plan, lb, "lower-bound",
                       "objective equals the lower bound; checker and Z3 accept the plan")
    if c.status == "INFEASIBLE":
        return ScenarioProof(UNKNOWN, None, lb, "cpsat+z3", f"no plan within LB+{BUDGET_STEPS[-1]}")
    if c.status != "OPTIMAL" or plan is None:
        return ScenarioProof(UNKNOWN, plan, lb, "cpsat+z3",
                       f"CP-SAT {c.status} at budget LB+{c.budget_step}")
    return _cross_check(lattice, scenario, plan, lb, time_limit_s)


def _rejection(lattice: HexLattice, scenario: Scenario, plan: Plan) -> str | None:
    """Why the checker or the Z3 encoding rejects a plan, or None when both accept it."""
    bad = check_plan(lattice, scenario, plan)
    if bad:
        return f"checker rejects the plan: {bad[0].detail}"
    broken = z3_check_plan(lattice, scenario, plan)
    return f"Z3 rejects the plan: {broken[0]}" if broken else None


def _cross_check(lattice: HexLattice, scenario: Scenario, plan: Plan, lb: int,
                 time_limit_s: float) -> ScenarioProof:
    def done(verdict: Verdict, detail: str) -> ScenarioProof:
        return ScenarioProof(verdict, plan, lb, "cpsat+z3", detail)

    problem = _rejection(lattice, scenario, plan)
    if problem:
        return done(COUNTEREXAMPLE, problem)
    answer = z3_no_plan_within(lattice, scenario, plan.objective - 1,
                               timeout_ms=int(time_limit_s * 1000))
    if answer == "sat":
        return done(COUNTEREXAMPLE, f"Z3 finds a plan with objective < {plan.objective}")
    if answer != "unsat":
        return done(UNKNOWN, f"Z3 {answer} below objective {plan.objective}")
    return done(PROVED, f"CP-SAT OPTIMAL {plan.objective}; Z3 UNSAT at {plan.objective - 1}")


def map_plan(plan: Plan, cell_map: np.ndarray) -> Plan:
    """Image of a plan under a cell map, aircraft re-sorted into fixed id order (by origin)."""
    cmap = cell_map.tolist()
    paths = sorted((tuple(cmap[c] for c in p) for p in plan.paths), key=lambda p: p[0])
    return Plan(tuple(paths))


@dataclass(frozen=True)
class ScenarioRecord:
    """One covered scenario's result: what the summary and ``--json`` report."""

    scenario_id: int
    representative: int
    verdict: Verdict
    objective: int | None
    lower_bound: int
    method: str
    detail: str
    extra_cells: tuple[int, ...] = ()  # per aircraft: cells flown beyond its hex distance
    paths: tuple[tuple[int, ...], ...] = ()  # the scenario's own plan: cell per slot, V0 first


@dataclass(frozen=True)
class ProofReport:
    """The verdict over a set and what it covers."""

    set_name: str
    records: tuple[ScenarioRecord, ...]
    representatives: int
    solver_representatives: int
    wall_s: float
    workers: int
    symmetry: str = "dihedral group of 12 lattice symmetries"

    @property
    def verdict(self) -> Verdict:
        return Verdict.combine(r.verdict for r in self.records)

    def summary(self) -> dict:
        recs = self.records
        return {
            "set": self.set_name,
            "verdict": self.verdict,
            "property": "feasible + exclusive (cell, edge) + optimal (minimum sum of flight times)",
            "horizon": "unbounded: the solver horizons hold every plan within each budget",
            "engines": _engines(),
            "scenarios": len(recs),
            "verdicts": {str(k): n for k, n in Counter(r.verdict for r in recs).items()},
            "objective_histogram_slots": dict(sorted(Counter(
                r.objective for r in recs if r.objective is not None).items())),
            "excess_over_lower_bound_histogram": dict(sorted(Counter(
                r.objective - r.lower_bound for r in recs if r.objective is not None).items())),
            "optimality": dict(Counter(r.method for r in recs)),
            **_equity(recs),
            "orbit_representatives": self.representatives,
            "representatives_needing_solver": self.solver_representatives,
            "symmetry": self.symmetry,
            "workers": self.workers,
            "wall_time_s": round(self.wall_s, 2),
            "not_proved": [
                {"scenario": r.scenario_id, "verdict": r.verdict, "detail": r.detail}
                for r in recs if r.verdict != PROVED
            ][:20],
        }


def _engines() -> dict:
    """What established the verdicts, with versions, so a run can be reproduced."""


    return {"planner": f"OR-Tools CP-SAT {version('ortools')}",
            "optimality": f"Z3 {z3.get_version_string()} UNSAT below the optimum, or the "
                          "lower bound",
            "plan checks": "plain-Python checker on every scenario; Z3 on every representative"}


def _equity(recs: tuple[ScenarioRecord, ...]) -> dict:
    """The paper's efficiency and equity figures in cells: the mean over scenarios of the mean
    extra cells per aircraft, and of their sample standard deviation across aircraft."""
    extra = np.array([r.extra_cells for r in recs if len(r.extra_cells) > 1], dtype=float)
    if extra.size == 0:
        return {}
    return {"mean_extra_cells_per_aircraft": round(float(extra.mean()), 4),
            "mean_std_extra_cells": round(float(extra.std(axis=1, ddof=1).mean()), 4),
            "max_extra_cells_one_aircraft": int(extra.max())}


# --- parallel driver ---------------------------------------------------------------------------

_WORKER: dict = {}


def _init_worker(family: UniformFamily, time_limit_s: float) -> None:
    lattice = family.lattice
    _WORKER.update(lattice=lattice, family=family, time_limit_s=time_limit_s,
                   table=ShortestPathTable(lattice, family.missions),
                   inverse=np.argsort(lattice.symmetry_table, axis=1))


def _with_store(lattice: HexLattice, family: UniformFamily, rep_id: int,
                outcome: ScenarioProof) -> ScenarioProof:
    """The outcome with the plan store's plan, the one the flights fly, checked against it: a
    stored plan equal to the proved one, or accepted by the checker and Z3 with the proved
    optimum, keeps the verdict; any other is a COUNTEREXAMPLE naming the store."""
    stored = stored_plan(family, rep_id)
    if stored is None or outcome.verdict != PROVED or stored == outcome.plan:
        return outcome
    problem = (f"objective {stored.objective}, not the proved optimum {outcome.objective}"
               if stored.objective != outcome.objective
               else _rejection(lattice, family.unrank(rep_id), stored))
    if problem is None:
        return replace(outcome, plan=stored,
                       detail=outcome.detail + "; the stored plan, another optimum, accepted")
    return replace(outcome, verdict=COUNTEREXAMPLE,
                   detail=f"the plan store's plan (the one flown) fails: {problem}")


def plan_representatives(family: UniformFamily, reps: Iterable[int], workers: int = 1,
                         progress: Callable[[int], None] | None = None
                         ) -> dict[int, Candidate]:
    """The planner's answer (:func:`candidate_plan`) for each orbit representative, planned
    afresh: what the plan store holds (:mod:`aamverify.strategic.store`)."""
    out: dict[int, Candidate] = {}
    with closing(pool_map(_plan_rep, list(reps), workers, _init_worker, (family, 30.0),
                          chunksize=16, ordered=False)) as results:
        for rep, cand in results:
            out[rep] = cand
            if progress is not None:
                progress(1)
    return out


def _plan_rep(rep: int) -> tuple[int, Candidate]:
    family = _WORKER["family"]
    return rep, candidate_plan(family.lattice, family.unrank(rep), _WORKER["table"],
                               _WORKER["time_limit_s"])


def _solve_orbit(job: tuple[int, list[tuple[int, int]]]) -> tuple[list[ScenarioRecord], bool]:
    """Solve a representative, then map and re-check the plan of each covered member."""
    rep_id, members = job
    lattice, family = _WORKER["lattice"], _WORKER["family"]
    outcome = plan_scenario(lattice, family.unrank(rep_id), _WORKER["table"],
                            _WORKER["time_limit_s"])
    outcome = _with_store(lattice, family, rep_id, outcome)
    records = []
    for sid, g in members:
        verdict, detail = outcome.verdict, outcome.detail
        objective = outcome.objective
        extra: tuple[int, ...] = ()
        paths: tuple[tuple[int, ...], ...] = ()
        if outcome.plan is not None:
            plan = map_plan(outcome.plan, _WORKER["inverse"][g])
            scenario = family.unrank(sid)
            bad = check_plan(lattice, scenario, plan)
            if bad:
                verdict, detail = COUNTEREXAMPLE, f"mapped plan fails the checker: {bad[0].detail}"
            objective, paths = plan.objective, plan.paths
            extra = tuple(f - lattice.distance(m.origin, m.destination)
                          for f, m in zip(plan.flight_slots, scenario.missions, strict=True))
        records.append(ScenarioRecord(sid, rep_id, verdict, objective,
                                      outcome.lower_bound, outcome.method, detail, extra, paths))
    return records, outcome.method == "cpsat+z3"


def prove_set(family: UniformFamily, ids: Iterable[int] | None = None, workers: int = 1,
              set_name: str = "strategic_u", progress: Callable[[int], None] | None = None,
              time_limit_s: float = 30.0) -> ProofReport:
    """Plan and prove the scenarios ``ids`` (default: all) of a uniform family."""
    start = time.perf_counter()
    lattice = family.lattice
    sel = np.arange(family.count) if ids is None else np.asarray(sorted(set(ids)), dtype=np.int64)
    reps, gs = family.orbit_table(lattice.symmetry_table, None if ids is None else sel)
    orbits: dict[int, list[tuple[int, int]]] = {}
    for sid, rep, g in zip(sel.tolist(), reps.tolist(), gs.tolist(), strict=True):
        orbits.setdefault(rep, []).append((sid, g))
    jobs = sorted(orbits.items())
    records: list[ScenarioRecord] = []
    solver_reps = 0
    solved = pool_map(_solve_orbit, jobs, workers, _init_worker, (family, time_limit_s),
                      chunksize=8, ordered=False)
    with closing(solved):
        for recs, used_solver in solved:
            records.extend(recs)
            solver_reps += used_solver
            if progress:
                progress(len(recs))
    records.sort(key=lambda r: r.scenario_id)
    return ProofReport(set_name, tuple(records), len(jobs), solver_reps,
                       time.perf_counter() - start, workers)
