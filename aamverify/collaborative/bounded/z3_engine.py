"""The Z3 engine: the Collaborative protocol as a bounded model-checking query over every
configuration of a family at once.

A second, independent semantics of the protocol (the numba kernel in
:mod:`aamverify.collaborative.explicit.semantics` is the first; nothing here calls it). For one
timing row and one priority row the schedule of *possible* events is static: aircraft ``i`` acts
only at the ticks ``first_i + kQ`` and, at equal ticks, in priority order (R2). So the play is
unrolled over that static schedule to the horizon, every event guarded by "the play has not stopped
and this event happens", over symbolic state:

- the configuration is a vector of unknowns: each aircraft's mission index (into the family's
  mission table), constrained to the family (origins distinct and in increasing id order, or the
  recovery rule for the intruder);
- cells are axial coordinates ``(a, b)`` as 6-bit vectors, so "the neighbour in direction d" is a
  constant addition and the hex distance is arithmetic;
- a heading is the index of its *order class*: the ranking it induces on the candidate tracks
  (R4's tie-break is a turn comparison, which depends on the heading only through that ranking);
- times are not variables: every interval comparison of the kernel (reservations held over
  ``[t, t + Q)``) is decided while building, since the tick of each aircraft's last event is
  static; only "the aircraft entered a cell at its last possible event" (``held``) is symbolic.

The query asks for a play whose first violation is of a given property (or, for termination,
one that ends with someone not arrived); UNSAT over the whole family is a proof. Each play ends
by construction (every aircraft arrives or hits R9's bound within the unrolled slots), and the
"not everyone arrived" disjunct makes that a checked fact rather than an assumption.

The progress variant's rules R10 (guard) and R11 (push with backtracking) are not encoded here:
for a file that turns them on, ``prove`` reports this search UNKNOWN and decides nothing by it.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Collection
from dataclasses import dataclass
from typing import Any

import numpy as np
import z3

from aamverify.airspace import HexLattice
from aamverify.collaborative import vocabulary as voc
from aamverify.collaborative.configs import Configs
from aamverify.collaborative.lattice import bearing, tables
from aamverify.collaborative.protocol import Protocol
from aamverify.collaborative.result import EngineResult
from aamverify.collaborative.vocabulary import OK, PROPERTIES
from aamverify.scenarios import RecoveryFamily, UniformFamily
from aamverify.verdict import Verdict

__all__ = ["Encoding", "Geometry", "check", "encoding", "first_violation", "geometry"]

#: Kinds of first violation of each property (the vocabulary's event codes).
KINDS = {p: tuple(voc.EVENTS.index(k) for k in kinds) for p, kinds in voc.KINDS.items()}
_W = 6  # bits of an axial coordinate (and of doubled distances): signed, |value| <= 31
_KW = 4  # bits of the violation kind
_NONE = 15  # kind value of "no violation"


# ------------------------------------------------------------------------------------------------
# Constant-folding helpers: Python bools/ints are constants, anything else is a Z3 term.
# ------------------------------------------------------------------------------------------------


def _and(*xs):
    out = []
    for x in xs:
        if x is False:
            return False
        if x is True:
            continue
        out.append(x)
    if not out:
        return True
    return out[0] if len(out) == 1 else z3.And(out)


def _or(*xs):
    out = []
    for x in xs:
        if x is True:
            return True
        if x is False:
            continue
        out.append(x)
    if not out:
        return False
    return out[0] if len(out) == 1 else z3.Or(out)


def _not(x):
    if x is True:
        return False
    if x is False:
        return True
    return z3.Not(x)


def _zb(x):
    return z3.BoolVal(x) if isinstance(x, bool) else x


def _ite_b(c, a, b):
    """If-then-else of Booleans."""
    if c is True:
        return a
    if c is False:
        return b
    if a is b or (isinstance(a, bool) and isinstance(b, bool) and a == b):
        return a
    if a is True and b is False:
        return c
    if a is False and b is True:
        return _not(c)
    if a is True:
        return _or(c, b)
    if b is False:
        return _and(c, a)
    if a is False:
        return _and(_not(c), b)
    if b is True:
        return _or(_not(c), a)
    return z3.If(c, a, b)


def _bv(x, w=_W):
    return z3.BitVecVal(x, w) if isinstance(x, int) else x


def _ite_v(c, a, b, w=_W):
    """If-then-else of bit-vector values."""
    if c is True:
        return a
    if c is False:
        return b
    if a is b or (isinstance(a, int) and isinstance(b, int) and a == b):
        return a
    return z3.If(c, _bv(a, w), _bv(b, w))


def _eq(a, b, w=_W):
    if isinstance(a, int) and isinstance(b, int):
        return a == b
    return _bv(a, w) == _bv(b, w)


def _sub(a, b):
    if isinstance(a, int) and isinstance(b, int):
        return a - b
    return _bv(a) - _bv(b)


def _add(a, b):
    if isinstance(a, int) and isinstance(b, int):
        return a + b
    return _bv(a) + _bv(b)


def _abs(a):
    if isinstance(a, int):
        return abs(a)
    return z3.If(a < 0, -a, a)


def _ult(a, b):
    if isinstance(a, int) and isinstance(b, int):
        return a < b
    return z3.ULT(_bv(a), _bv(b))


def _ule(a, b):
    if isinstance(a, int) and isinstance(b, int):
        return a <= b
    return z3.ULE(_bv(a), _bv(b))


def _dist2(da, db):
    """Twice the hex distance of the axial vector (da, db)."""
    return _add(_add(_abs(da), _abs(db)), _abs(_add(da, db)))


def _eqc(x, y):
    return _and(_eq(x[0], y[0]), _eq(x[1], y[1]))


def _rel(x, c):
    return (_sub(x[0], c[0]), _sub(x[1], c[1]))


def _ite_c(c, x, y):
    return (_ite_v(c, x[0], y[0]), _ite_v(c, x[1], y[1]))


def _table(index, values, w):
    """``values[index]`` for a symbolic ``index`` (an If-chain; the last value is the default)."""
    if isinstance(index, int):
        return values[index]
    if all(v == values[0] for v in values):
        return values[0]
    out = _bv(values[-1], w)
    for k in range(len(values) - 2, -1, -1):
        out = _ite_v(index == k, values[k], out, w)
    return out


def _table_b(index, values):
    if isinstance(index, int):
        return values[index]
    hits = [k for k, v in enumerate(values) if v]
    if len(hits) * 2 <= len(values):
        return _or(*[index == k for k in hits])
    return _not(_or(*[index == k for k, v in enumerate(values) if not v]))


# ------------------------------------------------------------------------------------------------
# Geometry: axial coordinates, the candidate offsets and R4's preference order, from the tables.
# ------------------------------------------------------------------------------------------------


def _turn(heading: float, track: float) -> float:
    """The kernel's signed turn (semantics._turn), in Python floats (same IEEE arithmetic)."""
    return 180.0 - ((180.0 - (track - heading)) % 360.0)


