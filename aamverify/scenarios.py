"""Scenario families: missions, the paper's fixed-id-order sets, rank/unrank, rotation symmetry.

A *mission* is an origin and a destination, both outer cells, at hex distance ≥ ``min_distance``
(4 in the paper: at least three intermediate cells). A *uniform* scenario is a set of ``n``
missions with distinct origins, assigned to V0…V(n−1) in increasing origin id (the paper's fixed
id order); scenario ids enumerate these sets in lexicographic order of their sorted mission
indices, and rank/unrank in ``O(outer cells)`` without materialising the family.

A *recovery* scenario (``daa_rec*``, ``collab_rec``) is 3 regular aircraft (V0…V2, a uniform
3-scenario) plus an intruder V3 whose origin differs from theirs. The paper reports 373,680 of them
without its rule; two rules are offered (see :class:`RecoveryFamily`).
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass
from functools import cached_property

import numpy as np

from aamverify.airspace import HexLattice
from aamverify.errors import InputError
from aamverify.model import Model

__all__ = [
    "Mission",
    "PAPER_RECOVERY_COUNT",
    "PAPER_UNIFORM_COUNT",
    "RECOVERY_RULES",
    "RecoveryFamily",
    "Scenario",
    "UniformFamily",
    "family_for",
    "family_of",
    "lattice_of",
    "missions",
    "rotate_mission",
]

PAPER_UNIFORM_COUNT = 122_415
PAPER_RECOVERY_COUNT = 373_680
RECOVERY_RULES = ("opposite", "any-other-origin")


@dataclass(frozen=True, order=True)
class Mission:
    """One aircraft's task: fly from the ``origin`` cell to the ``destination`` cell."""

    origin: int
    destination: int


@dataclass(frozen=True)
class Scenario:
    """Missions in aircraft-id order (V0 first); with ``intruder`` the last aircraft is one."""

    missions: tuple[Mission, ...]
    intruder: bool = False

    @property
    def n_aircraft(self) -> int:
        return len(self.missions)

    @property
    def origins(self) -> tuple[int, ...]:
        return tuple(m.origin for m in self.missions)

    @property
    def destinations(self) -> tuple[int, ...]:
        return tuple(m.destination for m in self.missions)

    def to_json(self) -> dict:
        """Plain-data form for ``--json`` output and exported traces."""
        return {
            "aircraft": [
                {"id": f"V{i}", "origin": m.origin, "destination": m.destination,
                 "role": "intruder" if self.intruder and i == self.n_aircraft - 1 else "regular"}
                for i, m in enumerate(self.missions)
            ],
        }


def missions(lattice: HexLattice, min_distance: int = 4) -> tuple[Mission, ...]:
    """All missions of the lattice, sorted by (origin, destination)."""
    outer = lattice.outer_cells
    return tuple(
        Mission(o, d) for o in outer for d in outer if lattice.distance(o, d) >= min_distance
    )


def rotate_mission(lattice: HexLattice, mission: Mission, steps: int) -> Mission:
    """A mission rotated ``steps`` × 60° clockwise."""
    rot = lattice.rotate
    return Mission(rot(mission.origin, steps), rot(mission.destination, steps))


def _fixed_order(missions: list[Mission]) -> tuple[tuple[Mission, ...], tuple[int, ...]]:
    """Missions sorted into fixed id order (by origin) and ``perm[i]`` = the new id of the i-th."""
    order = sorted(range(len(missions)), key=lambda i: missions[i].origin)
    perm = [0] * len(order)
    for new, old in enumerate(order):
        perm[old] = new
    return tuple(missions[i] for i in order), tuple(perm)


