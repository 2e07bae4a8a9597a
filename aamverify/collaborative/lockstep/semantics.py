"""The lockstep interpreter: every configuration of one timing row and one priority row of a
set, stepped together with numpy.

Written from ``docs/protocols/collaborative.md`` alone (R1–R9, "Events", "Precisions", "One
event (the step)"), sharing no code with the numba kernel (:mod:`..explicit`) nor with the
plain-Python reference interpreter (:mod:`..reference`): it reads only the shared lattice
tables (:mod:`..lattice`, data) and the vocabulary. Its technique is different from both: a
timing row and a priority row fix, for every configuration alike, which aircraft act at which
tick and in what order (R2), so the configurations are *lanes* of numpy arrays and each rule is
one array operation over the lanes whose aircraft acts at that tick. Every play still runs to
its end or its first violation, exactly as the document says.

It does not encode the progress variant's R10 (leader guard) or R11 (push with backtracking):
for such a file :func:`setting_of` raises, and the engine answers UNKNOWN.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from aamverify.collaborative.lattice import bearing_table, tables
from aamverify.collaborative.protocol import Protocol
from aamverify.collaborative.vocabulary import (
    APPEAR,
    ARRIVE,
    ARRIVED,
    CELL_CLASH,
    EDGE_CLASH,
    ENTER,
    EVENTS,
    FLYING,
    ILLEGAL_MOVE,
    LATE,
    LEFT_LATTICE,
    OK,
    PREEMPTED,
    RESERVE,
    STUCK,
    WAIT,
    WAITING,
)

__all__ = ["Lanes", "NotEncoded", "RowOutcome", "Setting", "play_row", "setting_of"]

Event = tuple[int, int, str, int, int]
_INF = np.iinfo(np.int64).max
#: The bit of each cell in a lane's set of blocked cells (one 64-bit word: up to 64 cells).
_BIT = np.left_shift(np.uint64(1), np.arange(64, dtype=np.uint64))
_ZERO = np.uint64(0)


class NotEncoded(ValueError):
    """The file uses a rule this interpreter does not encode (R10, R11)."""


@dataclass(frozen=True)
class Setting:
    """What the interpreter reads of a protocol file: the tick view (``q``, horizon ``h`` in
    ticks, early release ``e``), the ``[protocol]`` flags and the lattice tables."""

    q: int
    h: int
    e: int
    preemption: bool
    notify: bool
    edges: bool
    leave: bool
    hover: bool
    waits: bool
    rescue: bool
    cand: np.ndarray  # (cells, K) candidate next cells, -1 padded
    heads: np.ndarray  # (cells, K) track of the move to each candidate, micro-degrees
    dist: np.ndarray  # (cells, cells) hex distance
    inside: np.ndarray  # (cells,) bool
    bearing: np.ndarray  # (cells, cells) bearing between centroids, micro-degrees


def setting_of(protocol: Protocol) -> Setting:
    """The interpreter's view of a loaded protocol file (NotEncoded for R10/R11 files)."""
    r, t = protocol.rules, protocol.ticks
    if r.leader_guard != "off" or r.leader_push:
        raise NotEncoded("the lockstep interpreter does not encode R10 (leader guard) or R11 "
                         "(push with backtracking)")
    tb = tables(protocol.model.airspace.radius, r.candidates)
    if tb.distance.shape[0] > len(_BIT):
        raise NotEncoded(f"the lockstep interpreter keeps a lane's blocked cells in one "
                         f"64-bit word; this lattice has {tb.distance.shape[0]} cells")
    return Setting(q=t.q, h=t.h, e=t.e, preemption=r.preemption, notify=r.notify_preempted,
                   edges=r.edge_reservations, leave=r.may_leave_lattice, hover=r.may_hover,
                   waits=r.intruder_waits, rescue=r.rescue, cand=tb.candidates,
                   heads=_micro(tb.headings), dist=tb.distance.astype(np.int16),
                   inside=tb.inside.astype(bool), bearing=_micro(bearing_table(tb)))


def _micro(degrees: np.ndarray) -> np.ndarray:
    """Tracks in whole micro-degrees (the lattice tables round bearings to 1e-6°), so turns
    compare exactly."""
    return np.rint(degrees * 1e6).astype(np.int64)


@dataclass(frozen=True)
class Lanes:
    """One timing row and one priority row over S configurations (the lanes)."""

    origin: np.ndarray  # (S, n)
    dest: np.ndarray  # (S, n)
    plan: np.ndarray | None  # (S, n, L) strategic plans (collab_rec's regulars), -1 padded
    attempts: np.ndarray  # (n, A) entry-attempt ticks, -1 padded
    rank: np.ndarray  # (n,) smaller is higher priority
    intruder: np.ndarray  # (n,) bool