def _turn_key(heading: float, track: float) -> float:
    t = _turn(heading, track)
    return abs(t) * 2.0 + (1.0 if t < 0 else 0.0)


@dataclass(frozen=True)
class Geometry:
    """What the encoding needs of the lattice, derived from (and checked against) the tables."""

    radius: int
    axial: dict[int, tuple[int, int]]  # cell id -> (a, b), big lattice (radius + 1)
    offsets: tuple[tuple[int, int], ...]  # candidate steps (kernel column order at the centre)
    tracks: tuple[float, ...]  # track of each offset
    track_class: tuple[int, ...]  # heading class after moving along each offset
    n_classes: int
    rank: tuple[tuple[int, ...], ...]  # rank[class][u]: R4 turn rank of offset u
    ties: tuple[tuple[int, int], ...]  # offset pairs with equal tracks (column order decides)
    col_before: dict  # (u', u) -> frozenset of cells c where c+u' precedes c+u in column order
    head_class: dict  # bearing value -> class

    def cls(self, heading: float) -> int:
        return self.head_class[heading]


def geometry(protocol: Protocol) -> Geometry:
    radius = protocol.model.airspace.radius
    tb = tables(radius, protocol.rules.candidates)
    big = HexLattice(radius + 1)
    axial = {c: (int(big.axial_table[c][0]), int(big.axial_table[c][1]))
             for c in range(big.n_cells)}
    for x in range(big.n_cells):  # the distance formula is the table's
        for y in range(big.n_cells):
            da, db = axial[x][0] - axial[y][0], axial[x][1] - axial[y][1]
            assert (abs(da) + abs(db) + abs(da + db)) == 2 * int(tb.distance[x, y])
    # Candidate offsets and their tracks, checked to be the same from every cell of the airspace.
    offsets: list[tuple[int, int]] = []
    track_of: dict[tuple[int, int], float] = {}
    col: dict[tuple[int, tuple[int, int]], int] = {}
    inside = [c for c in range(big.n_cells) if tb.inside[c]]
    for c in inside:
        for k in range(tb.candidates.shape[1]):
            x = int(tb.candidates[c, k])
            if x < 0:
                continue
            u = (axial[x][0] - axial[c][0], axial[x][1] - axial[c][1])
            h = float(tb.headings[c, k])
            if u not in track_of:
                track_of[u] = h
                offsets.append(u)
            assert track_of[u] == h, "a candidate offset's track differs between cells"
            col[c, u] = k
    order0 = {u: col[0, u] for u in offsets if (0, u) in col}
    offsets.sort(key=lambda u: order0.get(u, 1 << 20))
    tracks = tuple(track_of[u] for u in offsets)
    # Heading values: initial bearings of every outer-to-outer mission, and every track.
    outer = HexLattice(radius).outer_cells
    values = {bearing(tb.centroids[o], tb.centroids[d]) for o in outer for d in outer
              if o != d}
    values |= set(tracks)
    sigs: dict[tuple, int] = {}
    head_class: dict[float, int] = {}
    ranks: list[tuple[int, ...]] = []
    for v in sorted(values):
        keys = [_turn_key(v, t) for t in tracks]
        uniq = sorted(set(keys))
        sig = tuple(uniq.index(k) for k in keys)
        if sig not in sigs:
            sigs[sig] = len(ranks)
            ranks.append(sig)
        head_class[v] = sigs[sig]
    ties = tuple((i, j) for i in range(len(offsets)) for j in range(len(offsets))
                 if i != j and tracks[i] == tracks[j])
    col_before = {(i, j): frozenset(c for c in inside if (c, offsets[i]) in col
                                    and (c, offsets[j]) in col
                                    and col[c, offsets[i]] < col[c, offsets[j]])
                  for i, j in ties}
    return Geometry(radius, axial, tuple(offsets), tracks,
                    tuple(head_class[t] for t in tracks), len(ranks), tuple(ranks), ties,
                    col_before, head_class)


