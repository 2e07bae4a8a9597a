"""The CP-SAT engine: bounded model checking of the Collaborative protocol over a whole family.

An independent second semantics of :mod:`aamverify.collaborative.explicit.semantics` (it reads only
the lattice tables, never the kernel's code paths): one CP-SAT model per (timing row, priority row)
whose unknowns are the configuration's missions, constrained to the family; the protocol's
deterministic execution up to the horizon is a circuit of guarded updates over one-hot state; "the
first violation of the play is of kind P" is a constraint. INFEASIBLE proves that no configuration
of the family violates P first within H under that row; a solution is a witness.

Why the unrolling is static. For a fixed timing row, aircraft ``i`` acts only at the ticks
``base_i + s·Q`` (``s`` = 0…H; a regular's base is its departure tick, the intruder's is its first
attempt, and every attempt of the retry schedule lies on that grid), and events at one tick are
taken in priority order (R2). So the sequence of *possible* events — (tick, aircraft, slot) —
is known before the configuration is; each is guarded by the aircraft's dynamic status. The
tick of an aircraft's last event, which the kernel keeps as ``cur_t``, is static too, and so is
every interval-overlap test of R3–R8. An aircraft that arrived holds its destination for one cell
time and is then "gone" (no later test can see it: every later request starts after that time).

State of aircraft ``i`` (one-hot categorical values, ``-1`` = none): status (not appeared,
flying, arrived, gone), ``cur``, ``prev``, ``pend`` (the reserved next cell), heading and
reserved heading (ids into the table of every heading that occurs), whether the reserved move
is to a neighbour (for R7's monitor), and whether it still keeps to its strategic plan (R4).

Rules (the kernel's names): R1/R7 the monitor at every entry (legality, then cell/edge clash);
R2 the static event order; R3 a regular that has not appeared holds its origin from its
departure; R4 the candidate preference (plan first, then distance to the destination, then the
smaller turn, right before left); R5 pre-emption of lower-priority reservations (faithful file);
R6 hovering as last resort (mutant); R6' rescue; R8 the intruder waiting at entry; R9 the
termination bound. The preference order is channelled into Booleans ``less[k][k']`` (candidate
k strictly preferred to k') over integer keys computed with ``AddElement`` from the heading and
the per-aircraft distance-to-destination table.

The progress variant's rules R10 (guard) and R11 (push with backtracking) are not encoded here:
for a file that turns them on, ``prove`` reports this search UNKNOWN and decides nothing by it.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Collection
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from ortools.sat.python import cp_model

from aamverify.collaborative.configs import Configs
from aamverify.collaborative.lattice import bearing_table, tables
from aamverify.collaborative.protocol import Protocol
from aamverify.collaborative.result import EngineResult
from aamverify.collaborative.vocabulary import ARRIVED, FLYING, PROPERTIES, WAITING
from aamverify.scenarios import UniformFamily
from aamverify.verdict import Verdict

__all__ = ["check", "family_model", "first_violation"]

#: Statuses of an aircraft: the vocabulary's phases, and gone (its destination hold is over).
NA, FLY, ARR, GONE = WAITING, FLYING, ARRIVED, 3
SMALL_GROUP = 64


# ----------------------------------------------------------------------------------------------
# A small Boolean circuit layer over CP-SAT with constant folding and structural hashing.
# ----------------------------------------------------------------------------------------------


class _Cat:
    """A one-hot categorical value: ``lits[v]`` holds exactly when the value is ``v``."""

    __slots__ = ("lits", "uid")
    _next = 0

    def __init__(self, lits: dict):
        self.lits = {v: lit for v, lit in lits.items() if lit is not False}
        _Cat._next += 1
        self.uid = _Cat._next

    def get(self, v):
        return self.lits.get(v, False)

    def const(self):
        """The value if it is a constant, else None."""
        if len(self.lits) == 1:
            (v, lit), = self.lits.items()
            if lit is True:
                return v
        return None


class _Circuit:
    def __init__(self) -> None:
        self.m = cp_model.CpModel()
        self._gates: dict = {}
        self._eq: dict = {}
        self._ints: dict = {}

    # literals are True, False or CP-SAT literals
    def new(self):
        return self.m.new_bool_var("")

    @staticmethod
    def neg(a):
        if a is True:
            return False
        if a is False:
            return True
        return ~a

    def and_(self, *lits):
        out: dict[int, object] = {}
        for a in lits:
            if a is False:
                return False
            if a is True:
                continue
            idx = a.index
            if ~idx in out:
                return False
            out[idx] = a
        if not out:
            return True
        if len(out) == 1:
            return next(iter(out.values()))
        key = tuple(sorted(out))
        g = self._gates.get(key)
        if g is None:
            g = self.new()
            xs: list[Any] = list(out.values())
            self.m.add_bool_and(xs).only_enforce_if(g)
            self.m.add_bool_or([~x for x in xs] + [g])
            self._gates[key] = g
        return g

    def or_(self, *lits):
        return self.neg(self.and_(*[self.neg(a) for a in lits]))

    def cat(self, lits: dict) -> _Cat:
        return _Cat(lits)

    def const(self, v) -> _Cat:
        return _Cat({v: True})

    def eq(self, a: _Cat, b: _Cat):
        """a == b."""
        if a.uid > b.uid:
            a, b = b, a
        key = (a.uid, b.uid)
        r = self._eq.get(key)
        if r is None:
            r = self.or_(*[self.and_(lit, b.get(v)) for v, lit in a.lits.items() if v in b.lits])
            self._eq[key] = r
        return r

    def is_(self, a: _Cat, v):
        return a.get(v)

    def ite(self, c, a: _Cat, b: _Cat) -> _Cat:
        if c is True:
            return a
        if c is False or a is b:
            return b
        nc = self.neg(c)
        vals = set(a.lits) | set(b.lits)
        return _Cat({v: self.or_(self.and_(c, a.get(v)), self.and_(nc, b.get(v))) for v in vals})

    def ite_lit(self, c, a, b):
        if c is True:
            return a
        if c is False:
            return b
        return self.or_(self.and_(c, a), self.and_(self.neg(c), b))

    def map(self, a: _Cat, f) -> _Cat:
        groups: dict = {}
        for v, lit in a.lits.items():
            groups.setdefault(f(v), []).append(lit)
        return _Cat({w: self.or_(*ls) for w, ls in groups.items()})

    def where(self, a: _Cat, pred):
        return self.or_(*[lit for v, lit in a.lits.items() if pred(v)])

    def linear(self, a: _Cat, weight) -> cp_model.LinearExpr | int:
        """sum_v weight(v)·[a = v] (a linear expression over the one-hot literals)."""
        const = 0
        terms = []
        for v, lit in a.lits.items():
            w = int(weight(v))
            if lit is True:
                const += w
            elif w:
                terms.append(w * lit)
        return sum(terms, const) if terms else const

    def int_of(self, a: _Cat, lo: int, hi: int):
        """An integer variable equal to the (non-negative) value of ``a``; 0 when ``a`` is none."""
        c = a.const()
        if c is not None:
            return max(c, 0)
        r = self._ints.get(a.uid)
        if r is None:
            r = self.m.new_int_var(lo, hi, "")
            self.m.add(r == self.linear(a, lambda v: max(v, 0)))
            self._ints[a.uid] = r
        return r


# ----------------------------------------------------------------------------------------------
# Static data of one query.
# ----------------------------------------------------------------------------------------------


@dataclass
class _Static:
    q: int
    horizon: int  # ticks
    preempt: bool
    notify: bool
    edge: bool
    early: int
    leave: bool
    hover: bool
    waits: bool
    rescue: bool
    cand: np.ndarray
    track_id: np.ndarray  # (cells, K) heading id of each candidate move
    dist: np.ndarray
    inside: np.ndarray
    head_values: list[float]
    key_rank: dict  # (dist, heading id, track id) -> rank of R4's float key; (d, -1, -1) hover
    max_d: int
    n_keys: int


def _turn(heading: float, track: float) -> float:
    return 180.0 - ((180.0 - (track - heading)) % 360.0)


def _static(protocol: Protocol, bearings: np.ndarray) -> _Static:
    r, t = protocol.rules, protocol.ticks
    tb = tables(protocol.model.airspace.radius, r.candidates)
    n_cells, k = tb.candidates.shape
    values: dict[float, int] = {}

    def hid(x: float) -> int:
        x = float(x)
        if x not in values:
            values[x] = len(values)
        return values[x]

    track_id = np.full((n_cells, k), -1, dtype=np.int64)
    for c in range(n_cells):
        for j in range(k):
            if tb.candidates[c, j] >= 0:
                track_id[c, j] = hid(tb.headings[c, j])
    for a in range(n_cells):
        for b in range(n_cells):
            if a != b:
                hid(bearings[a, b])
    heads = list(values)
    # R4's key exactly as the kernel computes it in floating point:
    # dist·1000 + |turn|·2 + (1 if left), a hover dist·1000 + 999; the integer key is the rank
    # of the float among every key that can occur, so ties (equal floats) stay ties.
    max_d = int(tb.distance.max())
    fkeys = {}
    for d in range(max_d + 1):
        fkeys[d, -1, -1] = d * 1000.0 + 999.0
        for hi, h in enumerate(heads):
            for ti, tr in enumerate(heads):
                turn = _turn(h, tr)
                fkeys[d, hi, ti] = d * 1000.0 + abs(turn) * 2.0 + (1.0 if turn < 0 else 0.0)
    order = {v: i for i, v in enumerate(sorted(set(fkeys.values())))}
    key_rank = {k: order[v] for k, v in fkeys.items()}
    return _Static(t.q, t.h, r.preemption, r.notify_preempted, r.edge_reservations, t.e,
                   r.may_leave_lattice,
                   r.may_hover, r.intruder_waits, r.rescue, tb.candidates, track_id,
                   tb.distance.astype(np.int64), tb.inside, heads, key_rank, max_d,
                   len(order))


def _overlap(a0: int, a1: int, b0: int, b1: int) -> bool:
    return a0 < b1 and b0 < a1


# ----------------------------------------------------------------------------------------------
# The unrolled execution.
# ----------------------------------------------------------------------------------------------


@dataclass
class _Air:
    """Dynamic state of one aircraft (categoricals over cells / heading ids / statuses)."""

    status: _Cat
    cur: _Cat
    prev: _Cat
    pend: _Cat
    head: _Cat
    phead: _Cat
    legal: object  # the reserved move is to a neighbour (R7)
    on_plan: object
    curt: int = -10**6  # tick of the last processed slot (static)
    slot: int = -1  # last processed slot (static) = moves made, for the plan index


@dataclass
class _Mission:
    origin: _Cat
    dest: _Cat
    head0: _Cat
    dist_to: list  # per cell: linear expression (or int) dist(cell, dest)
    intruder: bool
    base: int  # tick of slot 0
    schedule: tuple[int, ...]  # the intruder's attempt ticks
    plan: tuple[int, ...] | None


@dataclass
class _Query:
    """The model of one (timing row, priority row) and the literals to read a witness from."""

    circuit: _Circuit
    mission_bools: list  # per aircraft: {(o, d): literal}
    firsts: list = field(default_factory=list)  # (property, literal) per possible first violation


class _Unroller:
    def __init__(self, cx: _Circuit, st: _Static, ms: list[_Mission], rank: np.ndarray):
        self.c, self.s, self.ms, self.rank = cx, st, ms, [int(x) for x in rank]
        self.n = len(ms)
        self.n_cells = st.cand.shape[0]
        self.firsts: list = []
        self.alive = True

    # -- helpers ---------------------------------------------------------------------------
    def _cell_int(self, a: _Cat):
        return self.c.int_of(a, 0, self.n_cells - 1)

    def _head_int(self, a: _Cat):
        return self.c.int_of(a, 0, len(self.s.head_values) - 1)

    def _event(self, checks: list[tuple[str, object]]) -> None:
        """Record one event's ordered violation checks (the kernel returns at the first)."""
        c = self.c
        before = False
        for prop, lit in checks:
            first = c.and_(self.alive, c.neg(before), lit)
            if first is not False:
                self.firsts.append((prop, first))
            before = c.or_(before, lit)
        self.alive = c.and_(self.alive, c.neg(before))

    # -- R1/R7: the monitor ----------------------------------------------------------------
    def _monitor(self, air: list[_Air], i: int, cell: _Cat, frm: _Cat | None, now: int,
                 legal) -> tuple[object, object]:
        """(legality violation, exclusivity violation) at i entering ``cell`` from ``frm``."""
        c, s = self.c, self.s
        illegal = c.neg(legal) if frm is not None else False
        left = c.where(cell, lambda v: v >= 0 and s.inside[v] == 0)
        clash = []
        for j in range(self.n):
            if j == i:
                continue
            a = air[j]
            if now < a.curt + s.q:
                clash.append(c.eq(a.cur, cell))  # CELL_CLASH
            if frm is not None and a.curt == now:
                clash.append(c.and_(c.eq(a.cur, frm), c.eq(a.prev, cell)))  # EDGE_CLASH
        return c.or_(illegal, left), c.or_(*clash)

    # -- R4-R6: one reservation --------------------------------------------------------------
    def _decide(self, air: list[_Air], i: int, now: int, t_req: int, locked: dict):
        """Aircraft i reserves its next cell for [t_req, t_req + Q).

        Returns (ok, pend, phead, legal, on_plan, displaced) where ``displaced[j]`` holds when
        j's reservation is taken (R5 / R6')."""
        c, s, q = self.c, self.s, self.s.q
        me, mi = air[i], self.ms[i]
        cur = me.cur
        step = me.slot
        planned = -1
        if mi.plan is not None and step + 1 < len(mi.plan):
            planned = mi.plan[step + 1]
        n_k = s.cand.shape[1]
        cands = []  # (x cat, track cat, legal lit, valid lit, is_hover)
        for k in range(n_k):
            xs: dict = {}
            tr: dict = {}
            legal = []
            for v, lit in cur.lits.items():
                if v < 0:
                    continue
                x = int(s.cand[v, k])
                if x < 0 or (s.inside[x] == 0 and not s.leave):
                    continue
                xs.setdefault(x, []).append(lit)
                tr.setdefault(int(s.track_id[v, k]), []).append(lit)
                if s.dist[v, x] == 1:
                    legal.append(lit)
            x_cat = _Cat({x: c.or_(*ls) for x, ls in xs.items()})
            t_cat = _Cat({h: c.or_(*ls) for h, ls in tr.items()})
            cands.append((x_cat, t_cat, c.or_(*legal), c.or_(*x_cat.lits.values()), False))
        if s.hover:  # R6 mutant: hovering is the last resort
            x_cat = _Cat({v: lit for v, lit in cur.lits.items() if v >= 0})
            cands.append((x_cat, me.head, False, c.or_(*x_cat.lits.values()), True))
        big = len(cands)
        # blocked[m][k]: candidate k is unavailable in mode m (0 normal, 1 rescue)
        blocked: list[list] = [[], []]
        hits = []  # per k: {j: lit} the reservation of j that choosing k takes (R5, R6')
        for x_cat, _, _, _, _ in cands:
            hard, soft0, soft1 = [], [], []
            hk = {}
            for j in range(self.n):
                if j == i:
                    continue
                a, mj = air[j], self.ms[j]
                st_na = a.status.get(NA)
                if not mj.intruder and st_na is not False and _overlap(
                        t_req, t_req + q, mj.base, mj.base + q - s.early):
                    # R3: a regular not yet appeared holds its origin from its departure tick
                    hard.append(c.and_(st_na, c.eq(mj.origin, x_cat)))
                if _overlap(t_req, t_req + q, a.curt, a.curt + q - s.early):
                    hard.append(c.eq(a.cur, x_cat))  # the cell j holds
                hit = False
                if _overlap(t_req, t_req + q, a.curt + q, a.curt + 2 * q - s.early):
                    hit = c.eq(a.pend, x_cat)  # the cell j reserved
                swap = False
                if s.edge and a.curt + q == t_req:  # the edge j reserved, the other way
                    swap = c.and_(c.eq(a.pend, cur), c.eq(a.cur, x_cat))
                take = c.or_(hit, swap)
                if take is False:
                    continue
                # not yet started and j has not decided in this round
                unlocked = c.neg(locked.get(j, False)) if a.curt + q > now else False
                # R5: pre-emptable when lower priority (faithful file)
                exempt0 = unlocked if (s.preempt and self.rank[j] > self.rank[i]) else False
                soft0.append(c.and_(take, c.neg(exempt0)))
                soft1.append(c.and_(take, c.neg(unlocked)))  # R6': any such reservation
                hk[j] = c.and_(take, unlocked)
            blocked[0].append(c.or_(*hard, *soft0))
            blocked[1].append(c.or_(*hard, *soft1))
            hits.append(hk)
        # R4: the preference keys, channelled into less[k][k'].
        keys: list[Any] = []
        m = c.m
        for k, (x_cat, t_cat, _, valid, is_hover) in enumerate(cands):
            if valid is False:
                keys.append(None)
                continue
            d = m.new_int_var(0, s.max_d, "")
            m.add_element(self._cell_int(cur if is_hover else x_cat), mi.dist_to, d)
            if is_hover:
                pairs = [((-1, -1), True)]
            else:
                pairs = [((h, tr), c.and_(hl, tl)) for h, hl in me.head.lits.items()
                         for tr, tl in t_cat.lits.items()]
                pairs = [(pr, lit) for pr, lit in pairs if lit is not False]
            p_idx = c.linear(_Cat({pi: lit for pi, (_, lit) in enumerate(pairs)}), lambda v: v)
            # (a heading of -1 only occurs in unreachable worlds: flying implies a reservation)
            table = [s.key_rank.get((dd, pr[0], pr[1]), 0) for dd in range(s.max_d + 1)
                     for pr, _ in pairs]
            rank = m.new_int_var(0, s.n_keys - 1, "")
            m.add_element(d * len(pairs) + p_idx, table, rank)
            plan_k = c.and_(me.on_plan, x_cat.get(planned)) if planned >= 0 else False
            key = m.new_int_var(-big, s.n_keys * big + big, "")
            normal = key == rank * big + k
            if plan_k is False:
                m.add(normal)
            else:
                m.add(normal).only_enforce_if(c.neg(plan_k))
                m.add(key == -big + k).only_enforce_if(plan_k)
            keys.append((key, plan_k))
        less = {}
        for k in range(big):
            for k2 in range(k + 1, big):
                if keys[k] is None or keys[k2] is None:
                    continue
                b = c.new()
                m.add(keys[k][0] < keys[k2][0]).only_enforce_if(b)
                m.add(keys[k][0] > keys[k2][0]).only_enforce_if(~b)
                less[k, k2] = b
                less[k2, k] = ~b

        def choose(blk):
            ok = [c.and_(cands[k][3], c.neg(blk[k])) for k in range(big)]
            chosen = []
            for k in range(big):
                if ok[k] is False:
                    chosen.append(False)
                    continue
                terms = [ok[k]]
                for k2 in range(big):
                    if k2 != k and ok[k2] is not False:
                        terms.append(c.or_(c.neg(ok[k2]), less[k, k2]))
                chosen.append(c.and_(*terms))
            return c.or_(*ok), chosen

        any0, ch0 = choose(blocked[0])
        if s.rescue:  # R6': rescue: any not-yet-started, unlocked reservation
            any1, ch1 = choose(blocked[1])
            chosen = [c.ite_lit(any0, ch0[k], ch1[k]) for k in range(big)]
            ok = c.or_(any0, any1)
        else:
            chosen, ok = ch0, any0
        pend_l: dict = {}
        phead_l: dict = {}
        for k, (x_cat, t_cat, _, _, _) in enumerate(cands):
            for v, lit in x_cat.lits.items():
                pend_l.setdefault(v, []).append(c.and_(chosen[k], lit))
            for h, lit in t_cat.lits.items():
                phead_l.setdefault(h, []).append(c.and_(chosen[k], lit))
        pend = _Cat({v: c.or_(*ls) for v, ls in pend_l.items()})
        phead = _Cat({v: c.or_(*ls) for v, ls in phead_l.items()})
        legal = c.or_(*[c.and_(chosen[k], cands[k][2]) for k in range(big)])
        on_plan = c.or_(*[c.and_(chosen[k], cands[k][0].get(planned)) for k in range(big)]) \
            if planned >= 0 else False
        on_plan = c.and_(on_plan, me.on_plan)
        displaced: dict[int, Any] = {}
        for k in range(big):
            for j, lit in hits[k].items():
                displaced.setdefault(j, []).append(c.and_(chosen[k], lit))
        displaced = {j: c.or_(*ls) for j, ls in displaced.items()}
        return ok, pend, phead, legal, on_plan, displaced

    def _reserve(self, air: list[_Air], i: int, now: int, act) -> list[tuple[str, object]]:
        """R4-R5 for the mover i, then every displaced aircraft re-negotiates, highest priority
        first, each at most once per round. Updates ``air`` under ``act``; returns the checks."""
        c, q = self.c, self.s.q
        ok, pend, phead, legal, on_plan, disp = self._decide(air, i, now, now + q, {})
        checks = [("termination", c.and_(act, c.neg(ok)))]  # STUCK
        a = air[i]
        air[i] = _Air(a.status, a.cur, a.prev, c.ite(act, pend, a.pend),
                      a.head, c.ite(act, phead, a.phead), c.ite_lit(act, legal, a.legal),
                      c.ite_lit(act, on_plan, a.on_plan), a.curt, a.slot)
        displaced = {j: c.and_(act, lit) for j, lit in disp.items()}
        locked = {i: True}
        if not self.s.notify:
            return checks  # mutant: the displaced aircraft is never told (keeps its pend)
        for _ in range(self.n - 1):
            if all(v is False for v in displaced.values()):
                break
            order = sorted(displaced, key=lambda j: self.rank[j])
            sel = {}
            higher: list[Any] = []
            for j in order:
                sel[j] = c.and_(displaced[j], *[c.neg(h) for h in higher])
                higher.append(displaced[j])
            new_air = list(air)
            new_disp = {j: c.and_(v, c.neg(sel[j])) for j, v in displaced.items()}
            for j in order:
                if sel[j] is False:
                    continue
                b = air[j]
                cleared = _Air(b.status, b.cur, b.prev, c.const(-1), b.head, b.phead, b.legal,
                               b.on_plan, b.curt, b.slot)
                view = list(air)
                view[j] = cleared
                ok, pend, phead, legal, on_plan, disp = self._decide(view, j, now, b.curt + q,
                                                                     locked)
                checks.append(("termination", c.and_(sel[j], c.neg(ok))))
                new_air[j] = _Air(b.status, b.cur, b.prev, c.ite(sel[j], pend, b.pend), b.head,
                                  c.ite(sel[j], phead, b.phead),
                                  c.ite_lit(sel[j], legal, b.legal),
                                  c.ite_lit(sel[j], on_plan, b.on_plan), b.curt, b.slot)
                for j2, lit in disp.items():
                    new_disp[j2] = c.or_(new_disp.get(j2, False), c.and_(sel[j], lit))
            for j in order:
                locked[j] = c.or_(locked.get(j, False), sel[j])
            air[:] = new_air
            displaced = new_disp
        return checks

    # -- the events --------------------------------------------------------------------------
    def run(self) -> None:
        c, s = self.c, self.s
        q, n = s.q, self.n
        air = [_Air(c.const(NA), c.const(-1), c.const(-1), c.const(-1), self.ms[i].head0,
                    c.const(-1), False, bool(self.ms[i].plan))
               for i in range(n)]
        events = []
        for i, mi in enumerate(self.ms):
            for slot in range(s.horizon // q + 2):
                events.append((mi.base + slot * q, self.rank[i], i, slot))
        events.sort()
        for now, _, i, slot in events:
            mi, a = self.ms[i], air[i]
            first = mi.base
            # an aircraft that arrived has held its destination for one cell time: gone (it can
            # block nothing from now on)
            gone = a.status.get(ARR)
            status = c.ite(gone, c.const(GONE), a.status) if gone is not False else a.status
            cur = c.ite(gone, c.const(-1), a.cur) if gone is not False else a.cur
            a = _Air(status, cur, a.prev, a.pend, a.head, a.phead, a.legal, a.on_plan, now, slot)
            na, fly = status.get(NA), status.get(FLY)
            checks: list[tuple[str, object]] = []
            if na is not False and (not mi.intruder or now in mi.schedule):
                # R8: entry; the intruder waits while its entry cell is taken.
                taken = False
                if mi.intruder and s.waits:
                    terms = []
                    for j in range(n):
                        if j == i:
                            continue
                        b = air[j]
                        if _overlap(now, now + q, b.curt, b.curt + q - s.early):
                            terms.append(c.eq(b.cur, mi.origin))
                        if _overlap(now, now + q, b.curt + q, b.curt + 2 * q - s.early):
                            terms.append(c.eq(b.pend, mi.origin))
                    taken = c.or_(*terms)
                wait = c.and_(na, taken)
                if wait is not False:
                    nxt = [t for t in mi.schedule if t > now]
                    if not nxt or nxt[0] - first >= s.horizon:
                        checks.append(("termination", wait))  # LATE while waiting
                enter = c.and_(na, c.neg(taken))
                leg, exc = self._monitor(air, i, mi.origin, None, now, True)
                checks.append(("legality", c.and_(enter, leg)))
                checks.append(("exclusivity", c.and_(enter, exc)))
                a = _Air(c.ite(enter, c.const(FLY), a.status), c.ite(enter, mi.origin, a.cur),
                         c.ite(enter, c.const(-1), a.prev), a.pend, a.head, a.phead, a.legal,
                         a.on_plan, now, slot)
                if now - first >= s.horizon:
                    checks.append(("termination", enter))  # R9
                air[i] = a
                checks += self._reserve(air, i, now, enter)
                a = air[i]
                self._event(checks)
                checks = []
            if fly is not False and slot >= 1:
                # a move into the reserved cell, then arrival or the next reservation
                nxt_cell = a.pend
                leg, exc = self._monitor(air, i, nxt_cell, a.cur, now, a.legal)
                checks.append(("legality", c.and_(fly, leg)))
                checks.append(("exclusivity", c.and_(fly, exc)))
                arrive = c.and_(fly, c.eq(nxt_cell, mi.dest))
                moving = c.and_(fly, c.neg(arrive))
                a = _Air(c.ite(arrive, c.const(ARR), a.status), c.ite(fly, nxt_cell, a.cur),
                         c.ite(fly, a.cur, a.prev), c.ite(fly, c.const(-1), a.pend),
                         c.ite(fly, a.phead, a.head), a.phead, a.legal, a.on_plan, now, slot)
                if now - first >= s.horizon:
                    checks.append(("termination", moving))  # R9: LATE
                air[i] = a
                checks += self._reserve(air, i, now, moving)
                self._event(checks)
            else:
                air[i] = a

# ----------------------------------------------------------------------------------------------
# The configuration unknowns, constrained to the family.
# ----------------------------------------------------------------------------------------------


def _mission_vars(cx: _Circuit, st: _Static, bearings: np.ndarray, pairs: list[tuple[int, int]],
                  name: str) -> tuple[dict, cp_model.IntVar | int, cp_model.IntVar | int, _Cat,
                                      _Cat, _Cat, list]:
    """One aircraft's mission among ``pairs``: one-hot literals and the (origin, destination)
    integers tied to them by the mission table (``AddAllowedAssignments``)."""
    m = cx.m
    if len(pairs) == 1:
        (o, d), = pairs
        bools: dict[tuple[int, int], Any] = {(o, d): True}
        o_int: cp_model.IntVar | int = o
        d_int: cp_model.IntVar | int = d
    else:
        bools = {p: m.new_bool_var(f"{name}_{p[0]}_{p[1]}") for p in pairs}
        m.add_exactly_one(list(bools.values()))
        k_int = m.new_int_var(0, len(pairs) - 1, f"{name}_mission")
        m.add(k_int == sum(k * b for k, b in enumerate(bools.values())))
        n_cells = st.cand.shape[0]
        o_int = m.new_int_var(0, n_cells - 1, f"{name}_origin")
        d_int = m.new_int_var(0, n_cells - 1, f"{name}_dest")
        m.add_allowed_assignments([k_int, o_int, d_int],
                                  [(k, o, d) for k, (o, d) in enumerate(pairs)])
    hid = {h: i for i, h in enumerate(st.head_values)}
    cat = cx.map(_Cat(bools), lambda p: p)
    origin = cx.map(cat, lambda p: p[0])
    dest = cx.map(cat, lambda p: p[1])
    head0 = cx.map(cat, lambda p: hid[float(bearings[p[0], p[1]])])
    dist_to = [cx.linear(dest, lambda d, x=x: st.dist[x, d]) for x in range(st.cand.shape[0])]
    return bools, o_int, d_int, origin, dest, head0, dist_to


def _family_constraint(cx: _Circuit, st: _Static, configs: Configs, bearings: np.ndarray,
                       rows: np.ndarray | None = None):
    """Mission unknowns of every aircraft, constrained to exactly the configurations of
    ``configs`` (or its rows ``rows``). Returns per aircraft (bools, origin, dest, head0,
    dist_to)."""
    missions = configs.missions if rows is None else configs.missions[rows]
    n = missions.shape[1]
    fam = configs.family
    full = (rows is None and isinstance(fam, UniformFamily)
            and configs.count == fam.count)
    out = []
    ints = []
    for i in range(n):
        pairs = sorted({(int(o), int(d)) for o, d in missions[:, i, :]})
        b, o_int, d_int, origin, dest, head0, dist_to = _mission_vars(cx, st, bearings, pairs,
                                                                      f"a{i}")
        out.append((b, origin, dest, head0, dist_to))
        ints.append((o_int, d_int))
    if full:
        # the uniform family: distinct origins in strictly increasing cell-id order, each
        # (origin, destination) one of the family's missions (the per-aircraft tables above)
        for i in range(n - 1):
            cx.m.add(ints[i][0] < ints[i + 1][0])
    elif len(missions) > 1:
        flat = [v for pair in ints for v in pair]
        cx.m.add_allowed_assignments(
            flat, sorted({tuple(int(x) for x in row.ravel()) for row in missions}))
    return out


# ----------------------------------------------------------------------------------------------
# Queries.
# ----------------------------------------------------------------------------------------------


def _build(protocol: Protocol, st: _Static, configs: Configs, bearings: np.ndarray, w: int,
           r: int, rows: np.ndarray | None = None) -> tuple[_Circuit, list, dict]:
    """The model of timing row ``w`` and priority row ``r`` over the configurations ``rows``
    (all by default; for collab_rec a group sharing the regulars' missions and plans)."""
    cx = _Circuit()
    fam = _family_constraint(cx, st, configs, bearings, rows)
    att = configs.attempts[w]
    n = att.shape[0]
    ms = []
    for i in range(n):
        b, origin, dest, head0, dist_to = fam[i]
        sched = tuple(int(x) for x in att[i] if x >= 0)
        base = sched[0]
        intr = bool(configs.is_intruder[i])
        if intr and any((t - base) % st.q for t in sched):
            raise ValueError("intruder attempts off its phase grid are not supported")
        plan = None
        if configs.plans is not None:
            sel = configs.plans if rows is None else configs.plans[rows]
            rowset = {tuple(int(x) for x in p[i]) for p in sel}
            if len(rowset) != 1:
                raise ValueError("plans must be shared by the configurations of one query")
            row = rowset.pop()
            if row[0] >= 0:
                plan = row
        ms.append(_Mission(origin, dest, head0, dist_to, intr, base, sched, plan))
    un = _Unroller(cx, st, ms, configs.ranks[r])
    un.run()
    goals = {}
    for prop in PROPERTIES:
        lits = [lit for p, lit in un.firsts if p == prop]
        g = cx.new()
        if not lits:
            cx.m.add(g == 0)
        elif all(lit is not True for lit in lits):
            cx.m.add_bool_or([*lits, ~g])  # g -> some play violates prop first
        goals[prop] = g
    cx.m.add_bool_or(list(goals.values()))
    return cx, [f[0] for f in fam], goals


def _witness(solver: cp_model.CpSolver, bools: list, configs: Configs, w: int, r: int) -> dict:
    missions = []
    for b in bools:
        for (o, d), lit in b.items():
            if lit is True or solver.boolean_value(lit):
                missions.append([o, d])
                break
    arr = np.array(missions, dtype=np.int64)
    hit = np.nonzero((configs.missions == arr[None]).all(axis=(1, 2)))[0]
    return {"missions": missions, "timing": int(w), "priority": int(r),
            "configuration": int(hit[0]) if len(hit) else None}


def _groups(configs: Configs) -> list[np.ndarray | None]:
    """The queries' configuration groups: all at once, or (with plans) per shared regular
    missions and plans."""
    if configs.plans is None:
        return [None]
    reg = np.concatenate([configs.missions[:, :-1, :].reshape(configs.count, -1),
                          configs.plans[:, :-1, :].reshape(configs.count, -1)], axis=1)
    _, inverse = np.unique(reg, axis=0, return_inverse=True)
    inverse = inverse.ravel()
    order = np.argsort(inverse, kind="stable")
    cuts = np.nonzero(np.diff(inverse[order]))[0] + 1
    return list(np.split(order, cuts))


def check(protocol: Protocol, configs: Configs, time_limit_s: float = 600.0,
          progress: Callable[[int], None] | None = None, skip: Collection[str] = ()
          ) -> EngineResult:
    """Per-property verdicts over every (configuration, timing row, priority row) of
    ``configs`` by bounded model checking to the protocol's horizon, for the properties not in
    ``skip`` (exclusivity, termination, legality by default); the verdicts and witnesses
    cover the searched properties only."""
    t0 = time.perf_counter()
    props = [p for p in PROPERTIES if p not in skip]
    tb = tables(protocol.model.airspace.radius, protocol.rules.candidates)
    bearings = bearing_table(tb)
    st = _static(protocol, bearings)
    witnesses: dict[str, dict | None] = dict.fromkeys(props)
    undecided: set[str] = set()
    queries = 0
    groups = _groups(configs)
    rows_done = 0
    timed_out = False
    for w in range(configs.attempts.shape[0]):
        for r in range(configs.ranks.shape[0]):
            for rows in groups:
                open_props = [p for p in props if witnesses[p] is None]
                if not open_props:
                    break
                left = time_limit_s - (time.perf_counter() - t0)
                if left <= 0:
                    timed_out = True
                    break
                cx, bools, goals = _build(protocol, st, configs, bearings, w, r, rows)
                while open_props:
                    left = time_limit_s - (time.perf_counter() - t0)
                    if left <= 0:
                        timed_out = True
                        break
                    solver = cp_model.CpSolver()
                    solver.parameters.num_workers = 2
                    solver.parameters.max_time_in_seconds = left
                    n_rows = configs.count if rows is None else len(rows)
                    if n_rows <= SMALL_GROUP:
                        # a handful of configurations: propagation decides it, presolve only
                        # costs time (measured: 2 s against 7-9 s per query)
                        solver.parameters.cp_model_presolve = False
                    cx.m.clear_assumptions()
                    cx.m.add_assumptions([~goals[p] for p in PROPERTIES if p not in open_props])
                    status = solver.solve(cx.m)
                    queries += 1
                    if status in (cp_model.OPTIMAL, cp_model.FEASIBLE):
                        prop = next(p for p in open_props if solver.boolean_value(goals[p]))
                        witnesses[prop] = _witness(solver, bools, configs, w, r)
                        open_props.remove(prop)
                        continue
                    if status != cp_model.INFEASIBLE:
                        undecided.update(open_props)
                    break
                if timed_out:
                    break
            if timed_out:
                break
            rows_done += 1
            if progress is not None:
                progress(rows_done)
        if timed_out:
            break
    if timed_out:
        undecided.update(p for p in props if witnesses[p] is None)
    verdicts = {}
    for p in props:
        if witnesses[p] is not None:
            verdicts[p] = Verdict.COUNTEREXAMPLE
        elif p in undecided:
            verdicts[p] = Verdict.UNKNOWN
        else:
            verdicts[p] = Verdict.PROVED
    wall = time.perf_counter() - t0
    detail = (f"{', '.join(props)}: {queries} CP-SAT BMC queries to H = {st.horizon} ticks over "
              f"{configs.attempts.shape[0]} timing x {configs.ranks.shape[0]} priority rows"
              f" x {len(groups)} configuration group(s)"
              + ("; time limit reached" if timed_out else ""))
    return EngineResult("cpsat", verdicts, witnesses, queries, wall, detail)


def first_violation(protocol: Protocol, configs: Configs, s: int, w: int, r: int,
                    time_limit_s: float = 60.0) -> str | None:
    """The property the play of configuration ``s`` under rows ``w``, ``r`` violates first,
    or None (one query over the one configuration; for cross-checks against the kernel)."""
    tb = tables(protocol.model.airspace.radius, protocol.rules.candidates)
    bearings = bearing_table(tb)
    st = _static(protocol, bearings)
    cx, _, goals = _build(protocol, st, configs, bearings, w, r, np.array([s]))
    solver = cp_model.CpSolver()
    solver.parameters.num_workers = 2
    solver.parameters.max_time_in_seconds = time_limit_s
    solver.parameters.cp_model_presolve = False
    status = solver.solve(cx.m)
    if status == cp_model.INFEASIBLE:
        return None
    if status in (cp_model.OPTIMAL, cp_model.FEASIBLE):
        return next(p for p in PROPERTIES if solver.boolean_value(goals[p]))
    raise TimeoutError("undecided within the time limit")


def family_model(protocol: Protocol, configs: Configs) -> tuple[cp_model.CpModel, list]:
    """The family constraint alone (no dynamics): its solutions are the configurations of
    ``configs``, one each; returns the model and the per-aircraft mission literals."""
    tb = tables(protocol.model.airspace.radius, protocol.rules.candidates)
    bearings = bearing_table(tb)
    st = _static(protocol, bearings)
    cx = _Circuit()
    fam = _family_constraint(cx, st, configs, bearings)
    return cx.m, [f[0] for f in fam]
