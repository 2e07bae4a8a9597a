"""Plans that meet the lower bound: a conflict-free choice of one shortest path per aircraft.

When such a choice exists its objective equals ``Σ`` hex distances, which no plan can beat, so the
plan is optimal without a solver call. Shortest paths come from networkx; pairwise compatibility
of timed paths is tabulated once per lattice with numpy and the choice is a small backtracking
search over it.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import networkx as nx
import numpy as np

from aamverify.airspace import HexLattice
from aamverify.scenarios import Mission, Scenario
from aamverify.strategic.plan import Plan

__all__ = ["ShortestPathTable"]


@dataclass(frozen=True)
class ShortestPathTable:
    """All shortest paths of a set of missions and which pairs of them may fly together."""

    lattice: HexLattice
    missions: tuple[Mission, ...]

    @cached_property
    def _tabulated(self) -> tuple[tuple[tuple[int, ...], ...], dict[Mission, np.ndarray]]:
        paths: list[tuple[int, ...]] = []
        index: dict[Mission, np.ndarray] = {}
        for m in self.missions:
            start = len(paths)
            paths.extend(tuple(p) for p in sorted(
                nx.all_shortest_paths(self.lattice.graph, m.origin, m.destination)))
            index[m] = np.arange(start, len(paths))
        return tuple(paths), index

    @property
    def paths(self) -> tuple[tuple[int, ...], ...]:
        """Every shortest path of every mission, grouped by mission."""
        return self._tabulated[0]

    @cached_property
    def compatible(self) -> np.ndarray:
        """``compatible[p, q]``: paths p and q share no cell in a slot and swap no edge."""
        paths = self.paths
        length = max(len(p) for p in paths) + 1
        a = np.full((len(paths), length), -1, dtype=np.int64)
        for k, p in enumerate(paths):
            a[k, : len(p)] = p
        x, y = a[:, None, :], a[None, :, :]
        present = (x >= 0) & (y >= 0)
        shared = ((x == y) & present).any(axis=2)
        swap = (
            (x[..., :-1] == y[..., 1:]) & (x[..., 1:] == y[..., :-1])
            & present[..., :-1] & present[..., 1:]
        ).any(axis=2)
        return ~(shared | swap)

    def candidates(self, mission: Mission) -> np.ndarray:
        """Indices into :attr:`paths` of the mission's shortest paths."""
        return self._tabulated[1][mission]

    def find(self, scenario: Scenario) -> Plan | None:
        """A lower-bound plan for the scenario, or None when every choice conflicts."""
        ok = self.compatible
        cands = [self.candidates(m) for m in scenario.missions]
        chosen: list[int] = []

        def extend(i: int, allowed: list[np.ndarray]) -> bool:
            if i == len(cands):
                return True
            for p in allowed[0]:
                rest = [c[ok[p, c]] for c in allowed[1:]]
                if all(len(c) for c in rest):
                    chosen.append(int(p))
                    if extend(i + 1, rest):
                        return True
                    chosen.pop()
            return False

        if not extend(0, cands):
            return None
        return Plan(tuple(self.paths[p] for p in chosen))