class _Symmetric:
    """Id checks and rotation orbits shared by every family (each defines count, rank, unrank,
    rotate)."""

    @property
    def count(self) -> int:
        raise NotImplementedError

    def unrank(self, scenario_id: int) -> Scenario:
        raise NotImplementedError

    def rank(self, scenario: Scenario) -> int:
        raise NotImplementedError

    def rotate(self, scenario: Scenario, steps: int) -> tuple[Scenario, tuple[int, ...]]:
        raise NotImplementedError

    def check_id(self, scenario_id: int) -> int:
        """Return the id if it is in the family, else raise InputError naming the range."""
        if isinstance(scenario_id, bool) or not isinstance(scenario_id, int) or not (
            0 <= scenario_id < self.count
        ):
            raise InputError(
                f"scenario id {scenario_id!r} is not in the family: allowed 0..{self.count - 1}"
            )
        return scenario_id

    def orbit(self, scenario_id: int) -> tuple[int, ...]:
        """Ids of the scenario's rotations by 0°, 60°, …, 300° (with repeats for symmetric ones)."""
        s = self.unrank(scenario_id)
        return tuple(self.rank(self.rotate(s, k)[0]) for k in range(6))

    def canonical(self, scenario_id: int) -> int:
        """The orbit's representative: its smallest id."""
        return min(self.orbit(scenario_id))

    def rotation_between(self, from_id: int, to_id: int) -> int | None:
        """Smallest ``k`` such that rotating ``from_id`` by ``k`` × 60° gives ``to_id``, or None."""
        orbit = self.orbit(from_id)
        self.check_id(to_id)
        return orbit.index(to_id) if to_id in orbit else None


