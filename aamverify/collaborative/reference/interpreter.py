"""A reference interpreter of the Collaborative protocol, in plain Python.

Written from ``docs/protocols/collaborative.md`` alone — R1–R9 and "One event (the step)" — as
a second, independent semantics beside the numba kernel: it shares the lattice
(:mod:`aamverify.airspace`) and the protocol loader with the kernel and nothing else. Where the
document left a choice open, the comparison with the kernel found it; the document now states
each ("Precisions that the reference interpreter needed") and this module follows it. It is
slow (a fraction of a millisecond per play) and meant to be read against the document: each
rule is one short function, labelled as the document labels it.

A play's result is its event list — ``(tick, aircraft, kind, cell, other)`` with the trace
vocabulary of the document's "Events" section (``other`` is the cell left for ``enter``, the
other aircraft for ``pre-empted`` and the clashes, else -1) — and its outcome, ``"ok"`` or the
kind of the first violation.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cache

from aamverify.airspace import HexLattice
from aamverify.collaborative.protocol import Protocol
from aamverify.collaborative.vocabulary import ARRIVED, EVENTS, FLYING, VIOLATIONS, WAITING

__all__ = ["EVENTS", "VIOLATIONS", "Outcome", "Rules", "Setup", "play", "rules_of"]

NONE = -1

Event = tuple[int, int, str, int, int]


@dataclass(frozen=True)
class Rules:
    """What the interpreter reads of a protocol file: the ``[protocol]`` keys and the tick
    view of time (``q`` ticks per cell time, horizon ``h`` in ticks, early release ``e``)."""

    q: int
    h: int
    e: int
    radius: int
    preemption: bool
    notify: bool
    edges: bool
    within2: bool
    leave: bool
    hover: bool
    waits: bool
    rescue: bool
    guard: str = "off"  # R10: "off", "leader" or "higher"
    push: bool = False  # R11


def rules_of(protocol: Protocol) -> Rules:
    """The interpreter's view of a loaded protocol file."""
    r, t = protocol.rules, protocol.ticks
    return Rules(q=t.q, h=t.h, e=t.e, radius=protocol.model.airspace.radius,
                 preemption=r.preemption, notify=r.notify_preempted, edges=r.edge_reservations,
                 within2=r.candidates == "within-2", leave=r.may_leave_lattice,
                 hover=r.may_hover, waits=r.intruder_waits, rescue=r.rescue,
                 guard=r.leader_guard, push=r.leader_push)


@dataclass(frozen=True)
class Setup:
    """One play: missions, each aircraft's entry-attempt ticks (one for a regular, the retry
    schedule for the intruder), priority ranks (0 = highest), roles and strategic plans."""

    origin: tuple[int, ...]
    dest: tuple[int, ...]
    attempts: tuple[tuple[int, ...], ...]
    rank: tuple[int, ...]
    intruder: tuple[bool, ...]
    plan: tuple[tuple[int, ...], ...]  # () for an aircraft without a plan


@dataclass(frozen=True)
class Outcome:
    """The events of a play and how it ended (``"ok"`` or the first violation's kind)."""

    events: tuple[Event, ...]
    status: str


@dataclass(frozen=True)
class _Geometry:
    """The lattice seen by the interpreter: the airspace (``radius`` rings) inside a larger
    lattice so that cells beyond the edge have ids too (ring numbering continues)."""

    inside: tuple[bool, ...]
    distance: tuple[tuple[int, ...], ...]
    bearing: tuple[tuple[float, ...], ...]
    candidates: tuple[tuple[int, ...], ...]


