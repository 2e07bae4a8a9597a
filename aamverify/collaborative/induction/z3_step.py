"""Exclusivity and legality by 1-induction, in Z3 (``docs/protocols/collaborative.md``,
"Unbounded proofs of exclusivity and legality").

The state between two events is a vector of unknowns — ranks, intruder flags, missions, phases,
cells and real-valued times — constrained only by the invariant ``W``; one event step (actor,
monitor, decision with any admissible pick, re-negotiation cascade) is encoded over it, and Z3
is asked for a step that violates the property or leaves ``W``. UNSAT for every actor and event
kind is the inductive step: with ``Init ⇒ W`` (:mod:`.invariant`) the
property holds for every play from ``Init`` — every configuration, real timing and priority
order, with no horizon. A SAT answer is a counterexample *to induction* (a state that need not
be reachable), never reported as a counterexample of the protocol.

This encoding reads the protocol file and the lattice tables only; it shares no code with the
numba kernel, the bounded Z3 engine or the CP-SAT induction. The rules are labelled as the
document labels them (R1–R9). Two are over-approximated, which a proof may do: R4's preference
order (and R8's strategic plans, one of its keys) is left open — the pick is *any* admissible
candidate — and R9's horizon is not part of the step: an unbounded proof needs none (arrival
within H is the bounded engines' and the explicit kernel's part).
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Any

import z3

from aamverify.collaborative.induction.invariant import (
    PROVABLE,
    InductionResult,
    check_property_name,
)
from aamverify.collaborative.lattice import tables
from aamverify.collaborative.protocol import Protocol
from aamverify.collaborative.vocabulary import (
    ARRIVED,
    FLYING,
    KINDS,
    MONITOR_KINDS,
    PHASES,
    WAITING,
)
from aamverify.verdict import Verdict

__all__ = ["FIELDS", "MONITORED", "PROPS", "Q", "Replayer", "prove_step", "ranking_step",
           "w_rank_step"]

PROPS = PROVABLE
#: The phases (the vocabulary's codes).
WAIT, FLY, ARR = WAITING, FLYING, ARRIVED
Q = 4  # one cell time; any positive constant gives the same answers (times are real)


@dataclass(frozen=True)
class _Geometry:
    """The lattice relations over cell ids ``0..n_cells-1``, as term builders: ``cand(c, x)``
    (the protocol's candidates: neighbours or within-2), ``nbr(c, x)`` (distance 1) and
    ``inside(c)`` (in the airspace). Spelled out as finite case splits rather than
    uninterpreted functions with axioms (legality: 7 s against 39 s)."""

    n_cells: int
    cand_rows: tuple[tuple[int, ...], ...]
    nbr_rows: tuple[tuple[int, ...], ...]
    inside_cells: tuple[int, ...]
    #: ``closer_rows[d][c]``: the neighbours of ``c`` inside the airspace that are closer to
    #: ``d`` than ``c`` is (the leader's progress cells, R11)
    closer_rows: tuple[tuple[tuple[int, ...], ...], ...] = ()

    def cand(self, c, x):
        return _relation(self.cand_rows, c, x)

    def nbr(self, c, x):
        return _relation(self.nbr_rows, c, x)

    def inside(self, c):
        return z3.Or([c == k for k in self.inside_cells])

    def closer(self, c, d, x):
        """``x`` is a progress cell of an aircraft in ``c`` bound for ``d`` (R11)."""
        return z3.Or([z3.And(d == k, _relation(rows, c, x))
                      for k, rows in enumerate(self.closer_rows)])

    def slots(self, c) -> list:
        """The candidate cells of ``c`` as terms, one per table column (``-1``: none)."""
        width = max(len(row) for row in self.cand_rows)
        out = []
        for k in range(width):
            term = z3.IntVal(-1)
            for cell, row in enumerate(self.cand_rows):
                if k < len(row):
                    term = z3.If(c == cell, row[k], term)
            out.append(term)
        return out


def _relation(rows, c, x):
    return z3.Or([z3.And(c == k, z3.Or([x == y for y in row])) for k, row in enumerate(rows)
                  if row])


def _geometry(protocol: Protocol) -> _Geometry:
    tb = tables(protocol.model.airspace.radius, protocol.rules.candidates)
    n = tb.inside.shape[0]
    cand = tuple(tuple(sorted(int(x) for x in tb.candidates[c] if x >= 0)) for c in range(n))
    nbr = tuple(tuple(int(x) for x in range(n) if tb.distance[c, x] == 1) for c in range(n))
    closer = tuple(tuple(tuple(int(x) for x in nbr[c] if tb.inside[x]
                               and tb.distance[x, d] < tb.distance[c, d]) for c in range(n))
                   for d in range(n))
    return _Geometry(n, cand, nbr, tuple(int(c) for c in range(n) if tb.inside[c]), closer)


class _Air:
    """One aircraft's state: Z3 terms (pre-state constants, or post-state expressions)."""

    def __init__(self, i: int, tag: str):
        self.i = i
        self.rank = z3.Int(f"rank{i}")
        self.intr = z3.Bool(f"intruder{i}")
        self.origin = z3.Int(f"origin{i}")
        self.dest = z3.Int(f"dest{i}")
        self.ph = z3.Int(f"{tag}phase{i}")
        self.cur = z3.Int(f"{tag}cur{i}")
        self.prev = z3.Int(f"{tag}prev{i}")
        self.pend = z3.Int(f"{tag}pend{i}")
        self.t = z3.Real(f"{tag}t{i}")
        self.nx = z3.Real(f"{tag}next{i}")
        self.dep = z3.Real(f"{tag}dep{i}")  # when it entered the airspace

    def copy_with(self, **kw):
        other = object.__new__(_Air)
        other.__dict__.update(self.__dict__)
        other.__dict__.update(kw)
        return other

    def entered(self):
        return z3.Or(self.ph == FLY, self.ph == ARR)

    def event_time(self):
        return z3.If(self.ph == WAIT, self.nx, self.t + Q)


def _overlap(a0, a1, b0, b1):
    return z3.And(a0 < b1, b0 < a1)


def _holds(a: _Air, early) -> list[tuple]:
    """``(guard, cell, start, end)`` of every hold of ``a`` (the reservation table), each
    released ``early`` ticks before its end (R7)."""
    return [(a.entered(), a.cur, a.t, a.t + Q - early),  # R1: the cell it entered
            (a.ph == FLY, a.pend, a.t + Q, a.t + 2 * Q - early),  # R4: its reserved next cell
            (z3.And(a.ph == WAIT, z3.Not(a.intr)), a.origin, a.nx,
             a.nx + Q - early)]  # R3: a waiting regular's filed origin


def _domain(g: _Geometry, air: list[_Air]) -> list:
    n = len(air)
    out = [z3.Distinct([a.rank for a in air])]
    for a in air:
        out += [a.rank >= 0, a.rank < n, a.ph >= WAIT, a.ph <= ARR]
        for c in (a.origin, a.dest):
            out += [c >= 0, c < g.n_cells]
        for c in (a.cur, a.prev, a.pend):
            out += [c >= -1, c < g.n_cells]
        out.append(z3.Implies(a.entered(), a.cur >= 0))
    return out


def _w_time(air: list[_Air], tau) -> list:
    out = []
    for a in air:
        out.append(z3.Implies(a.ph == FLY, z3.And(a.pend >= 0, a.t <= tau, tau <= a.t + Q)))
        out.append(z3.Implies(a.ph == ARR, a.t <= tau))
        out.append(z3.Implies(a.ph == WAIT, a.nx >= tau))
    return out


def _w_exclusive(air: list[_Air]) -> list:
    """W-res (physical occupancy, E = 0), W-edge and W-intruder."""
    out = []
    for a in air:
        for b in air:
            if a.i >= b.i:
                continue
            for ga, ca, sa, ea in _holds(a, 0):
                for gb, cb, sb, eb in _holds(b, 0):
                    out.append(z3.Not(z3.And(ga, gb, ca == cb, _overlap(sa, ea, sb, eb))))
    for a in air:
        for b in air:
            if a.i == b.i:
                continue
            if a.i < b.i:
                out.append(z3.Not(z3.And(a.ph == FLY, b.ph == FLY, a.t == b.t,
                                         a.pend == b.cur, b.pend == a.cur)))
            out.append(z3.Not(z3.And(a.ph == FLY, b.entered(), b.t == a.t + Q,
                                     b.cur == a.cur, b.prev == a.pend)))
            out.append(z3.Implies(z3.And(a.ph == WAIT, a.intr, b.ph == WAIT, z3.Not(b.intr),
                                         a.origin == b.origin),
                                  z3.Or(b.nx < a.nx, z3.And(b.nx == a.nx, b.rank < a.rank))))
    return out


def _w_legal(g: _Geometry, air: list[_Air]) -> list:
    out = []
    for a in air:
        out.append(z3.Implies(a.ph == FLY, z3.And(a.pend >= 0, g.nbr(a.cur, a.pend),
                                                  g.inside(a.pend))))
        out.append(z3.Implies(a.entered(), g.inside(a.cur)))
        out.append(z3.Implies(a.ph == WAIT, g.inside(a.origin)))
    return out


def _w_depart(air: list[_Air], origins, dests) -> list:
    """W-depart and W-mission (the no-stuck part): the regulars depart within one cell time of
    each other and no later than the intruder's attempts; missions use the set's cells."""
    out = []
    for a in air:
        out += [z3.Or([a.origin == c for c in origins]), z3.Or([a.dest == c for c in dests]),
                z3.Implies(a.entered(), a.dep <= a.t)]
        waiting_regular = z3.And(a.ph == WAIT, z3.Not(a.intr))
        for b in air:
            if a.i == b.i:
                continue
            out += [z3.Implies(z3.And(waiting_regular, b.ph == WAIT, z3.Not(b.intr)),
                               a.nx < b.nx + Q),
                    z3.Implies(z3.And(waiting_regular, b.ph == WAIT, b.intr), a.nx <= b.nx),
                    z3.Implies(z3.And(waiting_regular, b.entered()), a.nx < b.dep + Q)]
    return out


def _invariant(g: _Geometry, air: list[_Air], tau, prop: str, origins=(), dests=()) -> list:
    w = _w_time(air, tau)
    if prop == "exclusivity":
        return w + _w_exclusive(air)
    if prop == "legality":
        return w + _w_legal(g, air)
    return w + _w_exclusive(air) + _w_legal(g, air) + _w_depart(air, origins, dests)


def _monitor(g: _Geometry, air: list[_Air], i: int, x, c, now) -> dict:
    """The monitor's violations at ``air[i]`` entering ``x`` from ``c`` (None: from outside):
    R1's holds against the physical occupancy (no early release, R7), and legality."""
    others = [b for b in air if b.i != i]
    v = {"left-lattice": z3.Not(g.inside(x)),
         "cell-clash": z3.Or([z3.And(b.entered(), b.cur == x, now < b.t + Q) for b in others])}
    if c is not None:
        v["illegal-move"] = z3.Not(g.nbr(c, x))
        v["edge-clash"] = z3.Or([z3.And(b.entered(), b.t == now, b.cur == c, b.prev == x)
                                 for b in others])
    return v


class _Step:
    """One event of actor ``a`` of kind ``kind`` ("waiting" or "flying") over the pre-state."""

    def __init__(self, protocol: Protocol, g: _Geometry, pre: list[_Air], a: int, kind: str,
                 exact_modes: bool = False, ranking: bool = False):
        r = protocol.rules
        self.exact_modes = exact_modes or ranking
        self.ranking = ranking
        self.g, self.r, self.n = g, r, len(pre)
        self.early = protocol.ticks.at(Q).e  # R7: early release, E = Q/2 at this scale
        self.constraints: list = []  # always satisfiable (fresh unknowns' ranges)
        self.pick_ok: list = []  # the picks are admissible: only when the round completes
        self.stuck: list = []  # per pick, in round order: its aircraft has no admissible cell
        self.fresh = 0
        now = 0
        act = pre[a]
        # R2: the actor's event is the earliest; at equal times, the higher priority first
        self.guards = [act.ph == (WAIT if kind == "waiting" else FLY), act.event_time() == now]
        for b in pre:
            if b.i != a:
                tb = b.event_time()
                self.guards.append(z3.Implies(z3.Or(b.ph == WAIT, b.ph == FLY),
                                              z3.Or(tb > now, z3.And(tb == now,
                                                                     b.rank > act.rank))))
        # R11 (progress variant): the leader's round may instead be a push. Only the no-stuck
        # step needs it: a push round's picks are admissible in mode 1, which the coarse step
        # of exclusivity and legality allows already. A push that leaves someone stuck is
        # undone in the protocol (backtracking), so a push round is a step only when it
        # completes; its picks are any admissible in mode 1 (the backtracking may try any).
        # The ranking query (``ranking``) plays the push itself, with the re-negotiations
        # exact on modes (as the protocol's first attempt: each displaced aircraft's preferred
        # mode) and their stuck decisions counted.
        self.push = z3.BoolVal(False)
        if r.leader_push and self.exact_modes:
            self.push = z3.BoolVal(True) if ranking else z3.Bool(f"push{a}")
            self.constraints.append(z3.Implies(self.push, z3.And(
                [z3.Not(z3.And(b.ph == FLY, b.rank < act.rank)) for b in pre if b.i != a])))
        air = list(pre)
        if kind == "waiting":  # R8: entry, the intruder waiting while its entry cell is held
            taken = z3.Or([z3.Or(z3.And(b.entered(), b.cur == act.origin,
                                        _overlap(now, now + Q, b.t, b.t + Q - self.early)),
                                 z3.And(b.ph == FLY, b.pend == act.origin,
                                        _overlap(now, now + Q, b.t + Q,
                                                 b.t + 2 * Q - self.early)))
                           for b in pre if b.i != a])
            waits = z3.And(taken, act.intr) if r.intruder_waits else z3.BoolVal(False)
            later = z3.Real(f"retry{a}")
            self.constraints.append(later > now)
            self.violations = {k: z3.And(z3.Not(waits), e) for k, e in
                               _monitor(g, pre, a, act.origin, None, now).items()}
            entered = act.copy_with(ph=z3.IntVal(FLY), cur=act.origin, prev=z3.IntVal(-1),
                                    pend=z3.IntVal(-1), t=z3.RealVal(now), dep=z3.RealVal(now))
            decides = z3.Not(waits)
            air[a] = entered
            post_dec = self._round(air, a, decides, now)
            self.post = [_merge(waits, pre[k].copy_with(nx=later) if k == a else pre[k],
                                post_dec[k]) for k in range(self.n)]
        else:  # R1: it enters its reserved cell at the end of its hold, arrives or decides
            x = act.pend
            self.violations = _monitor(g, pre, a, x, act.cur, now)
            arrives = x == act.dest
            entered = act.copy_with(cur=x, prev=act.cur, t=z3.RealVal(now), pend=z3.IntVal(-1),
                                    ph=z3.If(arrives, ARR, FLY))
            air[a] = entered
            post_dec = self._round(air, a, z3.Not(arrives), now)
            self.post = [_merge(arrives, air[k], post_dec[k]) for k in range(self.n)]

    # -- R4-R6: a decision and the re-negotiations it causes ----------------------------------

    def _admissible(self, air: list[_Air], i: int, x, locked: list, now, mode: int):
        """Whether ``air[i]`` may pick ``x`` in ``mode`` (0: free, or held only by pre-emptable
        reservations; 1: R6' rescue too), and which aircraft's reservations the pick takes."""
        g, r = self.g, self.r
        me = air[i]
        req = me.t + Q  # R4: the request is for [t + Q, t + 2Q)
        options = [g.cand(me.cur, x)]
        if r.may_hover:
            options.append(x == me.cur)
        ok = [z3.Or(options)]
        if not r.may_leave_lattice:
            ok.append(g.inside(x))
        soft = []
        for b in air:
            if b.i == i:
                soft.append(z3.BoolVal(False))
                continue
            hard = [z3.And(b.ph == WAIT, z3.Not(b.intr), b.origin == x,  # R3
                           _overlap(req, req + Q, b.nx, b.nx + Q - self.early)),
                    z3.And(b.entered(), b.cur == x,  # R1, R7
                           _overlap(req, req + Q, b.t, b.t + Q - self.early))]
            # R4: b's reservation of x, or (edge reservations) the opposite crossing
            hit = z3.And(b.ph == FLY, b.pend >= 0, b.pend == x,
                         _overlap(req, req + Q, b.t + Q, b.t + 2 * Q - self.early))
            if r.edge_reservations:
                hit = z3.Or(hit, z3.And(b.ph == FLY, b.pend >= 0, b.pend == me.cur, b.cur == x,
                                        b.t + Q == req))
            # R5: lower-priority and not yet started; R6: rescue takes any peer's
            by = [z3.And(r.preemption, b.rank > me.rank)] + ([r.rescue] if mode == 1 else [])
            takeable = z3.And(b.t + Q > now, z3.Not(locked[b.i]), z3.Or(by))
            hard.append(z3.And(hit, z3.Not(takeable)))
            ok.append(z3.Not(z3.Or(hard)))
            soft.append(hit)
        return z3.And(ok), soft

    def _pick(self, air: list[_Air], i: int, guard, locked: list, now, first: bool = False):
        """A fresh pick for ``air[i]``, admissible under ``guard``. With ``exact_modes`` (the
        no-stuck proof): any candidate admissible in mode 0 if there is one, else any admissible
        in mode 1 — R4-R6 with only the preference order left open — and the pick records when
        there is none (stuck); otherwise any candidate admissible in mode 1."""
        self.fresh += 1
        x = z3.Int(f"pick{self.fresh}_{i}")
        ok, soft = self._admissible(air, i, x, locked, now, 1)
        if not self.exact_modes:  # coarser (rescue whenever it helps), and much faster
            self.pick_ok.append(z3.Implies(guard, z3.And(x >= 0, x < self.g.n_cells, ok)))
            return x, soft
        cells = self.g.slots(air[i].cur) + ([air[i].cur] if self.r.may_hover else [])
        ok0 = [z3.And(c >= 0, self._admissible(air, i, c, locked, now, 0)[0]) for c in cells]
        ok1 = [z3.And(c >= 0, self._admissible(air, i, c, locked, now, 1)[0]) for c in cells]
        # R11: a push round's picks are coarse (the ranking query's: the leader's only)
        coarse = z3.BoolVal(first) if self.ranking and self.r.leader_push else self.push
        some0 = z3.And(z3.Or(ok0), z3.Not(coarse))
        self.pick_ok.append(z3.Implies(guard, z3.Or([z3.And(x == c, z3.If(some0, ok0[k], ok1[k]))
                                                     for k, c in enumerate(cells)])))
        # R6: no free candidate (a push round that strands someone is undone: never stuck,
        # except in the ranking query, which asks whether the first attempt strands anyone)
        counts = z3.BoolVal(True) if self.ranking else z3.Not(self.push)
        self.stuck.append(z3.And(guard, counts, z3.Not(z3.Or(ok1))))
        return x, soft

    def _round(self, air: list[_Air], a: int, guard, now) -> list[_Air]:
        """The actor's decision and the cascade (R5), unrolled over n - 1 re-negotiation
        slots; each aircraft decides at most once per round (R6's ``locked``)."""
        n = self.n
        locked = [z3.BoolVal(False)] * n
        x, soft = self._pick(air, a, guard, locked, now, first=True)
        if self.r.leader_push and self.exact_modes:
            # R11: the pushing leader takes a progress cell (push is free: this restricts it)
            self.constraints.append(z3.Implies(z3.And(guard, self.push),
                                               self.g.closer(air[a].cur, air[a].dest, x)))
        air = [b.copy_with(pend=z3.If(guard, x, b.pend)) if b.i == a else b for b in air]
        locked = [z3.Or(locked[k], guard) if k == a else locked[k] for k in range(n)]
        displaced = [z3.And(guard, soft[k]) for k in range(n)]
        for _ in range(n - 1):
            sel = [z3.And(displaced[j], *[z3.Implies(displaced[k], air[j].rank < air[k].rank)
                                          for k in range(n) if k != j]) for j in range(n)]
            picks: list[tuple[Any, Any]] = []
            for j in range(n):
                if not self.r.notify_preempted:
                    picks.append((None, None))
                    continue
                # j re-negotiates from its current cell for its own interval
                cleared = [b.copy_with(pend=z3.IntVal(-1)) if b.i == j else b for b in air]
                picks.append(self._pick(cleared, j, sel[j], locked, now))
            new_air, new_disp, new_locked = [], [], []
            for k in range(n):
                b = air[k]
                if self.r.notify_preempted:
                    b = b.copy_with(pend=z3.If(sel[k], picks[k][0], b.pend))
                new_air.append(b)
                got = z3.Or([z3.And(sel[j], pj[k]) for j, (_, pj) in enumerate(picks)
                             if pj is not None and j != k])
                new_disp.append(z3.Or(z3.And(displaced[k], z3.Not(sel[k])), got))
                new_locked.append(z3.Or(locked[k], z3.And(sel[k], self.r.notify_preempted)))
            air, displaced, locked = new_air, new_disp, new_locked
        self.leftover = z3.Or(displaced)  # the unrolling was too short: reported, never hidden
        return air


def _merge(c, a: _Air, b: _Air) -> _Air:
    """``a`` where ``c`` holds, else ``b`` (field by field)."""
    fields = ("ph", "cur", "prev", "pend", "t", "nx", "dep")
    return a.copy_with(**{f: z3.If(c, getattr(a, f), getattr(b, f)) for f in fields})


#: The monitor kinds each property's step must exclude (no-stuck: every monitor kind).
MONITORED = {"exclusivity": KINDS["exclusivity"], "legality": KINDS["legality"],
             "no-stuck": MONITOR_KINDS}


def prove_step(protocol: Protocol, prop: str, n_aircraft: int = 4, time_limit_s: float = 300.0,
               origins: tuple[int, ...] | None = None,
               dests: tuple[int, ...] | None = None,
               split: bool | None = None) -> InductionResult:
    """The inductive step of ``prop`` for ``n_aircraft`` aircraft: PROVED when no actor and
    event kind has a W-state whose next event violates ``prop`` or leaves W. ``no-stuck``
    (the deadlock part of termination) needs the set's origin and destination cells
    (default: every cell of the airspace).

    ``split`` asks each actor-and-event query's disjuncts apart — a monitor violation, each
    stuck decision, the leftover, each conjunct of W the post-state may break — the same
    question (UNSAT of every part is UNSAT of their disjunction) in many small queries. The
    default splits the no-stuck step of a file with R11's push rounds, whose whole queries
    ran past 4,500 s while their parts take seconds; without pushes the whole query is the
    quicker (the safe file: about 3 minutes whole, over 13 CPU minutes split)."""
    check_property_name(prop)
    start = time.perf_counter()
    g = _geometry(protocol)
    origins = g.inside_cells if origins is None else tuple(origins)
    dests = g.inside_cells if dests is None else tuple(dests)
    exact = prop == "no-stuck"
    split = (exact and protocol.rules.leader_push) if split is None else split
    queries = 0
    for a in range(n_aircraft):
        for kind in PHASES[:2]:  # an event of a waiting or of a flying actor
            pre = [_Air(i, "") for i in range(n_aircraft)]
            step = _Step(protocol, g, pre, a, kind, exact_modes=exact)
            post = step.post
            base = [*_domain(g, pre), *_invariant(g, pre, 0, prop, origins, dests),
                    *step.guards, *step.constraints]
            # the next event's time, for W-time of the post-state
            tau = z3.Real("tau_next")
            active = [z3.Or(b.ph == WAIT, b.ph == FLY) for b in post]
            base += [z3.Implies(active[k], tau <= post[k].event_time())
                     for k in range(n_aircraft)]
            base.append(z3.Implies(z3.Or(active), z3.Or([z3.And(active[k],
                                                                 tau == post[k].event_time())
                                                         for k in range(n_aircraft)])))
            bad_now = z3.Or([step.violations[k] for k in MONITORED[prop] if k in step.violations])
            w_post = _invariant(g, post, tau, prop, origins, dests)
            # a monitor violation needs no decision; leaving W needs the round to complete (a
            # stuck aircraft ends the play); a stuck decision needs the picks before it
            stuck = [z3.And(step.stuck[m], *step.pick_ok[:m]) for m in range(len(step.stuck))]
            if not split:
                bad_next = z3.And(z3.Or(active), z3.Not(z3.And(w_post)))
                parts = [z3.Or(bad_now, *stuck,
                               z3.And(*step.pick_ok, z3.Or(bad_next, step.leftover)))]
            else:
                parts = [bad_now, *stuck, z3.And(*step.pick_ok, step.leftover),
                         *(z3.And(*step.pick_ok, z3.Or(active), z3.Not(w)) for w in w_post)]
            for part in parts:
                left = time_limit_s - (time.perf_counter() - start)
                if left <= 0:
                    return InductionResult("z3", prop, Verdict.UNKNOWN,
                                           time.perf_counter() - start, queries,
                                           _detail(n_aircraft, queries, "time limit reached"),
                                           None)
                solver = z3.Solver()
                solver.set("timeout", max(1, int(left * 1000)))
                solver.add(*base, part)
                queries += 1
                res = solver.check()
                if res == z3.sat:
                    cti = _cti(solver.model(), pre, post, step, a, kind, prop)
                    return InductionResult("z3", prop, Verdict.UNKNOWN,
                                           time.perf_counter() - start, queries,
                                           _detail(n_aircraft, queries, "not inductive"), cti)
                if res != z3.unsat:
                    return InductionResult("z3", prop, Verdict.UNKNOWN,
                                           time.perf_counter() - start, queries,
                                           _detail(n_aircraft, queries, f"Z3 answered {res}"),
                                           None)
    cells = (f"; origins {_span(origins)}, destinations {_span(dests)}"
             if prop == "no-stuck" else "")
    return InductionResult("z3", prop, Verdict.PROVED, time.perf_counter() - start, queries,
                           _detail(n_aircraft, queries, "inductive") + cells, None)


def _w_rank(g: _Geometry, air: list[_Air]) -> list:
    """W-rank: W-stuck's strengthening for the ranking query (doc, "Termination by a ranking
    function"): origin and destination differ; an arrived aircraft is at its destination, a
    flying one is not; one that came from a cell came from a neighbour inside the airspace at
    least one cell time after it appeared, and one that did not is in its origin, entered when
    it appeared."""
    out = []
    for b in air:
        came = z3.And(b.entered(), b.prev >= 0)
        out += [b.origin != b.dest, z3.Implies(b.ph == ARR, b.cur == b.dest),
                z3.Implies(b.ph == FLY, b.cur != b.dest),
                z3.Implies(came, z3.And(g.nbr(b.prev, b.cur), g.inside(b.prev),
                                        b.dep + Q <= b.t)),
                z3.Implies(z3.And(b.entered(), b.prev < 0),
                           z3.And(b.cur == b.origin, b.dep == b.t))]
    return out


def w_rank_step(protocol: Protocol, n_aircraft: int = 4, time_limit_s: float = 300.0,
                origins: tuple[int, ...] | None = None,
                dests: tuple[int, ...] | None = None) -> InductionResult:
    """W-rank is inductive relative to W-stuck: no W-stuck state satisfying W-rank has a
    completed event (the coarse step: any admissible pick, so R11's push rounds too) after
    which W-rank fails. With the no-stuck proof (W-stuck inductive) and ``Init ⇒ W-rank``
    (nobody has entered), W-stuck ∧ W-rank holds in every reachable state."""
    start = time.perf_counter()
    g = _geometry(protocol)
    origins = g.inside_cells if origins is None else tuple(origins)
    dests = g.inside_cells if dests is None else tuple(dests)
    for a in range(n_aircraft):
        for kind in PHASES[:2]:
            pre = [_Air(i, "") for i in range(n_aircraft)]
            step = _Step(protocol, g, pre, a, kind)
            left = time_limit_s - (time.perf_counter() - start)
            solver = z3.Solver()
            solver.set("timeout", max(1, int(left * 1000)))
            solver.add(*_domain(g, pre), *_invariant(g, pre, 0, "no-stuck", origins, dests),
                       *_w_rank(g, pre), *step.guards, *step.constraints, *step.pick_ok,
                       z3.Not(step.leftover), z3.Not(z3.And(_w_rank(g, step.post))))
            res = solver.check() if left > 0 else z3.unknown
            if res != z3.unsat:
                return InductionResult("z3", "w-rank", Verdict.UNKNOWN,
                                       time.perf_counter() - start, 2 * a + 1,
                                       f"W-rank relative to W-stuck: Z3 answered {res}", None)
    return InductionResult("z3", "w-rank", Verdict.PROVED, time.perf_counter() - start,
                           2 * n_aircraft, "W-rank relative to W-stuck: inductive")


def _leader_decides(pre: list[_Air], a: int) -> list:
    """Actor ``a``'s flying event is a decision of the leader after the departures: every
    aircraft has appeared, none in flight has a higher priority, and it does not arrive."""
    act = pre[a]
    return ([b.ph != WAIT for b in pre] + [act.pend != act.dest]
            + [z3.Not(z3.And(b.ph == FLY, b.rank < act.rank)) for b in pre if b.i != a])


def _blocked(g: _Geometry, step: _Step, pre: list[_Air], a: int, mode: int = 1):
    """Every progress cell of the cell ``a`` enters is hard-blocked for its request (no
    admissible pick in mode 1): no rule (R4-R6, R10, R11) can bring it closer. ``mode`` 0: no
    progress cell is admissible in mode 0."""
    act = pre[a]
    air = list(pre)
    air[a] = act.copy_with(cur=act.pend, prev=act.cur, t=z3.RealVal(0), pend=z3.IntVal(-1))
    locked = [z3.BoolVal(False)] * len(pre)
    out = []
    for y in g.slots(act.pend):
        ok, _ = step._admissible(air, a, y, locked, 0, mode)
        out.append(z3.Implies(z3.And(y >= 0, g.closer(act.pend, act.dest, y)), z3.Not(ok)))
    return z3.And(out)


def _ranking_fails(g: _Geometry, step: _Step, pre: list[_Air], a: int,
                   part: str = "all") -> list:
    """The ranking query for actor ``a`` (doc, "Termination by a ranking function"): the
    leader decides (:func:`_leader_decides`) and either it is blocked (:func:`_blocked`) or
    its push onto a progress cell (``step`` built with ``ranking``) strands an aircraft whose
    re-negotiation takes its preferred mode, or outruns the unrolling. Without R11
    (``leader_push = false``): no progress cell is admissible in mode 0, where R4 would pick
    the nearest (R10 guards no one for the leader)."""
    if not step.r.leader_push:
        return _leader_decides(pre, a) + [_blocked(g, step, pre, a, 0)]
    if part == "blocked":  # the first half alone (doc: the leader is never blocked)
        return _leader_decides(pre, a) + [_blocked(g, step, pre, a)]
    stuck = [z3.And(step.stuck[m], *step.pick_ok[:m]) for m in range(len(step.stuck))]
    return _leader_decides(pre, a) + [z3.Or(_blocked(g, step, pre, a), *stuck,
                                            z3.And(*step.pick_ok, step.leftover))]


def ranking_step(protocol: Protocol, n_aircraft: int = 4, time_limit_s: float = 300.0,
                 origins: tuple[int, ...] | None = None,
                 dests: tuple[int, ...] | None = None, part: str = "all") -> InductionResult:
    """Is there a W-stuck state whose next event is a decision of the leader that may leave it
    no closer (:func:`_ranking_fails`; ``part = "blocked"``: the blocked half only)? PROVED
    (UNSAT for every actor): at every decision of
    its own after the departures the leader has a progress cell, and its push onto any of
    them completes at the first attempt, so the protocol's leader always gets closer at its
    own decisions. Otherwise UNKNOWN with the state, which need not be reachable (the
    kernel's plays decide that: :func:`aamverify.collaborative.ranking.ranking_crosscheck`)."""
    start = time.perf_counter()
    g = _geometry(protocol)
    origins = g.inside_cells if origins is None else tuple(origins)
    dests = g.inside_cells if dests is None else tuple(dests)
    what = (f"the leader's decisions after the departures, over every W-stuck state of "
            f"{n_aircraft} aircraft")
    for a in range(n_aircraft):
        pre = [_Air(i, "") for i in range(n_aircraft)]
        step = _Step(protocol, g, pre, a, "flying", ranking=True)
        left = time_limit_s - (time.perf_counter() - start)
        solver = z3.Solver()
        solver.set("timeout", max(1, int(left * 1000)))
        solver.add(*_domain(g, pre), *_invariant(g, pre, 0, "no-stuck", origins, dests),
                   *_w_rank(g, pre), *step.guards, *step.constraints,
                   *_ranking_fails(g, step, pre, a, part))
        res = solver.check() if left > 0 else z3.unknown
        if res == z3.sat:
            m = solver.model()
            state = [{f: _value(m, getattr(b, f)) for f in FIELDS} for b in pre]
            why = ("blocked" if z3.is_true(m.eval(_blocked(g, step, pre, a),
                                                  model_completion=True))
                   else "its push strands an aircraft")
            return InductionResult("z3", "ranking", Verdict.UNKNOWN,
                                   time.perf_counter() - start, a + 1,
                                   f"{what}: SAT, V{a} {why} (a W-state; reachability is "
                                   "the kernel's)", {"actor": f"V{a}", "why": why,
                                                     "pre": state})
        if res != z3.unsat:
            return InductionResult("z3", "ranking", Verdict.UNKNOWN,
                                   time.perf_counter() - start, a + 1,
                                   f"{what}: Z3 answered {res}", None)
    return InductionResult("z3", "ranking", Verdict.PROVED, time.perf_counter() - start,
                           n_aircraft, f"{what}: UNSAT, the leader gets closer at each")


def _value(m: z3.ModelRef, e):
    v = m.eval(e, model_completion=True)
    if z3.is_int_value(v):
        return v.as_long()
    if z3.is_rational_value(v):
        return float(v.as_fraction())
    return z3.is_true(v)


def _span(cells: tuple[int, ...]) -> str:
    """``7..18`` for a run of consecutive cells, else the list."""
    c = sorted(cells)
    return f"{c[0]}..{c[-1]}" if c == list(range(c[0], c[-1] + 1)) else ",".join(map(str, c))


def _detail(n: int, queries: int, outcome: str) -> str:
    return (f"1-induction over every state of {n} aircraft satisfying W (unbounded time, every "
            f"real timing, every priority order): {outcome}; {queries} Z3 queries")


def _cti(m: z3.ModelRef, pre: list[_Air], post: list[_Air], step: _Step, a: int, kind: str,
         prop: str) -> dict:
    """A readable counterexample to induction."""
    def val(e):
        return _value(m, e)

    def state(air):
        return [{f: val(getattr(b, f)) for f in FIELDS} for b in air]

    return {"actor": a, "event": kind, "pre": state(pre), "post": state(post),
            "violations": [k for k in MONITORED[prop] if k in step.violations
                           and val(step.violations[k])]
            + (["stuck"] if any(val(x) for x in step.stuck) else []),
            "leftover_displaced": val(step.leftover)}


FIELDS = ("rank", "intr", "origin", "dest", "ph", "cur", "prev", "pend", "t", "nx", "dep")


def _pin(air: list[_Air], values: list[dict]) -> list:
    out = []
    for b, v in zip(air, values, strict=True):
        for f in FIELDS:
            term = getattr(b, f)
            out.append(term == (z3.BoolVal(bool(v[f])) if f == "intr" else v[f]))
    return out


class Replayer:
    """Concrete states and steps checked against this encoding (for replaying kernel plays).

    States are lists of :data:`FIELDS` dicts with times shifted so that the event is at 0 and
    ``Q = 4``. The symbolic W and step are built once per (property, actor, event kind) and
    reused with the values pinned in a solver scope."""

    def __init__(self, protocol: Protocol, n_aircraft: int = 4,
                 origins: tuple[int, ...] | None = None, dests: tuple[int, ...] | None = None):
        self.protocol, self.n = protocol, n_aircraft
        self.g = _geometry(protocol)
        self.origins = self.g.inside_cells if origins is None else tuple(origins)
        self.dests = self.g.inside_cells if dests is None else tuple(dests)
        self._w: dict = {}
        self._steps: dict = {}

    def _w_solver(self, prop: str):
        if prop not in self._w:
            air = [_Air(i, "") for i in range(self.n)]
            s = z3.Solver()
            s.add(*_domain(self.g, air),
                  *_invariant(self.g, air, 0, prop, self.origins, self.dests))
            self._w[prop] = (s, air)
        return self._w[prop]

    def _step_solver(self, actor: int, kind: str, exact: bool):
        key = (actor, kind, exact)
        if key not in self._steps:
            air = [_Air(i, "") for i in range(self.n)]
            step = _Step(self.protocol, self.g, air, actor, kind, exact_modes=exact)
            s = z3.Solver()
            s.add(*_domain(self.g, air), *step.guards, *step.constraints, *step.pick_ok,
                  z3.Not(step.leftover))
            self._steps[key] = (s, air, step)
        return self._steps[key]

    def ranking_fails(self, state: list[dict]) -> bool:
        """Does the ranking query (:func:`_ranking_fails`) hold of the event from ``state``?"""
        for a in range(self.n):
            if ("ranking", a) not in self._steps:
                air = [_Air(i, "") for i in range(self.n)]
                step = _Step(self.protocol, self.g, air, a, "flying", ranking=True)
                s = z3.Solver()
                s.add(*_domain(self.g, air),
                      *_invariant(self.g, air, 0, "no-stuck", self.origins, self.dests),
                      *_w_rank(self.g, air), *step.guards, *step.constraints,
                      *_ranking_fails(self.g, step, air, a))
                self._steps["ranking", a] = (s, air)
            s, air = self._steps["ranking", a]
            s.push()
            s.add(*_pin(air, state))
            out = s.check() == z3.sat
            s.pop()
            if out:
                return True
        return False

    def in_w(self, state: list[dict], prop: str) -> bool:
        check_property_name(prop)
        s, air = self._w_solver(prop)
        s.push()
        s.add(*_pin(air, state))
        out = s.check() == z3.sat
        s.pop()
        return out

    def is_step(self, pre: list[dict], post: list[dict], actor: int, kind: str,
                exact: bool = False) -> bool:
        """Whether ``post`` is a successor of ``pre`` by one event of ``actor`` (``exact``: in
        the no-stuck proof's step, rescue only when nothing is free)."""
        s, air, step = self._step_solver(actor, kind, exact)
        s.push()
        s.add(*_pin(air, pre))
        for b, v in zip(step.post, post, strict=True):
            for f in ("ph", "cur", "prev", "pend", "t", "nx", "dep"):
                if ((f == "nx" and v["ph"] != WAIT) or (f in ("cur", "prev", "t", "dep")
                                                        and v["ph"] == WAIT)
                        or (f == "pend" and v["ph"] != FLY)):
                    continue  # meaningless in that phase
                s.add(getattr(b, f) == v[f])
        out = s.check() == z3.sat
        s.pop()
        return out
