"""The discrete abstraction of coordination on top of DAA, as plain executable semantics.

A state is one :class:`Craft` per aircraft: its destination label, priority rank (0 highest),
phase, distance ``k`` in cells to its destination and the forced manoeuvres ``b`` it has left.
:func:`successors` enumerates every state one round can lead to (rules C1–C6 of
``docs/coordination.md``); it is the reference the other engines are checked against, and every
counterexample an engine reports is replayed through :func:`is_step` before it counts.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Iterator, Sequence
from dataclasses import dataclass

from aamverify.coordination.vocabulary import ARRIVED, CLEARED, UNCLEARED
from aamverify.errors import InputError
from aamverify.model import Model

__all__ = ["Abstraction", "Craft", "State", "abstraction_of", "canonical", "excluded",
           "initial_states",
           "is_lasso", "is_run", "is_step", "leader", "rho", "successors"]


@dataclass(frozen=True)
class Craft:
    """One aircraft of an abstract state."""

    dest: int
    rank: int
    phase: int
    k: int
    b: int


State = tuple[Craft, ...]


@dataclass(frozen=True)
class Abstraction:
    """The abstraction's size and rule switches, read from a model's ``[coordination]``."""

    n: int
    reach: int
    hold: int
    stalls: int
    start: tuple[int, int]
    sequencing: bool
    priority_resolutions: bool
    reorder: bool
    admit_occupied: bool
    inside: bool = False

    @property
    def work_max(self) -> int:
        """W: the most work (steps to arrival) an aircraft can have, uncleared at reach."""
        return self.reach + 2

    @property
    def tenure(self) -> int:
        """L: one more than the most a leader's measure phi can be."""
        return self.stalls * (self.work_max + 1) + self.work_max + 1

    @property
    def bound(self) -> int:
        """The stated bound: every aircraft arrives within n * L - 1 rounds."""
        return self.n * self.tenure - 1

    @property
    def claims(self) -> tuple[str, ...]:
        """The properties the variant claims: exclusivity only with sequencing."""
        return ("exclusivity", "arrival") if self.sequencing else ("arrival",)

    @property
    def floor(self) -> int:
        """The nearest an uncleared aircraft may be to its destination (C5): the hold
        boundary, or 0 where the DAA may push it inside (``uncleared = "anywhere"``)."""
        return 0 if self.inside else self.hold

    def lo(self, phase: int) -> int:
        """The nearest an aircraft in ``phase`` may be to its destination (C5)."""
        return self.floor if phase == UNCLEARED else 0

    def to_json(self) -> dict:
        return {"aircraft": self.n, "reach_cells": self.reach, "hold_cells": self.hold,
                "leader_stalls": self.stalls, "start_cells": list(self.start),
                "sequencing": self.sequencing,
                "priority_resolutions": self.priority_resolutions,
                "reorder_on_conflict": self.reorder, "admit_occupied": self.admit_occupied,
                "uncleared_inside": self.inside,
                "bound_rounds": self.bound}


def abstraction_of(model: Model, aircraft: int | None = None, reach: int | None = None,
                   stalls: int | None = None) -> Abstraction:
    """The abstraction of ``model`` (optionally resized); InputError when the mission distances
    do not fit between the hold boundary and ``reach_cells``."""
    c = model.coordination
    n = model.aircraft.count if aircraft is None else aircraft
    if not 1 <= n <= 8:
        raise InputError(f"--aircraft {n}: allowed 1..8 (aircraft of a coordination proof)")
    reach = c.reach_cells if reach is None else reach
    stalls = c.leader_stalls if stalls is None else stalls
    if not 1 <= reach <= 20 or not 0 <= stalls <= 20:
        raise InputError(f"reach {reach}, stalls {stalls}: allowed reach 1..20 and stalls "
                         "0..20")
    hold = math.ceil(c.hold_radius_cells)
    far = 2 * model.airspace.radius
    near = min(model.airspace.min_mission_distance, far)
    where = f"{model.source}: [coordination]"
    if reach < far:
        raise InputError(f"{where} reach_cells = {reach} is out of range: allowed >= 2 * "
                         f"[airspace] radius = {far} (cells; it must cover every mission)")
    if near <= hold:
        raise InputError(f"{where} hold_radius_cells = {c.hold_radius_cells:g} is out of range:"
                         f" allowed < [airspace] min_mission_distance = {near} (cell spacings)")
    return Abstraction(n, reach, hold, stalls, (near, far), c.sequencing != "off",
                       c.resolutions in ("priority", "yield"), c.reorder == "on-conflict",
                       c.admission == "on-reaching", c.uncleared == "anywhere")


def _dest_patterns(n: int) -> Iterator[tuple[int, ...]]:
    """Every partition of the aircraft by destination, as restricted growth strings."""
    def grow(prefix: tuple[int, ...]) -> Iterator[tuple[int, ...]]:
        if len(prefix) == n:
            yield prefix
            return
        for d in range(max(prefix, default=-1) + 2):
            yield from grow((*prefix, d))
    yield from grow(())


def initial_states(ab: Abstraction) -> Iterator[State]:
    """Every start: ranks by id (every order is a relabelling, since every destination
    partition is started), every destination partition, every mission distance, all
    uncleared with every forced manoeuvre left."""
    lo, hi = ab.start
    for dests in _dest_patterns(ab.n):
        for ks in itertools.product(range(lo, hi + 1), repeat=ab.n):
            yield tuple(Craft(d, i, UNCLEARED, k, ab.stalls)
                        for i, (d, k) in enumerate(zip(dests, ks, strict=True)))