@cache
def _geometry(radius: int, within2: bool, leave: bool, hover: bool) -> _Geometry:
    big = HexLattice(radius + 2)
    n = big.n_cells
    dist = big.distance_table
    xy = big.centroids
    inside = tuple(int(dist[0, c]) <= radius for c in range(n))
    reach = 2 if within2 else 1
    bearing = tuple(tuple(math.degrees(math.atan2(xy[b, 0] - xy[a, 0], xy[b, 1] - xy[a, 1]))
                          % 360.0 for b in range(n)) for a in range(n))
    cands = []
    for c in range(n):
        near = [x for x in range(n) if 1 <= dist[c, x] <= reach and (leave or inside[x])]
        if hover:
            near.append(c)
        cands.append(tuple(near))
    return _Geometry(inside, tuple(tuple(int(d) for d in row) for row in dist), bearing,
                     tuple(cands))


@dataclass
class _Aircraft:
    """Mutable state of one aircraft during a play (local to :func:`play`)."""

    phase: int = WAITING
    cur: int = NONE
    prev: int = NONE
    t: int = 0
    pend: int = NONE
    heading: float = 0.0
    attempt: int = 0  # index of the next entry attempt while waiting
    step: int = 0  # moves made since appearing (the index of cur in a plan)
    on_plan: bool = False  # R8: a regular that has only ever reserved its planned cells


class _Stop(Exception):
    """The play stops at a violation (already recorded)."""


def _overlap(a0: int, a1: int, b0: int, b1: int) -> bool:
    return a0 < b1 and b0 < a1