@dataclass(frozen=True)
class RowOutcome:
    """Per lane: ``OK`` or the code of the first violation; with logging, the events."""

    status: np.ndarray  # (S,) int8
    events: tuple[tuple[Event, ...], ...] | None


class _Row:
    """The mutable state of a row's lanes between events (the document's "State between
    events"), and the event log when one is kept."""

    def __init__(self, g: Setting, lanes: Lanes, log: bool) -> None:
        s, n = lanes.origin.shape
        self.g, self.lanes, self.n = g, lanes, n
        small = np.int16  # cells and ticks (a few hundred at most): less memory to stream
        self.phase = np.full((s, n), WAITING, dtype=np.int8)
        self.cur = np.full((s, n), -1, dtype=small)
        self.prev = np.full((s, n), -1, dtype=small)
        self.t = np.zeros((s, n), dtype=small)
        self.pend = np.full((s, n), -1, dtype=small)
        self.pend_head = np.zeros((s, n), dtype=np.int64)
        self.heading = np.zeros((s, n), dtype=np.int64)
        self.k = np.zeros((s, n), dtype=small)  # index of the next entry attempt
        self.nxt = np.broadcast_to(lanes.attempts[:, 0], (s, n)).astype(small)
        self.deadline = lanes.attempts[:, 0] + g.h  # R9: first attempt + H·Q
        self.moves = np.zeros((s, n), dtype=small)
        has_plan = (lanes.plan is not None) & ~lanes.intruder
        self.on_plan = np.broadcast_to(has_plan, (s, n)).copy()
        self.status = np.full(s, OK, dtype=np.int8)
        self.alive = np.ones(s, dtype=bool)
        self.events: list[list[Event]] | None = [[] for _ in range(s)] if log else None

    def emit(self, lanes: np.ndarray, tick: int, who, kind: int, cell, other) -> None:
        if self.events is None or len(lanes) == 0:
            return
        who, cell, other = (np.broadcast_to(np.asarray(v), lanes.shape) for v in
                            (who, cell, other))
        for ln, a, c, o in zip(lanes.tolist(), who.tolist(), cell.tolist(), other.tolist(),
                               strict=True):
            self.events[ln].append((tick, a, EVENTS[kind], c, o))

    def end(self, lanes: np.ndarray, kind: int) -> None:
        self.status[lanes] = kind
        self.alive[lanes] = False


def play_row(g: Setting, lanes: Lanes, log: bool = False) -> RowOutcome:
    """Play every lane of ``lanes`` to its end or first violation."""
    st = _Row(g, lanes, log)
    order = np.argsort(lanes.rank, kind="stable")
    last = int(lanes.attempts.max()) + g.h + 2 * g.q
    for tau in range(last + 1):
        if not st.alive.any():
            break
        for a in order.tolist():  # R2: at equal ticks, higher priority first
            flying = st.alive & (st.phase[:, a] == FLYING) & (st.t[:, a] + g.q == tau)
            if flying.any():
                _cross(st, np.flatnonzero(flying), a, tau)
            waiting = st.alive & (st.phase[:, a] == WAITING) & (st.nxt[:, a] == tau)
            if waiting.any():
                _attempt(st, np.flatnonzero(waiting), a, tau)
    if (st.alive[:, None] & (st.phase != ARRIVED)).any():
        raise RuntimeError("lockstep: a play outlived its horizon without a violation")
    events = None if st.events is None else tuple(map(tuple, st.events))
    return RowOutcome(st.status, events)