# ------------------------------------------------------------------------------------------------
# The encoding of one (timing row, priority row)
# ------------------------------------------------------------------------------------------------


@dataclass
class _Air:
    """Symbolic state of one aircraft."""

    cur: tuple
    prev: tuple
    prev_ok: object
    pend: tuple
    pend_ok: object
    head: object
    phead: object
    appeared: object
    fly: object
    arrived: object
    arr_now: object  # arrived at its last slot (so it still holds its cell)
    on_plan: object
    locked: object = False
    displaced: object = False
    last: int | None = None  # tick of its last processed slot (static)
    moves: int = 0  # its moves so far (static while it flies: a flying aircraft moves each slot)


class Encoding:
    """The unrolled play of one timing row ``w`` and priority row ``r`` over symbolic missions.

    ``self.kind`` is the first violation's kind (``_NONE`` if none), ``self.all_arrived`` whether
    every aircraft arrived; ``self.constraints`` holds the family constraint and the definitions.
    """

    def __init__(self, protocol: Protocol, geo: Geometry, mission_table: np.ndarray,
                 attempts: np.ndarray, is_intruder: np.ndarray, rank: np.ndarray,
                 plan_len: int = 0, name: str = ""):
        r, t = protocol.rules, protocol.ticks
        self.geo = geo
        self.q = t.q
        self.hticks = t.h
        self.preempt, self.notify = r.preemption, r.notify_preempted
        self.edge, self.leave, self.hover = r.edge_reservations, r.may_leave_lattice, r.may_hover
        self.waits, self.rescue = r.intruder_waits, r.rescue
        self.early = t.e
        self.n = n = attempts.shape[0]
        self.rank = [int(x) for x in rank]
        self.is_intruder = [bool(x) for x in is_intruder]
        self.attempts = [[int(x) for x in row if x >= 0] for row in attempts]
        self.first = [row[0] for row in self.attempts]
        self.mission_table = mission_table  # (M, 2) cell ids
        self.constraints: list = []
        self._fresh = 0
        self.hbits = max(1, math.ceil(math.log2(max(2, geo.n_classes))))
        tag = name
        # --- the configuration: a mission index per aircraft --------------------------------
        M = len(mission_table)
        self.mbits = max(1, math.ceil(math.log2(M + 1)))
        self.m = [z3.BitVec(f"m{i}{tag}", self.mbits) for i in range(n)]
        ax = geo.axial
        oa = [ax[int(o)][0] for o, _ in mission_table]
        ob = [ax[int(o)][1] for o, _ in mission_table]
        da = [ax[int(d)][0] for _, d in mission_table]
        db = [ax[int(d)][1] for _, d in mission_table]
        h0 = [geo.cls(bearing(tables(geo.radius).centroids[int(o)],
                              tables(geo.radius).centroids[int(d)]))
              for o, d in mission_table]
        self.origin = [(_table(mi, oa, _W), _table(mi, ob, _W)) for mi in self.m]
        self.dest = [(_table(mi, da, _W), _table(mi, db, _W)) for mi in self.m]
        head0 = [_table(mi, h0, self.hbits) for mi in self.m]
        for mi in self.m:
            self.constraints.append(z3.ULT(mi, M))
        # --- plans (collab_rec): per aircraft and step a cell, fixed by assumptions -----------
        self.plan_len = plan_len
        self.plan = [[(z3.BitVec(f"pa{i}_{s}{tag}", _W), z3.BitVec(f"pb{i}_{s}{tag}", _W))
                      for s in range(plan_len)] for i in range(n)]
        self.plan_ok = [[z3.Bool(f"pok{i}_{s}{tag}") for s in range(plan_len)] for i in range(n)]
        self.air = [
            _Air(cur=(0, 0), prev=(0, 0), prev_ok=False, pend=(0, 0), pend_ok=False,
                 head=head0[i], phead=head0[i], appeared=False, fly=False, arrived=False,
                 arr_now=False,
                 on_plan=(self.plan_ok[i][0] if plan_len and not self.is_intruder[i] else False))
            for i in range(n)]
        self.stop = False
        self.kind = _NONE
        self._unroll()
        self.all_arrived = _and(*[a.arrived for a in self.air])

    # --- bookkeeping ------------------------------------------------------------------------

    def _name(self, v, sort):
        """Name a term by a fresh constant (keeps terms small)."""
        if isinstance(v, bool | int) or z3.is_const(v):
            return v
        self._fresh += 1
        x = z3.Bool(f"_b{self._fresh}") if sort == "b" else z3.BitVec(f"_v{self._fresh}", sort)
        self.constraints.append(x == v)
        return x

    def _violate(self, guard, cond, kind):
        """The monitor records ``kind`` if ``cond`` holds under ``guard``; returns the guard of
        what follows (the play goes on only without the violation)."""
        hit = _and(guard, cond)
        if hit is not False:
            self.kind = _ite_v(hit, kind, self.kind, _KW)
            self.stop = _or(self.stop, hit)
        return _and(guard, _not(cond))

    def _inside(self, x, radius):
        return _ule(_dist2(x[0], x[1]), 2 * radius)

    # --- the unrolled schedule (R2) ---------------------------------------------------------

    def _unroll(self):
        q = self.q
        slots = []
        for i in range(self.n):
            for tick in range(self.first[i], self.first[i] + self.hticks + 1, q):
                slots.append((tick, self.rank[i], i))
            for a in self.attempts[i]:
                assert (a - self.first[i]) % q == 0, "an attempt off the aircraft's phase"
        slots.sort()
        for tick, _, i in slots:
            self._slot(tick, i)
            self._compact()

    def _compact(self):
        for a in self.air:
            a.cur = (self._name(a.cur[0], _W), self._name(a.cur[1], _W))
            a.prev = (self._name(a.prev[0], _W), self._name(a.prev[1], _W))
            a.pend = (self._name(a.pend[0], _W), self._name(a.pend[1], _W))
            for f in ("prev_ok", "pend_ok", "appeared", "fly", "arrived", "arr_now", "on_plan"):
                setattr(a, f, self._name(getattr(a, f), "b"))
            a.head = self._name(a.head, self.hbits)
            a.phead = self._name(a.phead, self.hbits)
        self.stop = self._name(self.stop, "b")
        self.kind = self._name(self.kind, _KW)

    def _slot(self, t, i):
        a = self.air[i]
        for x in self.air:  # R5: one decision per aircraft per negotiation round
            x.locked = False
            x.displaced = False
        a.last = t
        a.arr_now = False  # an arrived aircraft holds its cell for one cell time only
        live = _not(self.stop)
        if self.is_intruder[i]:
            entry = _and(live, _not(a.appeared)) if t in self.attempts[i] else False
            move = _and(live, a.fly)
        elif t == self.first[i]:
            entry, move = live, False
        else:
            entry, move = False, _and(live, a.fly)
        if entry is not False:
            self._entry(t, i, entry)
        if move is not False:
            a.moves += 1  # the kernel's step, static: a flying regular moves at every slot
            self._move(t, i, move)

    def _held(self, j, t):
        """j holds its current cell at its last slot (static tick ``last``)."""
        b = self.air[j]
        if b.last is None:
            return False
        return _or(b.fly, b.arr_now)

    def _entry(self, t, i, g):
        """R8 (and R3 for a regular): aircraft i tries to enter at its origin at tick t."""
        q, e, a = self.q, self.early, self.air[i]
        o = self.origin[i]
        taken = False
        if self.is_intruder[i] and self.waits:
            terms = []
            for j in range(self.n):
                b = self.air[j]
                if j == i or b.last is None:
                    continue
                if b.last + q - e > t:
                    terms.append(_and(self._held(j, t), _eqc(b.cur, o)))
                if t < b.last + 2 * q - e and b.last + q < t + q:
                    terms.append(_and(b.pend_ok, _eqc(b.pend, o)))
            taken = _or(*terms)
        if taken is not False:  # R8: WAIT; out of attempts or past the bound -> LATE
            k = self.attempts[i].index(t)
            late = k + 1 >= len(self.attempts[i]) or (
                self.attempts[i][k + 1] - self.first[i] >= self.hticks)
            if late:
                self._violate(g, taken, voc.LATE)
        g = _and(g, _not(taken))
        a.appeared = _ite_b(g, True, a.appeared)
        a.fly = _ite_b(g, True, a.fly)
        g = self._monitor(t, i, o, None, g)
        a.cur = _ite_c(g, o, a.cur)
        a.prev_ok = _ite_b(g, False, a.prev_ok)
        if t - self.first[i] >= self.hticks:  # R9
            g = self._violate(g, True, voc.LATE)
        self._negotiate(t, i, g)

    def _move(self, t, i, g):
        """Aircraft i enters its reserved cell at tick t (R1, R7), arrives or reserves again."""
        a = self.air[i]
        nxt = a.pend
        a.pend_ok = _ite_b(g, False, a.pend_ok)
        a.head = _ite_v(g, a.phead, a.head, self.hbits)
        g = self._monitor(t, i, nxt, a.cur, g)
        a.prev = _ite_c(g, a.cur, a.prev)
        a.prev_ok = _ite_b(g, True, a.prev_ok)
        a.cur = _ite_c(g, nxt, a.cur)
        arrive = _eqc(nxt, self.dest[i])
        ga = _and(g, arrive)
        a.fly = _ite_b(ga, False, a.fly)
        a.arrived = _ite_b(ga, True, a.arrived)
        a.arr_now = _ite_b(ga, True, a.arr_now)
        g = _and(g, _not(arrive))
        if t - self.first[i] >= self.hticks:  # R9: the termination bound H
            g = self._violate(g, True, voc.LATE)
        self._negotiate(t, i, g)

    def _monitor(self, t, i, cell, frm, g):
        """R1/R7, the monitor (semantics._enter): legality first, then the first clashing peer."""
        if frm is not None:
            rel = _rel(cell, frm)
            step = _eq(_dist2(rel[0], rel[1]), 2)
            g = self._violate(g, _not(step), voc.ILLEGAL_MOVE)
        g = self._violate(g, _not(self._inside(cell, self.geo.radius)), voc.LEFT_LATTICE)
        for j in range(self.n):
            b = self.air[j]
            if j == i or b.last is None or not t < b.last + self.q:
                continue  # never entered, or its hold [last, last + Q) is over
            held = self._held(j, t)
            g = self._violate(g, _and(held, _eqc(b.cur, cell)), voc.CELL_CLASH)
            if frm is not None and b.last == t:
                g = self._violate(g, _and(held, _eqc(b.cur, frm), b.prev_ok, _eqc(b.prev, cell)),
                                  voc.EDGE_CLASH)
        return g

    # --- R4-R6: reservation and the negotiation round ---------------------------------------

    def _negotiate(self, t, i, g):
        if g is False:
            return
        self._decide(i, t, t + self.q, g)
        if not (self.preempt or self.rescue):
            return  # nothing is ever displaced
        order = sorted((j for j in range(self.n) if j != i), key=lambda j: self.rank[j])
        for _ in range(self.n - 1):
            live = _not(self.stop)
            sels = []
            for j in order:
                higher = [self.air[k].displaced for k in order if self.rank[k] < self.rank[j]]
                sels.append((j, _and(live, self.air[j].displaced, *[_not(h) for h in higher])))
            for j, sel in sels:
                if sel is False:
                    continue
                b = self.air[j]
                b.displaced = _ite_b(sel, False, b.displaced)
                if not self.notify:
                    continue  # mutant: the displaced aircraft is never told
                b.pend_ok = _ite_b(sel, False, b.pend_ok)
                assert b.last is not None  # a displaced aircraft has appeared
                self._decide(j, t, b.last + self.q, sel)

    def _decide(self, i, now, t_req, g):
        """R4-R6 (semantics._decide): aircraft i reserves its next cell for [t_req, t_req + Q)."""
        q, e, geo, a = self.q, self.early, self.geo, self.air[i]
        c = a.cur
        # planned cell (R4, collab_rec): plan[i][moves + 1] while on plan
        planned = None
        s = a.moves + 1
        if self.plan_len and not self.is_intruder[i] and s < self.plan_len:
            planned = (self.plan[i][s], _and(a.on_plan, self.plan_ok[i][s]))
        cands: list[tuple[int | None, Any, tuple[int, int]]] = []  # (offset or None, x, x-c)
        for u, off in enumerate(geo.offsets):
            x = (_add(c[0], off[0]), _add(c[1], off[1]))
            cands.append((u, x, off))
        if self.hover:
            cands.append((None, c, (0, 0)))
        # relative positions of every peer's cells w.r.t. c: equality with x is then a constant
        # comparison
        peers = []
        for j in range(self.n):
            if j == i:
                continue
            b = self.air[j]
            if b.last is None:  # not yet appeared (a regular holds its origin from departure)
                if not self.is_intruder[j] and t_req < self.first[j] + q - e and \
                        self.first[j] < t_req + q:
                    peers.append((j, "na", _rel(self.origin[j], c)))
                continue
            held = self._held(j, now)
            cur_ov = t_req < b.last + q - e and b.last < t_req + q
            pend_ov = t_req < b.last + 2 * q - e and b.last + q < t_req + q
            started = b.last + q > now  # its reservation has not started
            swap_ok = self.edge and b.last + q == t_req
            peers.append((j, "up", dict(
                held=held, cur=_rel(b.cur, c), pend=_rel(b.pend, c), pend_ok=b.pend_ok,
                cur_ov=cur_ov, pend_ov=pend_ov, started=started, swap_ok=swap_ok,
                pend_at_c=_and(b.pend_ok, _eq(b.pend[0], c[0]), _eq(b.pend[1], c[1]))
                if swap_ok else False,
                skip0=_and(self.preempt and self.rank[j] > self.rank[i] and started,
                           _not(b.locked)),
                skip1=_and(started, _not(b.locked)))))
        ok: dict[int, list[Any]] = {0: [], 1: []}
        hs_of = []  # per candidate: per peer, hit-or-swap
        for _u, x, off in cands:
            if off == (0, 0):
                valid = True
            else:
                valid = _and(self._inside(x, geo.radius + 1),
                             True if self.leave else self._inside(x, geo.radius))
            hard = []  # blocks in every mode
            soft = []  # (hit-or-swap, skip0, skip1)
            hs_row = {}
            for j, kind, info in peers:
                if kind == "na":
                    hard.append(_and(_eq(info[0], off[0]), _eq(info[1], off[1])))
                    continue
                if info["cur_ov"]:
                    hard.append(_and(info["held"], _eq(info["cur"][0], off[0]),
                                     _eq(info["cur"][1], off[1])))
                hit = _and(info["pend_ok"], _eq(info["pend"][0], off[0]),
                           _eq(info["pend"][1], off[1])) if info["pend_ov"] else False
                swap = _and(info["pend_at_c"], _eq(info["cur"][0], off[0]),
                            _eq(info["cur"][1], off[1])) if info["swap_ok"] else False
                hs = _or(hit, swap)
                hs_row[j] = hs
                soft.append((hs, info["skip0"], info["skip1"]))
            hs_of.append(hs_row)
            for mode in (0, 1):
                if mode == 1 and not self.rescue:
                    continue
                blocked = _or(*hard, *[_and(hs, _not(s0 if mode == 0 else _or(s0, s1)))
                                       for hs, s0, s1 in soft])
                ok[mode].append(self._name(_and(valid, _not(blocked)), "b"))
        # keys: (not planned, distance to destination, turn rank[, column]) -- R4
        d2 = []
        isplan = []
        for _u, x, _off in cands:
            d2.append(self._name(_dist2(*_rel(x, self.dest[i])), _W))
            isplan.append(_and(planned[1], _eqc(x, planned[0])) if planned else False)
        head = a.head
        ncand = len(cands)

        def better(p, k):
            """Candidate p's key is smaller than candidate k's (ties: column order)."""
            up, uk = cands[p][0], cands[k][0]
            both_free = _and(_not(isplan[p]), _not(isplan[k]))
            if up is None:  # hover: key D*1000 + 999
                rest = _ult(d2[p], d2[k])
            elif uk is None:
                rest = _ule(d2[p], d2[k])
            else:
                less = _table_b(head, [geo.rank[h][up] < geo.rank[h][uk]
                                       for h in range(geo.n_classes)])
                if (up, uk) in geo.col_before:
                    cells = geo.col_before[up, uk]
                    less = _or(less, _or(*[_eqc(c, geo.axial[cc]) for cc in cells]))
                rest = _or(_ult(d2[p], d2[k]), _and(_eq(d2[p], d2[k]), less))
            return _or(_and(isplan[p], _not(isplan[k])), _and(both_free, rest))

        bt = {(p, k): self._name(better(p, k), "b")
              for p in range(ncand) for k in range(ncand) if p != k}

        def choose(oks):
            return [_and(oks[k], *[_not(_and(oks[p], bt[p, k])) for p in range(ncand) if p != k])
                    for k in range(ncand)]

        chosen = choose(ok[0])
        anyok = _or(*ok[0])
        if self.rescue:  # R6': rescue only when nothing is free
            any0 = self._name(anyok, "b")
            chosen1 = choose(ok[1])
            chosen = [_ite_b(any0, c0, c1) for c0, c1 in zip(chosen, chosen1, strict=True)]
            anyok = _or(any0, *ok[1])
        chosen = [self._name(ch, "b") for ch in chosen]
        g = self._violate(g, _not(anyok), voc.STUCK)
        if g is False:
            return
        best = (0, 0)
        bhead = a.head
        for k in range(ncand - 1, -1, -1):
            uk, x, _ = cands[k]
            best = _ite_c(chosen[k], x, best)
            bhead = _ite_v(chosen[k], geo.track_class[uk] if uk is not None else a.head, bhead,
                           self.hbits)
        # R5: take the cell from every peer whose not-yet-started reservation it was
        for pos, (j, kind, info) in enumerate(peers):
            del pos
            if kind == "na" or not info["started"]:
                continue
            took = _or(*[_and(chosen[k], hs_of[k].get(j, False)) for k in range(ncand)])
            b = self.air[j]
            b.displaced = _ite_b(_and(g, took, b.fly, _not(b.locked)), True, b.displaced)
        a.pend = _ite_c(g, best, a.pend)
        a.pend_ok = _ite_b(g, True, a.pend_ok)
        a.phead = _ite_v(g, bhead, a.phead, self.hbits)
        if planned:
            a.on_plan = _ite_b(g, _or(*[_and(chosen[k], isplan[k]) for k in range(ncand)]),
                               a.on_plan)
        a.locked = _ite_b(g, True, a.locked)

    # --- queries ----------------------------------------------------------------------------

    def violates(self, prop: str):
        kinds = KINDS[prop]
        cond = _or(*[_eq(self.kind, k, _KW) for k in kinds])
        if prop == "termination":  # everyone has arrived by H
            cond = _or(cond, _and(_eq(self.kind, _NONE, _KW), _not(self.all_arrived)))
        return _zb(cond)

    def mission_values(self, model: z3.ModelRef) -> list[int]:
        return [model.eval(mi, model_completion=True).as_long() for mi in self.m]