@dataclass(frozen=True)
class UniformFamily(_Symmetric):
    """The ``*_u`` family: ``n_aircraft`` missions with distinct origins in fixed id order."""

    lattice: HexLattice
    n_aircraft: int = 4
    min_distance: int = 4

    def __post_init__(self) -> None:
        n_outer = len(self.lattice.outer_cells)
        if not 1 <= self.n_aircraft <= min(8, n_outer):
            raise InputError(
                f"aircraft count {self.n_aircraft}: allowed 1..{min(8, n_outer)} for radius "
                f"{self.lattice.radius}"
            )
        if not 1 <= self.min_distance <= 2 * self.lattice.radius:
            raise InputError(
                f"min mission distance {self.min_distance}: allowed 1..{2 * self.lattice.radius}"
            )

    @cached_property
    def missions(self) -> tuple[Mission, ...]:
        return missions(self.lattice, self.min_distance)

    @cached_property
    def _mission_index(self) -> dict[Mission, int]:
        """Position of each mission in :attr:`missions`."""
        return {m: k for k, m in enumerate(self.missions)}

    @cached_property
    def _by_origin(self) -> tuple[tuple[int, tuple[Mission, ...]], ...]:
        """(origin, its missions) for every outer cell with at least one mission, in id order."""
        groups: dict[int, list[Mission]] = {}
        for m in self.missions:
            groups.setdefault(m.origin, []).append(m)
        return tuple((o, tuple(ms)) for o, ms in sorted(groups.items()))

    @cached_property
    def _origin_pos(self) -> dict[int, int]:
        return {o: p for p, (o, _) in enumerate(self._by_origin)}

    @cached_property
    def _ways(self) -> tuple[tuple[int, ...], ...]:
        """``_ways[k][p]``: sets of ``k`` missions with distinct origins among origins ``p…``."""
        groups = self._by_origin
        n = len(groups)
        ways = [[0] * (n + 1) for _ in range(self.n_aircraft + 1)]
        for p in range(n + 1):
            ways[0][p] = 1
        for k in range(1, self.n_aircraft + 1):
            for p in range(n - 1, -1, -1):
                ways[k][p] = ways[k][p + 1] + len(groups[p][1]) * ways[k - 1][p + 1]
        return tuple(tuple(row) for row in ways)

    @property
    def count(self) -> int:
        """Number of scenarios (122,415 for the paper's R = 2, 4 aircraft)."""
        return self._ways[self.n_aircraft][0]

    def unrank(self, scenario_id: int) -> Scenario:
        """The scenario with this id."""
        rest = self.check_id(scenario_id)
        groups, ways = self._by_origin, self._ways
        chosen: list[Mission] = []
        k, p = self.n_aircraft, 0
        while k > 0:
            ms = groups[p][1]
            block = ways[k - 1][p + 1]
            if rest < len(ms) * block:
                chosen.append(ms[rest // block])
                rest %= block
                k -= 1
            else:
                rest -= len(ms) * block
            p += 1
        return Scenario(tuple(chosen))

    def rank(self, scenario: Scenario) -> int:
        """The id of a scenario; InputError when it is not in the family."""
        ms = scenario.missions
        if len(ms) != self.n_aircraft or any(m not in self._mission_index for m in ms):
            raise InputError(
                f"scenario {scenario.missions} is not in the family: allowed {self.n_aircraft} "
                f"missions between outer cells at hex distance >= {self.min_distance}"
            )
        if any(a.origin >= b.origin for a, b in zip(ms, ms[1:], strict=False)):
            raise InputError(
                "scenario origins must be distinct and in increasing id order (V0 lowest)"
            )
        return int(self.rank_array(np.array([self._mission_index[m] for m in ms]))[()])

    def __iter__(self) -> Iterator[Scenario]:
        """All scenarios in id order (lexicographic in (o0, d0, o1, d1, …))."""
        groups = self._by_origin

        def extend(prefix: tuple[Mission, ...], p: int, k: int) -> Iterator[Scenario]:
            if k == 0:
                yield Scenario(prefix)
                return
            for q in range(p, len(groups) - k + 1):
                for m in groups[q][1]:
                    yield from extend((*prefix, m), q + 1, k - 1)

        yield from extend((), 0, self.n_aircraft)

    def mission_array(self, ids: np.ndarray | None = None) -> np.ndarray:
        """``(k, n_aircraft)`` mission indices (into :attr:`missions`) of the scenarios ``ids``
        (default: all, by iteration; a selection is unranked, so nothing else is materialised)."""
        index = self._mission_index
        rows = self if ids is None else (self.unrank(int(i)) for i in ids)
        out = np.array([[index[m] for m in s.missions] for s in rows], dtype=np.int64)
        return out.reshape(-1, self.n_aircraft)

    @cached_property
    def _rank_tables(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Per mission its origin's position and its place among that origin's missions; per
        remaining count k the scenarios skipped by passing over origins, and the completions."""
        groups, pos = self._by_origin, self._origin_pos
        opos = np.array([pos[m.origin] for m in self.missions], dtype=np.int64)
        gpos = np.array([groups[pos[m.origin]][1].index(m) for m in self.missions],
                        dtype=np.int64)
        sizes = np.array([len(ms) for _, ms in groups], dtype=np.int64)
        ways = np.array(self._ways, dtype=np.int64)
        skipped = np.zeros((self.n_aircraft + 1, len(groups) + 1), dtype=np.int64)
        for k in range(1, self.n_aircraft + 1):
            skipped[k, 1:] = np.cumsum(sizes * ways[k - 1, 1:])
        return opos, gpos, skipped, ways

    def rank_array(self, rows: np.ndarray) -> np.ndarray:
        """Ranks of ``(..., n_aircraft)`` mission indices in fixed id order (no validation;
        :meth:`rank` validates and calls this)."""
        opos, gpos, skipped, ways = self._rank_tables
        rank = np.zeros(rows.shape[:-1], dtype=np.int64)
        start = np.zeros(rows.shape[:-1], dtype=np.int64)
        for col in range(self.n_aircraft):
            k = self.n_aircraft - col
            target = opos[rows[..., col]]
            rank += skipped[k, target] - skipped[k, start]
            rank += gpos[rows[..., col]] * ways[k - 1, target + 1]
            start = target + 1
        return rank

    def orbit_table(self, cell_maps: np.ndarray,
                    ids: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
        """Canonical representative of each scenario under a group of lattice symmetries.

        ``cell_maps`` is ``(G, n_cells)`` (e.g. :attr:`HexLattice.symmetry_table`, row 0 the
        identity). Returns ``(rep, g)`` for the scenarios ``ids`` (default all): ``rep[k]`` is
        the smallest id in the orbit and ``g[k]`` the row that maps scenario ``ids[k]`` onto it.
        """
        sel = self.mission_array(ids)
        m_index = self._mission_index
        images = np.array([[m_index[Mission(int(cmap[m.origin]), int(cmap[m.destination]))]
                            for m in self.missions] for cmap in cell_maps], dtype=np.int64)
        mapped = np.sort(images[:, sel], axis=2)  # (G, k, n); sorted index = fixed id order
        ranks = self.rank_array(mapped)
        g = np.argmin(ranks, axis=0)
        return ranks[g, np.arange(len(sel))], g

    def rotate(self, scenario: Scenario, steps: int) -> tuple[Scenario, tuple[int, ...]]:
        """Rotate ``steps`` × 60° clockwise and restore the fixed id order.

        Returns the rotated scenario and ``perm`` with ``perm[i]`` = the new id of aircraft i.
        """
        rotated, perm = _fixed_order([rotate_mission(self.lattice, m, steps)
                                      for m in scenario.missions])
        return Scenario(rotated, scenario.intruder), perm


@dataclass(frozen=True)
class RecoveryFamily(_Symmetric):
    """Recovery sets: 3 regular aircraft V0…V2 (a uniform 3-scenario) plus an intruder V3.

    Rules for the intruder's mission (its origin always differs from the regular origins):

    - ``"opposite"`` (default): the intruder starts at any other outer cell and flies to the
      outer cell diametrically opposite it or one of that cell's two ring neighbours — a mission
      across the airspace. For R = 2 that is 9 × 3 = 27 missions per regular triple, so
      13,840 × 27 = **373,680**, the paper's figure. Ids: ``triple_id · 27 + k``.
    - ``"any-other-origin"``: any mission whose origin differs from the regulars'. Equivalently a
      uniform 4-scenario with one of its aircraft designated intruder: 122,415 × 4 = 489,660.
      Ids: ``uniform4_id · 4 + slot`` (slot = which of the four missions is the intruder).
    """

    lattice: HexLattice
    rule: str = "opposite"
    n_regular: int = 3
    min_distance: int = 4

    def __post_init__(self) -> None:
        if self.rule not in RECOVERY_RULES:
            raise InputError(
                f"recovery rule {self.rule!r}: allowed {', '.join(map(repr, RECOVERY_RULES))}"
            )

    @cached_property
    def regular(self) -> UniformFamily:
        n = self.n_regular + (1 if self.rule == "any-other-origin" else 0)
        return UniformFamily(self.lattice, n, self.min_distance)

    @property
    def n_aircraft(self) -> int:
        return self.n_regular + 1

    def _facing(self, origin: int) -> tuple[int, ...]:
        """Destinations an ``opposite`` intruder may have from ``origin``, in id order."""
        lat = self.lattice
        ring, index = lat.ring_index(origin)
        antipode = (index + 3 * ring) % (6 * ring)
        cells = {lat.cell_id(ring, (antipode + d) % (6 * ring)) for d in (-1, 0, 1)}
        return tuple(sorted(c for c in cells if lat.distance(origin, c) >= self.min_distance))

    @cached_property
    def _per_triple(self) -> int:
        outer = self.lattice.outer_cells
        counts = {len(self._facing(o)) for o in outer}
        assert len(counts) == 1, "facing destinations differ in number across origins"
        return (len(outer) - self.n_regular) * counts.pop()

    @property
    def count(self) -> int:
        if self.rule == "opposite":
            return self.regular.count * self._per_triple
        return self.regular.count * self.regular.n_aircraft

    def unrank(self, scenario_id: int) -> Scenario:
        self.check_id(scenario_id)
        if self.rule == "any-other-origin":
            base, slot = divmod(scenario_id, self.regular.n_aircraft)
            ms = list(self.regular.unrank(base).missions)
            intruder = ms.pop(slot)
            return Scenario((*ms, intruder), intruder=True)
        base, k = divmod(scenario_id, self._per_triple)
        regular = self.regular.unrank(base)
        n_dest = self._per_triple // (len(self.lattice.outer_cells) - self.n_regular)
        free = [o for o in self.lattice.outer_cells if o not in regular.origins]
        origin = free[k // n_dest]
        intruder = Mission(origin, self._facing(origin)[k % n_dest])
        return Scenario((*regular.missions, intruder), intruder=True)

    def rank(self, scenario: Scenario) -> int:
        if not scenario.intruder or scenario.n_aircraft != self.n_aircraft:
            raise InputError(
                f"scenario is not in the recovery family: allowed {self.n_regular} regular "
                "aircraft and an intruder"
            )
        *regs, intruder = scenario.missions
        if self.rule == "any-other-origin":
            full = sorted([*regs, intruder], key=lambda m: m.origin)
            base = self.regular.rank(Scenario(tuple(full)))
            return base * self.regular.n_aircraft + full.index(intruder)
        regular = Scenario(tuple(regs))
        base = self.regular.rank(regular)
        free = [o for o in self.lattice.outer_cells if o not in regular.origins]
        facing = self._facing(intruder.origin)
        if intruder.origin not in free or intruder.destination not in facing:
            raise InputError(
                f"intruder mission {intruder} breaks the 'opposite' rule: allowed an origin "
                "other than the regulars' and a destination opposite it"
            )
        return base * self._per_triple + free.index(intruder.origin) * len(facing) + facing.index(
            intruder.destination
        )

    def __iter__(self) -> Iterator[Scenario]:
        for i in range(self.count):
            yield self.unrank(i)

    def rotate(self, scenario: Scenario, steps: int) -> tuple[Scenario, tuple[int, ...]]:
        """Rotate; regulars re-sorted into fixed id order, the intruder stays last."""
        *regs, intruder = [rotate_mission(self.lattice, m, steps) for m in scenario.missions]
        regular, perm = _fixed_order(regs)
        return Scenario((*regular, intruder), intruder=True), (*perm, len(regs))


Family = UniformFamily | RecoveryFamily


def family_for(lattice: HexLattice, kind: str, n_aircraft: int = 4, min_distance: int = 4,
               rule: str = "opposite") -> Family:
    """The family of a scenario set: ``kind`` is ``"uniform"`` or ``"recovery"``."""
    if kind == "uniform":
        return UniformFamily(lattice, n_aircraft, min_distance)
    if kind == "recovery":
        return RecoveryFamily(lattice, rule, n_aircraft - 1, min_distance)
    raise InputError(f"scenario family {kind!r}: allowed 'uniform', 'recovery'")


def lattice_of(model: Model) -> HexLattice:
    """The lattice a model file describes."""
    a = model.airspace
    return HexLattice(a.radius, a.cell_spacing_m, a.excursion_factor)


def family_of(model: Model, set_name: str, n_aircraft: int | None = None) -> Family:
    """The scenario family of one of a model file's sets (``n_aircraft`` overrides its count)."""
    spec = model.set(set_name)
    n = model.aircraft.count if n_aircraft is None else n_aircraft
    if spec.family == "recovery" and n < 2:
        raise InputError(f"aircraft count {n} for recovery set {set_name!r}: allowed >= 2 "
                         "(regular aircraft and an intruder)")
    return family_for(lattice_of(model), spec.family, n,
                      model.airspace.min_mission_distance, model.intruder.rule)