def _attempt(st: _Row, lanes: np.ndarray, a: int, tau: int) -> None:
    """A waiting aircraft's entry attempt (R3, R8): the intruder waits while its origin is
    held by an aircraft in the air; otherwise it appears, enters its origin and decides."""
    g, q = st.g, st.g.q
    origin = st.lanes.origin[lanes, a]
    if st.lanes.intruder[a] and g.waits:
        taken = np.zeros(len(lanes), dtype=bool)
        for j in range(st.n):
            if j == a:
                continue
            air = np.isin(st.phase[lanes, j], (FLYING, ARRIVED))
            tj = st.t[lanes, j]
            # R1/R7: the current cell over [t, t + Q − E), the pend over [t + Q, t + 2Q − E)
            taken |= air & (st.cur[lanes, j] == origin) & (tj < tau + q) & (tau < tj + q - g.e)
            taken |= (air & (st.pend[lanes, j] == origin) & (tj + q < tau + q)
                      & (tau < tj + 2 * q - g.e))
        held = lanes[taken]
        st.emit(held, tau, a, WAIT, origin[taken], -1)
        st.k[held, a] += 1
        nxt = _next_attempt(st, held, a)
        late = (nxt < 0) | (nxt >= st.deadline[a])  # R9: no retry before D
        st.emit(held[late], tau, a, LATE, origin[taken][late], -1)
        st.end(held[late], LATE)
        st.nxt[held[~late], a] = nxt[~late]
        lanes, origin = lanes[~taken], origin[~taken]
    if len(lanes) == 0:
        return
    st.emit(lanes, tau, a, APPEAR, origin, -1)
    ok = _monitor(st, lanes, a, origin, np.full(len(lanes), -1), tau)
    lanes, origin = lanes[ok], origin[ok]
    st.emit(lanes, tau, a, ENTER, origin, -1)
    st.phase[lanes, a] = FLYING
    st.cur[lanes, a] = origin
    st.prev[lanes, a] = -1
    st.t[lanes, a] = tau
    st.heading[lanes, a] = st.g.bearing[origin, st.lanes.dest[lanes, a]]
    lanes = _not_late(st, lanes, a, tau)
    _round(st, lanes, a, tau)


def _next_attempt(st: _Row, lanes: np.ndarray, a: int) -> np.ndarray:
    """The tick of each lane's next entry attempt of ``a`` (-1: none left)."""
    att = st.lanes.attempts[a]
    k = st.k[lanes, a]
    return np.where(k < len(att), att[np.minimum(k, len(att) - 1)], -1)


def _not_late(st: _Row, lanes: np.ndarray, a: int, tau: int) -> np.ndarray:
    """R9: entering a cell other than the destination at a tick ≥ D is late (after the
    ``enter``, before the decision); the lanes that go on."""
    if tau < st.deadline[a]:
        return lanes
    cell = st.cur[lanes, a]
    late = cell != st.lanes.dest[lanes, a]
    st.emit(lanes[late], tau, a, LATE, cell[late], -1)
    st.end(lanes[late], LATE)
    return lanes[~late]


def _cross(st: _Row, lanes: np.ndarray, a: int, tau: int) -> None:
    """R1: a flying aircraft crosses into its reserved cell at t + Q; it arrives, or decides."""
    x, c = st.pend[lanes, a], st.cur[lanes, a]
    ok = _monitor(st, lanes, a, x, c, tau)
    lanes, x, c = lanes[ok], x[ok], c[ok]
    st.emit(lanes, tau, a, ENTER, x, c)
    st.prev[lanes, a] = c
    st.cur[lanes, a] = x
    st.t[lanes, a] = tau
    st.heading[lanes, a] = st.pend_head[lanes, a]
    st.moves[lanes, a] += 1
    st.pend[lanes, a] = -1
    home = x == st.lanes.dest[lanes, a]
    st.emit(lanes[home], tau, a, ARRIVE, x[home], -1)
    st.phase[lanes[home], a] = ARRIVED  # R7: it holds its destination one more cell time
    lanes = _not_late(st, lanes[~home], a, tau)
    _round(st, lanes, a, tau)


def _monitor(st: _Row, lanes: np.ndarray, i: int, x: np.ndarray, c: np.ndarray,
             tau: int) -> np.ndarray:
    """The monitor at ``i`` entering ``x`` from ``c`` (-1: from outside), checked in the
    document's order; a violating entry is recorded instead of its ``enter``. The lanes that
    pass."""
    g = st.g
    found = np.full(len(lanes), -1, dtype=np.int64)
    other = np.full(len(lanes), -1, dtype=np.int64)
    illegal = (c >= 0) & (g.dist[np.maximum(c, 0), x] != 1)  # a jump or a hover
    found[illegal], other[illegal] = ILLEGAL_MOVE, c[illegal]
    left = (found < 0) & ~g.inside[x]
    found[left], other[left] = LEFT_LATTICE, c[left]
    for kind in (CELL_CLASH, EDGE_CLASH):
        for j in range(st.n):  # the lowest id if several
            if j == i:
                continue
            tj = st.t[lanes, j]
            if kind == CELL_CLASH:
                hit = (np.isin(st.phase[lanes, j], (FLYING, ARRIVED))
                       & (st.cur[lanes, j] == x) & (tau < tj + g.q))
            else:
                hit = ((c >= 0) & (st.phase[lanes, j] != WAITING) & (tj == tau)
                       & (st.cur[lanes, j] == c) & (st.prev[lanes, j] == x))
            hit &= found < 0
            found[hit], other[hit] = kind, j
    bad = found >= 0
    for kind in (ILLEGAL_MOVE, LEFT_LATTICE, CELL_CLASH, EDGE_CLASH):
        sel = found == kind
        st.emit(lanes[sel], tau, i, kind, x[sel], other[sel])
        st.end(lanes[sel], kind)
    return ~bad