# ------------------------------------------------------------------------------------------------
# Family constraints
# ------------------------------------------------------------------------------------------------


def uniform_family(enc: Encoding, family: UniformFamily) -> list:
    """The uniform family: distinct origins in strictly increasing id order (fixed id order)."""
    table = enc.mission_table
    origins = [int(o) for o, _ in table]
    return [z3.ULT(_table(enc.m[i], origins, 8), _table(enc.m[i + 1], origins, 8))
            for i in range(enc.n - 1)]


def recovery_intruder(enc: Encoding, family: RecoveryFamily) -> list:
    """The intruder (last aircraft) of the 'opposite' rule: its origin is none of the regulars'
    and its destination faces it."""
    table = enc.mission_table
    origins = [int(o) for o, _ in table]
    k = enc.n - 1
    allowed = [idx for idx, (o, d) in enumerate(table)
               if int(d) in family._facing(int(o))]
    out = [_or(*[enc.m[k] == idx for idx in allowed])]
    oi = _table(enc.m[k], origins, 8)
    for j in range(k):
        out.append(oi != _table(enc.m[j], origins, 8))
    return out


# ------------------------------------------------------------------------------------------------
# The engine
# ------------------------------------------------------------------------------------------------


def _mission_table(configs: Configs) -> np.ndarray:
    fam = configs.family
    base = fam.regular if isinstance(fam, RecoveryFamily) else fam
    return np.array([(m.origin, m.destination) for m in base.missions], dtype=np.int64)


