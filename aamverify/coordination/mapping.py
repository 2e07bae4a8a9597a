"""A flight's coordination log mapped onto the abstraction: the check that ties flights to proofs.

A flight of a coordination variant logs, per aircraft, its departure (priority rank and
destination cell), reaching the hold boundary and holding, being cleared into its destination,
arriving, each forced manoeuvre (its resume track inside a DAIDALUS band) and any change of the
priority order. :func:`map_events` replays such a log, in time order, against rules C1, C3, C4
and C6 and returns the abstract phases, ranks and forced manoeuvres left after each event, or
the first event that no run of the abstraction allows. The distance component (C2, C5: at most
one cell closer per round, never beyond ``reach_cells``) needs the flight's positions and is
checked once the flight loops log them (docs/coordination.md, "Mapping flights").
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass

from aamverify.coordination.abstraction import Abstraction
from aamverify.coordination.vocabulary import ARRIVED, CLEARED, EVENTS, UNCLEARED

__all__ = ["Event", "Mapped", "Snapshot", "map_events"]


@dataclass(frozen=True)
class Event:
    """One entry of a flight's coordination log: at ``t`` seconds, aircraft ``aircraft`` did
    ``kind`` (one of the vocabulary's EVENTS); ``depart`` carries ``rank`` and ``dest``,
    ``reorder`` the new ``rank``."""

    t: float
    aircraft: int
    kind: str
    rank: int | None = None
    dest: int | None = None


@dataclass(frozen=True)
class Snapshot:
    """The abstract state after one event: per departed aircraft its phase, rank and forced
    manoeuvres left (aircraft not yet departed are absent)."""

    t: float
    phase: dict[int, int]
    rank: dict[int, int]
    stalls: dict[int, int]


@dataclass(frozen=True)
class Mapped:
    """The log mapped: the snapshots, and the first event no run allows (None: every one)."""

    snapshots: tuple[Snapshot, ...]
    violation: str | None
    at: int | None

    @property
    def ok(self) -> bool:
        return self.violation is None

    @property
    def complete(self) -> bool:
        """Every departed aircraft has arrived (else the log maps to a prefix of a run)."""
        last = self.snapshots[-1] if self.snapshots else None
        return last is not None and all(p == ARRIVED for p in last.phase.values())


def map_events(ab: Abstraction, events: Iterable[Event]) -> Mapped:
    """Map a coordination log (any order; replayed by time, then as given) onto the
    abstraction ``ab``; stop at the first event that breaks a rule."""
    phase: dict[int, int] = {}
    rank: dict[int, int] = {}
    dest: dict[int, int] = {}
    stalls: dict[int, int] = {}
    out: list[Snapshot] = []
    ordered = sorted(enumerate(events), key=lambda ie: (ie[1].t, ie[0]))

    def fail(index: int, rule: str, why: str) -> Mapped:
        return Mapped(tuple(out), f"{rule}: {why}", index)

    def leader() -> int:
        live = [a for a, p in phase.items() if p != ARRIVED]
        return min(live, key=lambda a: rank[a]) if live else -1

    def waits_for(a: int) -> list[int]:
        """The unarrived higher-priority aircraft bound for a's destination (C3)."""
        return [j for j in phase if j != a and dest[j] == dest[a] and phase[j] != ARRIVED
                and rank[j] < rank[a]]

    for index, (_, e) in enumerate(ordered):
        a, what = e.aircraft, f"t = {e.t:g} s V{e.aircraft} {e.kind}"
        if e.kind not in EVENTS:
            return fail(index, "log", f"{what}: unknown event (allowed {', '.join(EVENTS)})")
        if e.kind == "depart":
            if a in phase or e.rank is None or e.dest is None:
                return fail(index, "C1", f"{what}: departs twice or without rank and dest")
            if e.rank in rank.values():
                return fail(index, "C1", f"{what}: rank {e.rank} is already held (the order "
                                         "must be strict)")
            phase[a], rank[a], dest[a], stalls[a] = UNCLEARED, e.rank, e.dest, ab.stalls
        elif a not in phase:
            return fail(index, "log", f"{what}: before its departure")
        elif phase[a] == ARRIVED:
            return fail(index, "C6", f"{what}: after its arrival (destinations are sinks)")
        elif e.kind == "reorder":
            return fail(index, "C1", f"{what}: the priority order changes without an arrival")
        elif e.kind == "hold":
            if phase[a] != UNCLEARED:
                return fail(index, "C3", f"{what}: holds though cleared")
            if ab.sequencing and not ab.admit_occupied and not waits_for(a) and a == leader():
                return fail(index, "C4", f"{what}: the leader holds though nothing is ahead "
                                         "of it")
        elif e.kind == "clear":
            if phase[a] != UNCLEARED:
                return fail(index, "C3", f"{what}: cleared twice")
            ahead = waits_for(a) if ab.sequencing and not ab.admit_occupied else []
            if ahead:
                return fail(index, "C3", f"{what}: cleared while V{ahead[0]} (higher priority, "
                                         "same destination) has not arrived")
            phase[a] = CLEARED
        elif e.kind == "arrive":
            if phase[a] != CLEARED and ab.sequencing:
                return fail(index, "C6", f"{what}: arrives without being cleared")
            phase[a] = ARRIVED
        elif e.kind == "forced" and a == leader() and ab.priority_resolutions:
            if stalls[a] == 0:
                return fail(index, "C4", f"{what}: the leader's forced manoeuvre {ab.stalls + 1}"
                                         f", more than the {ab.stalls} the proof allows")
            stalls[a] -= 1
        out.append(Snapshot(e.t, dict(phase), dict(rank), dict(stalls)))
    return Mapped(tuple(out), None, None)