def _round(st: _Row, lanes: np.ndarray, a: int, tau: int) -> None:
    """One negotiation round opened by ``a``'s event (R4–R6): ``a`` decides; then, while any
    aircraft has been displaced and not re-decided, the highest-priority one loses its
    reservation and decides (each at most once per round)."""
    if len(lanes) == 0:
        return
    n = st.n
    locked = np.zeros((len(lanes), n), dtype=bool)
    pool = np.zeros((len(lanes), n), dtype=bool)
    rows = np.arange(len(lanes))
    _decide(st, lanes, rows, np.full(len(lanes), a), a, tau, locked, pool)
    rank = st.lanes.rank
    while True:
        go = st.alive[lanes] & pool.any(axis=1)
        if not go.any():
            return
        sub = np.flatnonzero(go)
        ranked = np.where(pool[sub], rank[None, :], n + len(rank))
        j = np.argmin(ranked, axis=1)
        pool[sub, j] = False
        gone = lanes[sub]
        st.emit(gone, tau, j, PREEMPTED, st.pend[gone, j], a)
        st.pend[gone, j] = -1  # it loses its reservation
        _decide(st, lanes[sub], sub, j, a, tau, locked, pool)


def _bits(cell: np.ndarray, cond: np.ndarray) -> np.ndarray:
    """(m,) bit sets holding ``cell`` where ``cond`` (bit c for cell c)."""
    return np.where(cond, _BIT[np.maximum(cell, 0)], _ZERO)


def _member(bits: np.ndarray, cand_bits: np.ndarray) -> np.ndarray:
    """(m, K): the candidate whose bit is ``cand_bits`` is in the lane's bit set."""
    return (bits[:, None] & cand_bits) != 0