#: The tactic of every query: the formula is a circuit over bit-vectors, so it is simplified,
#: its definitions solved away, bit-blasted and handed to the SAT solver (measured fastest of
#: QF_BV's default, simplify+bit-blast+sat, and this).
TACTIC = ("simplify", "solve-eqs", "bit-blast", "sat")


def _solver(time_left_s: float) -> z3.Solver:
    s = z3.Then(*TACTIC).solver()
    s.set("timeout", max(1, int(time_left_s * 1000)))
    return s


def check(protocol: Protocol, configs: Configs, time_limit_s: float = 600.0,
          progress: Callable[[int], None] | None = None, skip: Collection[str] = ()
          ) -> EngineResult:
    """Decide the properties not in ``skip`` (exclusivity, termination, legality by default)
    over every configuration of ``configs`` by bounded search to the horizon.

    One encoding per (timing row, priority row); ``progress`` is called with the number of
    plays (configuration x timing x priority) each finished query covers. The verdicts and
    witnesses cover the searched properties only.
    """
    start = time.monotonic()
    deadline = start + time_limit_s
    props = [p for p in PROPERTIES if p not in skip]
    geo = geometry(protocol)
    table = _mission_table(configs)
    index = {(int(o), int(d)): k for k, (o, d) in enumerate(table.tolist())}
    verdicts = dict.fromkeys(props, Verdict.PROVED)
    witnesses: dict[str, dict | None] = dict.fromkeys(props)
    undecided: set[str] = set()
    queries = 0
    decided = 0  # (timing, priority) rows every open property was decided on
    rec = isinstance(configs.family, RecoveryFamily)
    rows = [(w, r) for w in range(configs.attempts.shape[0])
            for r in range(configs.ranks.shape[0])]
    for w, r in rows:
        open_props = [p for p in props if verdicts[p] != Verdict.COUNTEREXAMPLE]
        if not open_props:
            break
        if time.monotonic() >= deadline:
            undecided.update(open_props)
            continue
        if rec:
            found, n_q, timed_out = _check_rec(protocol, configs, geo, table, index, w, r,
                                               open_props, deadline, progress)
        else:
            found, n_q, timed_out = _check_uniform(protocol, configs, geo, table, index, w, r,
                                                   open_props, deadline)
            if progress and not timed_out:
                progress(configs.count)
        queries += n_q
        for prop, wit in found.items():
            verdicts[prop] = Verdict.COUNTEREXAMPLE
            witnesses[prop] = wit
        undecided.update(timed_out)
        decided += not timed_out
    for p in undecided:
        if verdicts[p] != Verdict.COUNTEREXAMPLE:
            verdicts[p] = Verdict.UNKNOWN
    how = ("one query per regular triple (its missions and plans fixed; a fresh solver each), "
           "intruder mission symbolic" if rec else "all configurations symbolic in each query")
    detail = (f"{', '.join(props)}: {queries} BMC queries to H={protocol.ticks.h} ticks, "
              f"{decided} of {len(rows)} (timing, priority) rows decided; {how}"
              + ("; time limit reached" if undecided else "")) if props else ""
    return EngineResult("z3", verdicts, witnesses, queries, time.monotonic() - start, detail)


