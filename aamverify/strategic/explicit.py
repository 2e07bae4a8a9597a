"""Explicit-state semantics of the Strategic model: an exact A* search over joint states.

A third engine beside CP-SAT and Z3, written straight from the rules with no encoding: a state is
every aircraft's cell (−1 once it has left); a step moves each present aircraft not at its
destination to a neighbour, and removes those at their destination. Step cost is the number of
aircraft that fly in it, so the path cost is ``Σ F_i``. The heuristic ``Σ`` remaining hex
distances is consistent, so the first goal popped is optimal. Exponential in the number of
aircraft: meant for differential tests on small scenarios, not for whole sets.
"""

from __future__ import annotations

import heapq
from itertools import product

from aamverify.airspace import HexLattice
from aamverify.scenarios import Scenario
from aamverify.strategic.plan import Plan

__all__ = ["GONE", "optimal_plan"]

GONE = -1


def optimal_plan(lattice: HexLattice, scenario: Scenario,
                 max_expansions: int = 2_000_000) -> Plan | None:
    """An optimal plan, or None if the search exceeds ``max_expansions`` states."""
    dest = scenario.destinations
    start = scenario.origins

    def h(state: tuple[int, ...]) -> int:
        return sum(lattice.distance(c, d) for c, d in zip(state, dest, strict=True) if c != GONE)

    frontier = [(h(start), 0, start)]
    parent: dict[tuple[int, ...], tuple[int, ...] | None] = {start: None}
    best = {start: 0}
    expansions = 0
    while frontier:
        _, cost, state = heapq.heappop(frontier)
        if cost > best[state]:
            continue
        if all(c == GONE for c in state):
            return _plan_from(parent, state, scenario)
        expansions += 1
        if expansions > max_expansions:
            return None
        for nxt in _successors(lattice, state, dest):
            flown = sum(1 for c, d in zip(state, dest, strict=True) if c not in (GONE, d))
            new_cost = cost + flown
            if new_cost < best.get(nxt, 1 << 30):
                best[nxt] = new_cost
                parent[nxt] = state
                heapq.heappush(frontier, (new_cost + h(nxt), new_cost, nxt))
    return None


def _successors(lattice: HexLattice, state: tuple[int, ...], dest: tuple[int, ...]):
    options: list[tuple[int, ...]] = []
    for c, d in zip(state, dest, strict=True):
        if c in (GONE, d):
            options.append((GONE,))
        else:
            options.append(lattice.neighbours(c))
    for nxt in product(*options):
        present = [c for c in nxt if c != GONE]
        if len(set(present)) != len(present):
            continue  # (exclusive)
        if any(nxt[i] == state[j] and nxt[j] == state[i] != GONE and nxt[i] != GONE
               for i in range(len(nxt)) for j in range(i + 1, len(nxt))):
            continue  # (no-swap)
        yield nxt


def _plan_from(parent: dict, goal: tuple[int, ...], scenario: Scenario) -> Plan:
    states = []
    s = goal
    while s is not None:
        states.append(s)
        s = parent[s]
    states.reverse()
    paths = []
    for i in range(scenario.n_aircraft):
        paths.append(tuple(st[i] for st in states if st[i] != GONE))
    return Plan(tuple(paths))
