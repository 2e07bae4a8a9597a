"""Plans and the independent plain-Python plan checker (no solver involved)."""

from __future__ import annotations

from dataclasses import dataclass

from aamverify.airspace import HexLattice
from aamverify.scenarios import Scenario

__all__ = ["Plan", "Violation", "check_plan", "lower_bound"]


@dataclass(frozen=True)
class Plan:
    """One cell path per aircraft: ``paths[i][t]`` is aircraft i's cell in slot t."""

    paths: tuple[tuple[int, ...], ...]

    @property
    def flight_slots(self) -> tuple[int, ...]:
        """Slots each aircraft flies (its arrival slot)."""
        return tuple(len(p) - 1 for p in self.paths)

    @property
    def objective(self) -> int:
        """Sum of flight times in slots."""
        return sum(self.flight_slots)


@dataclass(frozen=True)
class Violation:
    """A broken constraint: its kind, the aircraft and slot involved, and a readable detail."""

    kind: str  # "start", "end", "move", "early-arrival", "off-lattice", "shared-cell", "swap"
    aircraft: tuple[int, ...]
    slot: int
    detail: str


def lower_bound(lattice: HexLattice, scenario: Scenario) -> int:
    """``Σ`` hex distances: no plan can have a smaller objective (each move covers one cell)."""
    return sum(lattice.distance(m.origin, m.destination) for m in scenario.missions)


def check_plan(lattice: HexLattice, scenario: Scenario, plan: Plan) -> list[Violation]:
    """Every violated constraint of the Strategic model; an empty list means the plan is valid.

    Re-derives each rule from the lattice's axial geometry, independent of any solver encoding.
    """
    found: list[Violation] = []
    if len(plan.paths) != scenario.n_aircraft:
        return [Violation("start", (), 0, f"{len(plan.paths)} paths for "
                                         f"{scenario.n_aircraft} aircraft")]
    n = lattice.n_cells
    for i, (path, m) in enumerate(zip(plan.paths, scenario.missions, strict=True)):
        if any(not (isinstance(c, int) and 0 <= c < n) for c in path):
            found.append(Violation("off-lattice", (i,), 0, f"V{i} path leaves the lattice"))
            continue
        if len(path) < 2 or path[0] != m.origin:
            found.append(Violation("start", (i,), 0, f"V{i} must start at its origin {m.origin}"))
        if path[-1] != m.destination:
            found.append(Violation("end", (i,), len(path) - 1,
                                   f"V{i} must end at its destination {m.destination}"))
        for t in range(len(path) - 1):
            if lattice.distance(path[t], path[t + 1]) != 1:
                found.append(Violation("move", (i,), t,
                                       f"V{i} moves {path[t]}->{path[t + 1]}, not neighbours"))
            if path[t] == m.destination:
                found.append(Violation("early-arrival", (i,), t,
                                       f"V{i} is at its destination in slot {t} and flies on"))
    if any(v.kind == "off-lattice" for v in found):
        return found
    for i in range(len(plan.paths)):
        for j in range(i + 1, len(plan.paths)):
            pi, pj = plan.paths[i], plan.paths[j]
            both = min(len(pi), len(pj))
            for t in range(both):
                if pi[t] == pj[t]:
                    found.append(Violation("shared-cell", (i, j), t,
                                           f"V{i} and V{j} both in cell {pi[t]} in slot {t}"))
                if t + 1 < both and pi[t] == pj[t + 1] and pi[t + 1] == pj[t]:
                    found.append(Violation("swap", (i, j), t,
                                           f"V{i} and V{j} swap {pi[t]}<->{pj[t]} after slot {t}"))
    return found