def _witness(enc: Encoding, model, table, w, r) -> dict:
    ms = enc.mission_values(model)
    return {"missions": [[int(table[m][0]), int(table[m][1])] for m in ms],
            "timing": w, "priority": r}


def _selection(enc: Encoding, rows, index, cols) -> object:
    """The mission vector is one of ``rows`` (restricted to aircraft ``cols``)."""
    return _or(*[_and(*[enc.m[i] == index[int(o), int(d)]
                        for i, (o, d) in zip(cols, row[cols], strict=True)]) for row in rows])


def encoding(protocol: Protocol, configs: Configs, w: int, r: int,
             geo: Geometry | None = None) -> tuple[Encoding, list]:
    """The encoding of timing row ``w`` and priority row ``r`` with its family constraint."""
    geo = geo or geometry(protocol)
    table = _mission_table(configs)
    plan_len = configs.plans.shape[2] if configs.plans is not None else 0
    enc = Encoding(protocol, geo, table, configs.attempts[w], configs.is_intruder,
                   configs.ranks[r], plan_len=plan_len)
    fam = configs.family
    cons = list(enc.constraints)
    cons += recovery_intruder(enc, fam) if isinstance(fam, RecoveryFamily) else \
        uniform_family(enc, fam)
    return enc, cons


def _check_uniform(protocol, configs, geo, table, index, w, r, props, deadline):
    enc, cons = encoding(protocol, configs, w, r, geo)
    if configs.count < configs.family.count:  # a selection of the family
        cons.append(_zb(_selection(enc, configs.missions, index, list(range(enc.n)))))
    return _ask(cons, enc, table, w, r, props, deadline)


