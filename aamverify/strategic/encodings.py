"""The Strategic model as CP-SAT and as Z3, side by side, over one time-expanded graph.

Variable ``x[i, t, c]``: aircraft i is in cell c in slot t (and has not yet left). Both encodings
state the same five rules, labelled alike:

- (start)     ``x[i, 0, origin_i]``;
- (arrive)    exactly one slot t with ``x[i, t, dest_i]``: the arrival slot ``F_i``;
- (one-cell)  in slot t, aircraft i is in exactly one cell if it has not arrived before t, else in
              none — so it leaves once it reaches its destination;
- (move)      ``x[i, t, c]`` with ``c ≠ dest_i`` implies ``x[i, t+1, n]`` for a neighbour n of c —
              together with (one-cell): every slot moves to a neighbour, no waiting in the air;
- (exclusive) at most one aircraft per cell per slot;
- (no-swap)   no two aircraft i, j with i: c→n and j: n→c between slots t and t+1.

Objective ``Σ_i F_i``. The time expansion keeps ``(t, c)`` for aircraft i only when
``dist(origin_i, c) ≤ t`` and ``dist(c, dest_i) ≤ H_i − t`` (graph distances by BFS): a
cell outside that window is on no path that starts at the origin and arrives by ``H_i``, so pruning
it removes no plan.
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass
from itertools import combinations

import networkx as nx
import z3
from ortools.sat.python import cp_model

from aamverify.airspace import HexLattice
from aamverify.scenarios import Scenario
from aamverify.strategic.plan import Plan

__all__ = [
    "TimeExpansion",
    "cpsat_model",
    "solve_cpsat",
    "time_expansion",
    "z3_check_plan",
    "z3_constraints",
    "z3_no_plan_within",
]


@dataclass(frozen=True)
class TimeExpansion:
    """Allowed ``(aircraft, slot, cell)`` triples and the horizons they were pruned to."""

    horizons: tuple[int, ...]
    cells: tuple[tuple[tuple[int, ...], ...], ...]  # cells[i][t]: allowed cells of i in slot t

    def triples(self) -> Iterator[tuple[int, int, int]]:
        """Every kept ``(aircraft, slot, cell)``."""
        for i, per_slot in enumerate(self.cells):
            for t, cs in enumerate(per_slot):
                for c in cs:
                    yield i, t, c


def time_expansion(lattice: HexLattice, scenario: Scenario, horizons: tuple[int, ...],
                   prune: bool = True) -> TimeExpansion:
    """The triples kept for each aircraft up to its horizon ``H_i`` (all cells if not ``prune``)."""
    g = lattice.graph
    cells = []
    for m, h in zip(scenario.missions, horizons, strict=True):
        if not prune:
            cells.append(tuple(tuple(g.nodes) for _ in range(h + 1)))
            continue
        from_o = nx.single_source_shortest_path_length(g, m.origin)
        to_d = nx.single_source_shortest_path_length(g, m.destination)
        cells.append(tuple(
            tuple(c for c in g.nodes if from_o[c] <= t and to_d[c] <= h - t) for t in range(h + 1)
        ))
    return TimeExpansion(tuple(horizons), tuple(cells))


def _edges(lattice: HexLattice) -> list[tuple[int, int]]:
    """Directed edges (c, n) of the lattice."""
    return [(c, n) for c, n in lattice.graph.edges] + [(n, c) for c, n in lattice.graph.edges]


# ----------------------------------------------------------------------------------------------
# CP-SAT
# ----------------------------------------------------------------------------------------------


def cpsat_model(lattice: HexLattice, scenario: Scenario, tx: TimeExpansion,
                budget: int | None = None, omit: frozenset[str] = frozenset()):
    """CP-SAT model minimising ``Σ F_i`` (``≤ budget`` if given); returns ``(model, x)``.

    ``omit`` leaves out ``"exclusive"`` or ``"no-swap"``: seeded faults for the tests that show
    the cross-checks catch a broken encoding. Never set in production.
    """
    model = cp_model.CpModel()
    x = {(i, t, c): model.new_bool_var(f"x_{i}_{t}_{c}") for i, t, c in tx.triples()}
    g = lattice.graph
    arrival_terms: list[cp_model.LinearExprT] = []
    for i, m in enumerate(scenario.missions):
        h = tx.horizons[i]
        d = m.destination
        model.add(x[i, 0, m.origin] == 1)  # (start)
        arrivals = [(t, x[i, t, d]) for t in range(h + 1) if (i, t, d) in x]
        model.add_exactly_one(v for _, v in arrivals)  # (arrive)
        for t in range(h + 1):  # (one-cell)
            here = [x[i, t, c] for c in tx.cells[i][t]]
            before = [v for s, v in arrivals if s < t]
            model.add(sum(here) + sum(before) == 1)
        for t in range(h):  # (move)
            for c in tx.cells[i][t]:
                if c == d:
                    continue
                nxt = [x[i, t + 1, n] for n in g.neighbors(c) if (i, t + 1, n) in x]
                model.add_bool_or(nxt).only_enforce_if(x[i, t, c])
        arrival_terms.extend(t * v for t, v in arrivals)
    horizon = max(tx.horizons)
    for t in range(horizon + 1 if "exclusive" not in omit else 0):  # (exclusive)
        for c in g.nodes:
            vs = [x[i, t, c] for i in range(scenario.n_aircraft) if (i, t, c) in x]
            if len(vs) > 1:
                model.add_at_most_one(vs)
    for i, j in combinations(range(scenario.n_aircraft), 2):  # (no-swap)
        for t in range(horizon if "no-swap" not in omit else 0):
            for c, n in _edges(lattice):
                quad = [(i, t, c), (i, t + 1, n), (j, t, n), (j, t + 1, c)]
                if all(k in x for k in quad):
                    model.add_bool_or([x[k].negated() for k in quad])
    if budget is not None:
        model.add(sum(arrival_terms) <= budget)
    model.minimize(sum(arrival_terms))
    return model, x


def solve_cpsat(lattice: HexLattice, scenario: Scenario, tx: TimeExpansion,
                budget: int | None = None, time_limit_s: float = 30.0, workers: int = 1,
                omit: frozenset[str] = frozenset()) -> tuple[str, Plan | None]:
    """Solve with CP-SAT: ``("OPTIMAL" | "FEASIBLE" | "INFEASIBLE" | "UNKNOWN", plan)``."""
    model, x = cpsat_model(lattice, scenario, tx, budget, omit)
    solver = cp_model.CpSolver()
    solver.parameters.num_workers = workers
    solver.parameters.max_time_in_seconds = time_limit_s
    status = solver.solve(model)
    name = solver.status_name(status)
    if status not in (cp_model.OPTIMAL, cp_model.FEASIBLE):
        return name, None
    paths = []
    for i, m in enumerate(scenario.missions):
        path = []
        for t, cs in enumerate(tx.cells[i]):
            here = [c for c in cs if solver.value(x[i, t, c])]
            if not here:
                break
            path.append(here[0])
            if here[0] == m.destination:
                break
        paths.append(tuple(path))
    return name, Plan(tuple(paths))


# ----------------------------------------------------------------------------------------------
# Z3
# ----------------------------------------------------------------------------------------------


def z3_constraints(lattice: HexLattice, scenario: Scenario, tx: TimeExpansion,
                   omit: frozenset[str] = frozenset()):
    """The same rules as :func:`cpsat_model` as named Z3 formulas.

    Returns ``(x, named, objective)``: ``named`` is a list of ``(label, formula)`` so a failed
    check can say which rule (and which aircraft and slot) broke; ``objective`` is ``Σ F_i``.
    ``omit`` drops the rules whose label starts with one of its words (seeded faults only).
    """
    x = {(i, t, c): z3.Bool(f"x_{i}_{t}_{c}") for i, t, c in tx.triples()}
    g = lattice.graph
    named: list[tuple[str, z3.BoolRef]] = []
    objective_terms: list[z3.ArithRef] = []
    for i, m in enumerate(scenario.missions):
        h = tx.horizons[i]
        d = m.destination
        named.append((f"start V{i}", x[i, 0, m.origin] if (i, 0, m.origin) in x else z3.BoolVal(
            False)))
        arrivals = [(t, x[i, t, d]) for t in range(h + 1) if (i, t, d) in x]
        named.append((f"arrive V{i}", z3.PbEq([(v, 1) for _, v in arrivals], 1)
                      if arrivals else z3.BoolVal(False)))
        for t in range(h + 1):
            here = [(x[i, t, c], 1) for c in tx.cells[i][t]]
            before = [(v, 1) for s, v in arrivals if s < t]
            named.append((f"one-cell V{i} slot {t}", z3.PbEq(here + before, 1)))
        for t in range(h):
            for c in tx.cells[i][t]:
                if c == d:
                    continue
                nxt = [x[i, t + 1, n] for n in g.neighbors(c) if (i, t + 1, n) in x]
                named.append((f"move V{i} slot {t} from {c}",
                              z3.Implies(x[i, t, c], z3.Or(nxt) if nxt else z3.BoolVal(False))))
        objective_terms.extend((v, t) for t, v in arrivals)
    horizon = max(tx.horizons)
    for t in range(horizon + 1):
        for c in g.nodes:
            vs = [x[i, t, c] for i in range(scenario.n_aircraft) if (i, t, c) in x]
            if len(vs) > 1:
                named.append((f"exclusive cell {c} slot {t}", z3.AtMost(*vs, 1)))
    for i, j in combinations(range(scenario.n_aircraft), 2):
        for t in range(horizon):
            for c, n in _edges(lattice):
                quad = [(i, t, c), (i, t + 1, n), (j, t, n), (j, t + 1, c)]
                if all(k in x for k in quad):
                    named.append((f"no-swap V{i} V{j} {c}<->{n} slot {t}",
                                  z3.Not(z3.And([x[k] for k in quad]))))
    named = [(label, f) for label, f in named if label.split()[0] not in omit]
    return x, named, objective_terms


def z3_no_plan_within(lattice: HexLattice, scenario: Scenario, budget: int,
                      timeout_ms: int = 60_000, omit: frozenset[str] = frozenset()) -> str:
    """Ask Z3 for a plan with ``Σ F_i ≤ budget``: ``"unsat"`` proves none exists at all.

    Horizons are ``H_i = budget − Σ_{j≠i} dist_j``: a plan within budget cannot fly aircraft i
    longer, because every other aircraft flies at least its hex distance. So the query covers
    every plan, not only those below an arbitrary horizon.
    """
    dists = [lattice.distance(m.origin, m.destination) for m in scenario.missions]
    horizons = tuple(budget - (sum(dists) - d) for d in dists)
    if any(h < d for h, d in zip(horizons, dists, strict=True)):
        return "unsat"  # the budget is below the lower bound
    tx = time_expansion(lattice, scenario, horizons)
    _, named, objective = z3_constraints(lattice, scenario, tx, omit)
    solver = z3.SolverFor("QF_FD")
    solver.set("timeout", timeout_ms)
    solver.add([f for _, f in named])
    solver.add(z3.PbLe(objective, budget))
    return str(solver.check())


def z3_check_plan(lattice: HexLattice, scenario: Scenario, plan: Plan) -> list[str]:
    """Check a given plan against the Z3 rules; returns the labels of the rules it breaks.

    The plan is pinned as assumptions. A valid plan lies inside the pruned expansion to its own
    arrival slots, so that small query settles it; a plan that does not (or fails there) is
    re-checked over the unpruned expansion with tracked rules, whose unsat core names them.
    """
    n = lattice.n_cells
    if len(plan.paths) != scenario.n_aircraft:
        return [f"plan has {len(plan.paths)} paths for {scenario.n_aircraft} aircraft"]
    off = [f"off-lattice V{i}" for i, p in enumerate(plan.paths)
           if not p or any(not (isinstance(c, int) and 0 <= c < n) for c in p)]
    if off:
        return off
    horizons = tuple(len(p) - 1 for p in plan.paths)
    for prune in (True, False):
        tx = time_expansion(lattice, scenario, horizons, prune=prune)
        x, named, _ = z3_constraints(lattice, scenario, tx)
        on_plan = {(i, t, c) for i, p in enumerate(plan.paths) for t, c in enumerate(p)}
        if prune and not on_plan <= set(x):
            continue
        pins = [x[k] if k in on_plan else z3.Not(x[k]) for k in x]
        solver = z3.Solver()
        if prune:
            solver.add([f for _, f in named])
            if solver.check(*pins) == z3.sat:
                return []
            continue
        labels = {}
        for k, (label, formula) in enumerate(named):
            tag = z3.Bool(f"rule_{k}")
            labels[tag.get_id()] = label
            solver.assert_and_track(formula, tag)
        if solver.check(*pins) == z3.sat:
            return []
        core = solver.unsat_core()
        return sorted(labels[c.get_id()] for c in core if c.get_id() in labels) or ["pinned plan"]
    raise AssertionError("unreachable")