def _decide(st: _Row, lanes: np.ndarray, rows: np.ndarray, dec: np.ndarray, actor: int,
            tau: int, locked: np.ndarray, pool: np.ndarray) -> None:
    """A decision of ``dec`` (one aircraft per lane) for [r, r + Q), r = t + Q: R4's free
    candidates in its preference order, else (R6, rescue) a not-yet-started reservation of
    any peer, else stuck; R5/R6's displaced owners join the round's pool."""
    g, q, e, n = st.g, st.g.q, st.g.e, st.n
    m = len(lanes)
    phase, cur_all, t_all = st.phase[lanes], st.cur[lanes], st.t[lanes]
    pend_all, nxt_all, origin_all = st.pend[lanes], st.nxt[lanes], st.lanes.origin[lanes]
    lk = locked[rows]
    me = np.arange(m)
    cur = cur_all[me, dec]
    r = t_all[me, dec] + q
    my_rank = st.lanes.rank[dec]
    hard = np.zeros(m, dtype=np.uint64)
    only_rescue = np.zeros(m, dtype=np.uint64)
    soft_pend, soft_swap = [], []
    for j in range(n):
        other = dec != j
        ph, tj, cj, pj = phase[:, j], t_all[:, j], cur_all[:, j], pend_all[:, j]
        air = other & (ph != WAITING)
        # R1/R7: j's current cell over [t_j, t_j + Q − E)
        hard |= _bits(cj, air & (tj < r + q) & (r < tj + q - e))
        # R3: a waiting regular's filed origin over [next, next + Q − E)
        nx = nxt_all[:, j]
        if not st.lanes.intruder[j]:
            filed = other & (ph == WAITING) & (nx < r + q) & (r < nx + q - e)
            hard |= _bits(origin_all[:, j], filed)
        # j's reserved next cell over [t_j + Q, t_j + 2Q − E), and (edge reservations) the
        # opposite crossing at the same instant
        has = other & (ph == FLYING) & (pj >= 0)
        on_pend = has & (tj + q < r + q) & (r < tj + 2 * q - e)
        swap = has & (pj == cur) & (tj + q == r) if g.edges else np.zeros(m, dtype=bool)
        unstarted = (tj + q > tau) & ~lk[:, j]
        r5 = unstarted & (st.lanes.rank[j] > my_rank) & g.preemption  # R5: pre-emption
        r6 = unstarted & g.rescue  # R6: rescue, whatever the owner's priority
        soft = r5 | r6
        hard |= _bits(pj, on_pend & ~soft) | _bits(cj, swap & ~soft)
        only_rescue |= (_bits(pj, on_pend & soft & ~r5)
                        | _bits(cj, swap & soft & ~r5))
        soft_pend.append(on_pend & soft)
        soft_swap.append(swap & soft)
    # R4: the neighbours of the current cell (within-2 for that mutant), inside the lattice
    cand = g.cand[cur]
    head = g.heads[cur]
    if g.hover:
        cand = np.column_stack([cand, cur])
        head = np.column_stack([head, st.heading[lanes, dec]])
    valid = cand >= 0
    if not g.leave:
        valid &= g.inside[np.maximum(cand, 0)]
    cand_bits = _BIT[np.maximum(cand, 0)]
    free1 = valid & ~_member(hard, cand_bits)
    mode0 = free1 & ~_member(only_rescue, cand_bits)
    mode1 = free1 if g.rescue else np.zeros_like(valid)
    key = _preference(st, lanes, dec, cand, head, cur)
    has0 = mode0.any(axis=1)
    has1 = ~has0 & mode1.any(axis=1)
    usable = np.where(has0[:, None], mode0, mode1)
    pick = np.argmin(np.where(usable, key, _INF), axis=1)
    stuck = ~has0 & ~has1
    sl = lanes[stuck]
    st.emit(sl, tau, dec[stuck], STUCK, cur[stuck], -1)  # R6: no free candidate
    st.end(sl, STUCK)
    go = ~stuck
    x = cand[me, pick]
    lanes, rows, dec, x = lanes[go], rows[go], dec[go], x[go]
    st.pend[lanes, dec] = x
    st.pend_head[lanes, dec] = head[me, pick][go]
    locked[rows, dec] = True
    st.emit(lanes, tau, dec, RESERVE, x, -1)
    if st.lanes.plan is not None:  # R8: leaving the plan, for good
        planned = _planned(st, lanes, dec)
        st.on_plan[lanes, dec] &= x == planned
    for j in np.argsort(st.lanes.rank, kind="stable").tolist():
        lost = ((soft_pend[j][go] & (pend_all[go, j] == x))
                | (soft_swap[j][go] & (cur_all[go, j] == x)))
        if not lost.any():
            continue
        if g.notify:  # R5/R6: the displaced owner is told and re-decides (in the pool)
            pool[rows[lost], j] = True
        else:  # not told: it keeps its reservation; the loss is recorded all the same
            ll = lanes[lost]
            st.emit(ll, tau, j, PREEMPTED, st.pend[ll, j], actor)


def _planned(st: _Row, lanes: np.ndarray, dec: np.ndarray) -> np.ndarray:
    """R8: a regular's planned next cell (the plan's entry after its moves so far), -1 when it
    has left its plan or has none."""
    plan = st.lanes.plan
    assert plan is not None
    k = st.moves[lanes, dec] + 1
    inplan = k < plan.shape[2]
    cell = plan[lanes, dec, np.minimum(k, plan.shape[2] - 1)]
    return np.where(inplan & st.on_plan[lanes, dec], cell, -1)


def _preference(st: _Row, lanes: np.ndarray, dec: np.ndarray, cand: np.ndarray,
                head: np.ndarray, cur: np.ndarray) -> np.ndarray:
    """R4's order as one integer key per candidate, smallest first: the planned next cell;
    then the hex distance to the destination (a hover after every move as close); then the
    smallest turn from the current heading; then clockwise before counter-clockwise."""
    g = st.g
    dest = st.lanes.dest[lanes, dec]
    dist = g.dist[np.maximum(cand, 0), dest[:, None]]
    hover = cand == cur[:, None]
    off_plan = np.zeros(cand.shape, dtype=np.int64)
    if st.lanes.plan is not None:
        planned = _planned(st, lanes, dec)
        off_plan = ((planned[:, None] >= 0) & (cand != planned[:, None])).astype(np.int64)
    full = 360_000_000
    d = head - st.heading[lanes, dec][:, None]  # in (-360°, 360°)
    d += np.where(d < 0, full, 0)
    ccw = d > full // 2
    turn = np.where(ccw, full - d, d)
    turn = np.where(hover, 0, turn)
    first = off_plan * 64 + dist.astype(np.int64) * 2 + hover
    return (first << 30 | turn) * 2 + ccw