def _ask(cons, enc, table, w, r, props, deadline):
    """One query for any open property, then one per remaining property once one is found.

    Each query is a fresh (non-incremental) solver: Z3's incremental core skips the
    preprocessing that makes these circuits tractable."""
    found: dict[str, dict] = {}
    timed_out: list[str] = []
    n_q = 0
    open_props = list(props)
    while open_props:
        left = deadline - time.monotonic()
        if left <= 0:
            timed_out.extend(open_props)
            break
        s = _solver(left)
        s.add(*cons)
        s.add(z3.Or([enc.violates(p) for p in open_props]))
        res = s.check()
        n_q += 1
        if res == z3.unsat:
            break
        if res == z3.unknown:
            timed_out.extend(open_props)
            break
        model = s.model()
        hit = [p for p in open_props
               if z3.is_true(model.eval(enc.violates(p), model_completion=True))]
        assert hit, "a model of the query violates none of the open properties"
        for p in hit:
            found[p] = _witness(enc, model, table, w, r)
            open_props.remove(p)
    return found, n_q, timed_out


def _check_rec(protocol, configs, geo, table, index, w, r, props, deadline, progress):
    """collab_rec: one query per regular triple, its missions and strategic plans fixed, the
    intruder's mission symbolic (the plans are solver outputs, not a closed form)."""
    plans = configs.plans
    n_plan = plans.shape[2]
    enc, cons = encoding(protocol, configs, w, r, geo)
    n_reg = enc.n - 1

    def plan_cell(i, st, cell):
        if cell < 0:
            return z3.Not(enc.plan_ok[i][st])
        ax = geo.axial[cell]
        return z3.And(enc.plan_ok[i][st], enc.plan[i][st][0] == ax[0],
                      enc.plan[i][st][1] == ax[1])

    groups: dict[tuple, list[int]] = {}
    for row in range(configs.count):
        key = tuple(int(x) for x in configs.missions[row, :n_reg].ravel())
        groups.setdefault(key, []).append(row)
    per = configs.family._per_triple
    found: dict[str, dict] = {}
    timed_out: list[str] = []
    n_q = 0
    open_props = list(props)
    for rows in groups.values():
        if not open_props:
            break
        base = rows[0]
        fixed = [enc.m[i] == index[o, d]
                 for i, (o, d) in enumerate(configs.missions[base, :n_reg].tolist())]
        fixed += [plan_cell(i, st, int(plans[base, i, st]))
                  for i in range(n_reg) for st in range(n_plan)]
        if len(rows) < per:  # a selection of this triple's intruder missions
            fixed.append(_zb(_selection(enc, configs.missions[rows], index, [n_reg])))
        f, nq, to = _ask(cons + fixed, enc, table, w, r, open_props, deadline)
        n_q += nq
        for p, wit in f.items():
            found[p] = wit
            open_props.remove(p)
        if to:
            timed_out.extend(to)
            break
        if progress:
            progress(len(rows))
    return found, n_q, timed_out