def play(rules: Rules, setup: Setup) -> Outcome:
    """Play one configuration to the end or to its first violation."""
    geo = _geometry(rules.radius, rules.within2, rules.leave, rules.hover)
    n = len(setup.origin)
    ac = [_Aircraft() for _ in range(n)]
    events: list[Event] = []
    q, e = rules.q, rules.e
    # R9: every aircraft arrives within H of its first entry attempt.
    deadline = [setup.attempts[i][0] + rules.h for i in range(n)]

    def log(tick: int, i: int, kind: str, cell: int, other: int = NONE) -> None:
        events.append((tick, i, kind, cell, other))

    def violation(tick: int, i: int, kind: str, cell: int, other: int = NONE) -> None:
        log(tick, i, kind, cell, other)
        raise _Stop(kind)

    def holds(j: int) -> list[tuple[int, int, int, bool]]:
        """The holds of ``j`` (R1, R3, R7) with E: (cell, start, end, is_pend)."""
        a = ac[j]
        if a.phase == WAITING:
            if setup.intruder[j]:
                return []  # R3: the intruder holds nothing until it has entered
            start = setup.attempts[j][a.attempt]
            return [(setup.origin[j], start, start + q - e, False)]
        out = [(a.cur, a.t, a.t + q - e, False)]
        if a.phase == FLYING and a.pend != NONE:
            out.append((a.pend, a.t + q, a.t + 2 * q - e, True))
        return out

    def monitor(tau: int, i: int, x: int, c: int) -> None:
        """Step 3: the checks on ``i`` entering ``x`` from ``c`` (-1: from outside)."""
        if c != NONE and geo.distance[c][x] != 1:
            violation(tau, i, "illegal-move", x, c)
        if not geo.inside[x]:
            violation(tau, i, "left-lattice", x, c)
        for j in range(n):
            a = ac[j]
            if j != i and a.phase != WAITING and a.cur == x and tau < a.t + q:
                violation(tau, i, "cell-clash", x, j)
        if c != NONE:
            for j in range(n):
                a = ac[j]
                if j != i and a.phase != WAITING and a.t == tau and a.cur == c and a.prev == x:
                    violation(tau, i, "edge-clash", x, j)

    def planned(i: int) -> int:
        """R8: a regular's planned next cell while it has kept to its plan, else -1."""
        path, k = setup.plan[i], ac[i].step + 1
        return path[k] if ac[i].on_plan and k < len(path) else NONE

    def r4_key(i: int, x: int) -> tuple[int, int, float, int, int]:
        """R4's order: the planned cell, then distance, turn, clockwise first."""
        a = ac[i]
        plan_first = 0 if x == planned(i) else 1
        if plan_first == 0:
            return (0, 0, 0.0, 0, x)
        if x == a.cur:  # a hover has no direction: after every move as close
            return (1, geo.distance[x][setup.dest[i]], 360.0, 0, x)
        turn = (geo.bearing[a.cur][x] - a.heading + 180.0) % 360.0 - 180.0
        turn = round(turn, 6)
        if turn == -180.0:
            turn = 180.0
        return (1, geo.distance[x][setup.dest[i]], abs(turn), 0 if turn >= 0 else 1, x)

    def prefer(i: int, options: list[int]) -> int:
        """R4's order among admissible candidates: plan, distance, turn, clockwise first."""
        return min(options, key=lambda x: r4_key(i, x))

    def leader() -> int:
        """R10, R11: the highest-priority aircraft in flight (-1: none)."""
        flying = [j for j in range(n) if ac[j].phase == FLYING]
        return min(flying, key=lambda j: setup.rank[j]) if flying else NONE

    def progress_cells(cell: int, dest: int) -> list[int]:
        """The neighbours of ``cell`` inside the lattice closer to ``dest``."""
        return [y for y in range(len(geo.inside)) if geo.inside[y]
                and geo.distance[cell][y] == 1 and geo.distance[y][dest] < geo.distance[cell][dest]]

    def guarded(i: int, x: int, r: int) -> bool:
        """R10: reserving ``x`` for ``[r, r + Q)`` would take the last progress cell of a
        higher-priority aircraft (the leader only, with ``leader_guard = "leader"``)."""
        top = leader()
        for g in range(n):
            b = ac[g]
            if (g == i or b.phase != FLYING or setup.rank[g] > setup.rank[i] or b.pend == NONE
                    or b.pend == setup.dest[g] or (rules.guard == "leader" and g != top)):
                continue
            rg = b.t + 2 * q
            if not _overlap(r, r + q, rg, rg + q):
                continue
            ys = progress_cells(b.pend, setup.dest[g])
            if x not in ys:
                continue

            def held(y: int, g: int, b: _Aircraft, rg: int) -> bool:
                for j in range(n):
                    if j in (i, g):
                        continue
                    if any(cell == y and _overlap(h0, h1, rg, rg + q)
                           for cell, h0, h1, _ in holds(j)):
                        return True
                    c = ac[j]
                    if c.phase == FLYING and c.cur == y and c.pend == b.pend and c.t + q == rg:
                        return True  # the swap y -> pend_g at g's crossing
                return False

            if all(held(y, g, b, rg) for y in ys if y != x):
                return True
        return False

    def options_of(tau: int, i: int, locked: set[int], force: int = NONE,
                   ) -> tuple[list[int], list[int], dict[int, set[int]]]:
        """Step 4 (R4–R6): ``i``'s admissible candidates for ``[t_i + Q, t_i + 2Q)`` — mode 0
        and mode 1 (rescue), each in the order of preference (R10, then R4) — and whose
        reservation each would take. ``force``: R11's push, that cell alone, as a rescue."""
        a = ac[i]
        r = a.t + q
        mode0: list[int] = []
        mode1: list[int] = []
        blockers: dict[int, set[int]] = {}
        # what each cell's other users hold over [r, r + Q): (j, is it j's pend (or the edge
        # swap), may mode 0 take it, may mode 1 take it)
        users: dict[int, list[tuple[int, bool, bool, bool]]] = {}
        for j in range(n):
            if j == i:
                continue
            b = ac[j]
            unstarted = b.phase == FLYING and b.t + q > tau and j not in locked
            s0 = unstarted and rules.preemption and setup.rank[j] > setup.rank[i]
            s1 = unstarted and (s0 or rules.rescue or force != NONE)
            for cell, h0, h1, is_pend in holds(j):
                if _overlap(h0, h1, r, r + q):
                    users.setdefault(cell, []).append((j, is_pend, s0, s1))
            if rules.edges and b.phase == FLYING and b.pend == a.cur and b.t + q == r:
                users.setdefault(b.cur, []).append((j, True, s0, s1))  # the swap x -> cur_i
        owner: dict[int, int] = {}
        for x in geo.candidates[a.cur]:
            if force != NONE and x != force:
                continue
            hard0 = hard1 = False
            soft: set[int] = set()
            for j, is_pend, s0, s1 in users.get(x, ()):
                # a block by j's pend (or the swap) may be soft; any other block is hard
                hard0 |= not (is_pend and s0)
                hard1 |= not (is_pend and s1)
                if is_pend and s1:
                    soft.add(j)
                    if not s0:  # taken by a rescue: the owner's priority orders it (R10)
                        owner[x] = min(owner.get(x, n), setup.rank[j])
            if not hard0 and force == NONE:
                mode0.append(x)
            elif (rules.rescue or force != NONE) and not hard1:
                mode1.append(x)
            blockers[x] = soft

        def order(x: int) -> tuple:
            if rules.guard == "off":
                return r4_key(i, x)
            return (guarded(i, x, r), n - owner.get(x, n), r4_key(i, x))

        return sorted(mode0, key=order), sorted(mode1, key=order), blockers

    def commit(tau: int, i: int, x: int, blockers: dict[int, set[int]], locked: set[int],
               displaced: set[int]) -> None:
        """``i`` reserves ``x``: logged, locked, the reservations it takes displaced."""
        a = ac[i]
        if x != planned(i):
            a.on_plan = False  # R8: it had to leave its plan, for good
        log(tau, i, "reserve", x)
        locked.add(i)
        a.pend = x
        displaced.update(j for j in blockers[x] if j not in locked)

    def decide(tau: int, i: int, locked: set[int], displaced: set[int]) -> None:
        """Step 4 (R4–R6): ``i`` reserves its next cell: the preferred candidate of mode 0,
        else of mode 1; none: stuck."""
        mode0, mode1, blockers = options_of(tau, i, locked)
        options = mode0 or mode1
        if not options:
            violation(tau, i, "stuck", ac[i].cur)  # R6
        commit(tau, i, options[0], blockers, locked, displaced)

    def negotiate(tau: int, i: int) -> None:
        """One round (R5, R6): ``i`` decides, then every displaced aircraft, highest priority
        first among all those displaced so far in the round, loses its reservation and
        decides again; each aircraft decides at most once per round."""
        locked: set[int] = set()
        displaced: set[int] = set()
        decide(tau, i, locked, displaced)
        while displaced:
            j = min(displaced, key=lambda k: setup.rank[k])
            displaced.discard(j)
            log(tau, j, "pre-empted", ac[j].pend, i)
            if not rules.notify:
                continue  # not told: keeps its reservation and flies on into the cell
            ac[j].pend = NONE
            decide(tau, j, locked, displaced)

    def snapshot() -> tuple[list[tuple[int, bool]], int]:
        return [(b.pend, b.on_plan) for b in ac], len(events)

    def restore(state: tuple[list[tuple[int, bool]], int]) -> None:
        for b, (pend, on_plan) in zip(ac, state[0], strict=True):
            b.pend, b.on_plan = pend, on_plan
        del events[state[1]:]

    def pushed(tau: int, i: int, locked: set[int], displaced: set[int]) -> bool:
        """R11's search: the displaced aircraft re-negotiate, highest priority first, each
        trying its candidates (mode 0, then mode 1, in order) until the rest of the round
        succeeds; False (the round's state restored) when no combination does."""
        if not displaced:
            return True
        j = min(displaced, key=lambda k: setup.rank[k])
        state = snapshot()
        displaced.discard(j)
        log(tau, j, "pre-empted", ac[j].pend, i)
        ac[j].pend = NONE
        mode0, mode1, blockers = options_of(tau, j, locked)
        for x in mode0 + mode1:
            inner = snapshot()
            lk, dp = set(locked), set(displaced)
            commit(tau, j, x, blockers, lk, dp)
            if pushed(tau, i, lk, dp):
                locked |= lk
                displaced.clear()
                return True
            restore(inner)
        restore(state)
        displaced.add(j)
        return False

    def push_round(tau: int, i: int) -> None:
        """R11: the leader's round. The ordinary round first; if it is stuck or leaves the
        leader no closer, it is undone and the leader pushes onto each progress cell in turn
        (R4's order), as a rescue, the displaced aircraft searching (``pushed``); the first
        that succeeds is the round, else the ordinary round is played again."""
        state = snapshot()
        a = ac[i]
        cur, d = a.cur, geo.distance[a.cur][setup.dest[i]]
        try:
            negotiate(tau, i)
            if geo.distance[a.pend][setup.dest[i]] < d:
                return
        except _Stop as stop:
            if str(stop) != "stuck":
                raise
        restore(state)
        for y in sorted(progress_cells(cur, setup.dest[i]), key=lambda x: r4_key(i, x)):
            _, mode1, blockers = options_of(tau, i, set(), force=y)
            if not mode1:
                continue
            locked: set[int] = set()
            displaced: set[int] = set()
            commit(tau, i, y, blockers, locked, displaced)
            if pushed(tau, i, locked, displaced):
                return
            restore(state)
        negotiate(tau, i)

    def next_event() -> tuple[int, int] | None:
        """R2: the next (tick, aircraft): earliest tick, then highest priority."""
        best: tuple[int, int, int] | None = None
        for i in range(n):
            a = ac[i]
            if a.phase == WAITING:
                if a.attempt >= len(setup.attempts[i]):
                    continue
                tick = setup.attempts[i][a.attempt]
            elif a.phase == FLYING:
                tick = a.t + q
            else:
                continue
            cand = (tick, setup.rank[i], i)
            if best is None or cand < best:
                best = cand
        return None if best is None else (best[0], best[2])

    try:
        while (nxt := next_event()) is not None:
            tau, i = nxt
            a = ac[i]
            if a.phase == WAITING:
                o = setup.origin[i]
                taken = any(cell == o and _overlap(s0, s1, tau, tau + q)
                            for j in range(n) if j != i and ac[j].phase != WAITING
                            for cell, s0, s1, _ in holds(j))
                if taken and setup.intruder[i] and rules.waits:  # R8
                    log(tau, i, "wait", o)
                    a.attempt += 1
                    if (a.attempt >= len(setup.attempts[i])
                            or setup.attempts[i][a.attempt] >= deadline[i]):
                        violation(tau, i, "late", o)  # R9: it cannot arrive within H
                    continue
                log(tau, i, "appear", o)
                monitor(tau, i, o, NONE)
                log(tau, i, "enter", o)
                a.phase, a.cur, a.prev, a.t = FLYING, o, NONE, tau
                a.heading = geo.bearing[o][setup.dest[i]]
                a.on_plan = bool(setup.plan[i]) and setup.plan[i][0] == o
            else:
                c, x = a.cur, a.pend
                monitor(tau, i, x, c)
                log(tau, i, "enter", x, c)
                a.prev, a.cur, a.t, a.pend = c, x, tau, NONE
                if x != c:
                    a.heading = geo.bearing[c][x]
                a.step += 1
                if x == setup.dest[i]:
                    log(tau, i, "arrive", x)
                    a.phase = ARRIVED
                    continue
            if tau >= deadline[i]:  # R9: in a cell short of its destination at H: late
                violation(tau, i, "late", a.cur)
            if rules.push and leader() == i:
                push_round(tau, i)  # R11
            else:
                negotiate(tau, i)
    except _Stop as stop:
        return Outcome(tuple(events), str(stop))
    return Outcome(tuple(events), "ok")