def leader(s: State) -> int:
    """C4: the highest-priority unarrived aircraft (-1 when all have arrived)."""
    live = [i for i, a in enumerate(s) if a.phase != ARRIVED]
    return min(live, key=lambda i: s[i].rank) if live else -1


def admitted(ab: Abstraction, s: State, i: int) -> bool:
    """C3: whether aircraft ``i`` may be cleared into its destination."""
    if not ab.sequencing or ab.admit_occupied:
        return True
    a = s[i]
    return not any(j != i and b.dest == a.dest and b.phase != ARRIVED and b.rank < a.rank
                   for j, b in enumerate(s))


def _progress(ab: Abstraction, s: State, i: int) -> Craft:
    """The step that brings aircraft ``i`` closer (C3, C4, C6)."""
    a = s[i]
    if a.phase == UNCLEARED:
        if a.k > ab.hold:
            return Craft(a.dest, a.rank, UNCLEARED, a.k - 1, a.b)
        if admitted(ab, s, i):
            return Craft(a.dest, a.rank, CLEARED, a.k, a.b)
        return a  # holds at the boundary
    if a.k > 0:
        return Craft(a.dest, a.rank, CLEARED, a.k - 1, a.b)
    return Craft(a.dest, a.rank, ARRIVED, 0, a.b)  # C6


def _options(ab: Abstraction, s: State, i: int, lead: int) -> set[Craft]:
    """Every step of aircraft ``i`` in one round (C4, C5)."""
    a = s[i]
    if a.phase == ARRIVED:
        return {a}
    ks = range(max(ab.lo(a.phase), a.k - 1), ab.reach + 1)
    out = {_progress(ab, s, i)}
    if i == lead and ab.priority_resolutions:  # C4: the leader keeps its resume path
        if a.b > 0:
            out |= {Craft(a.dest, a.rank, a.phase, k, a.b - 1) for k in ks}
        return out
    return out | {Craft(a.dest, a.rank, a.phase, k, a.b) for k in ks}  # C5


def successors(ab: Abstraction, s: State) -> Iterator[State]:
    """Every state one round (C2) can lead to from ``s``."""
    lead = leader(s)
    per = [sorted(_options(ab, s, i, lead), key=lambda c: (c.phase, c.k, c.b))
           for i in range(len(s))]
    orders: Sequence[tuple[int, ...]] = ([tuple(a.rank for a in s)] if not ab.reorder
                                         else list(itertools.permutations(range(len(s)))))
    for combo in itertools.product(*per):
        for ranks in orders:  # C1 (the reorder fault: any order after any round)
            yield tuple(Craft(c.dest, r, c.phase, c.k, c.b)
                        for c, r in zip(combo, ranks, strict=True))


def is_step(ab: Abstraction, s: State, t: State) -> bool:
    """Whether ``t`` is one of the states one round can lead to from ``s``."""
    if len(s) != len(t):
        return False
    lead = leader(s)
    ranks = sorted(c.rank for c in t) == list(range(len(t)))
    if not ranks or (not ab.reorder and any(a.rank != c.rank for a, c in zip(s, t,
                                                                            strict=True))):
        return False
    for i, (a, c) in enumerate(zip(s, t, strict=True)):
        if a.dest != c.dest:
            return False
        if Craft(c.dest, a.rank, c.phase, c.k, c.b) not in _options(ab, s, i, lead):
            return False
    return True


def is_run(ab: Abstraction, states: Sequence[State]) -> bool:
    """Whether ``states`` starts at an initial state and every round is a step."""
    if not states or states[0] not in set(initial_states(ab)):
        return False
    return all(is_step(ab, a, b) for a, b in itertools.pairwise(states))


def is_lasso(ab: Abstraction, states: Sequence[State], loop: int) -> bool:
    """Whether ``states`` is a run whose last state steps back to ``states[loop]`` with an
    aircraft unarrived: a run in which that aircraft never arrives."""
    return (is_run(ab, states) and 0 <= loop < len(states)
            and is_step(ab, states[-1], states[loop])
            and any(a.phase != ARRIVED for a in states[-1]))


def excluded(s: State) -> bool:
    """Exclusivity: no two unarrived aircraft bound for one destination both cleared."""
    cleared = [a.dest for a in s if a.phase == CLEARED]
    return len(cleared) == len(set(cleared))


def work(a: Craft) -> int:
    """Steps to arrival if never disturbed: uncleared k + 2, cleared k + 1, arrived 0."""
    return {UNCLEARED: a.k + 2, CLEARED: a.k + 1}.get(a.phase, 0)


def rho(ab: Abstraction, s: State) -> int:
    """The ranking function: unarrived * L + phi(leader), phi = b * (W + 1) + work."""
    lead = leader(s)
    if lead < 0:
        return 0
    a = s[lead]
    unarrived = sum(c.phase != ARRIVED for c in s)
    return unarrived * ab.tenure + a.b * (ab.work_max + 1) + work(a)


def canonical(states: Sequence[State]) -> tuple[State, ...]:
    """A run relabelled as :func:`initial_states` starts them: aircraft in order of their first
    rank, destinations numbered by first occurrence (the proofs' symmetry)."""
    if not states:
        return ()
    order = sorted(range(len(states[0])), key=lambda i: states[0][i].rank)
    names: dict[int, int] = {}
    for i in order:
        names.setdefault(states[0][i].dest, len(names))
    return tuple(tuple(Craft(names[s[i].dest], s[i].rank, s[i].phase, s[i].k, s[i].b)
                       for i in order) for s in states)