def first_violation(protocol: Protocol, configs: Configs, s: int, w: int, r: int,
                    built: tuple[Encoding, list] | None = None) -> int:
    """The encoding's answer for one play: the kind of its first violation (``OK`` if
    none), by solving with configuration ``s`` fixed — the per-configuration cross-check."""
    geo = geometry(protocol)
    table = _mission_table(configs)
    index = {(int(o), int(d)): k for k, (o, d) in enumerate(table.tolist())}
    enc, cons = built or encoding(protocol, configs, w, r, geo)
    fixed = [enc.m[i] == index[int(o), int(d)]
             for i, (o, d) in enumerate(configs.missions[s].tolist())]
    if configs.plans is not None:
        for i in range(enc.n):
            for st in range(enc.plan_len):
                cell = int(configs.plans[s, i, st])
                if cell < 0:
                    fixed.append(z3.Not(enc.plan_ok[i][st]))
                else:
                    ax = geo.axial[cell]
                    fixed += [enc.plan_ok[i][st], enc.plan[i][st][0] == ax[0],
                              enc.plan[i][st][1] == ax[1]]
    solver = _solver(600.0)
    solver.add(*cons, *fixed)
    if solver.check() != z3.sat:
        raise RuntimeError("the encoding has no play for a configuration of the family")
    model = solver.model()
    kind = model.eval(_bv(enc.kind, _KW), model_completion=True).as_long()
    if kind == _NONE:
        arrived = z3.is_true(model.eval(_zb(enc.all_arrived), model_completion=True))
        return OK if arrived else -2  # -2: ended without a violation, someone not arrived
    return kind
