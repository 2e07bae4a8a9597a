"""Unbounded proofs of exclusivity and legality by 1-induction, encoded with OR-Tools CP-SAT.

``docs/protocols/collaborative.md`` ("Unbounded proofs of exclusivity and legality") states the
invariant ``W`` of the state between two events and the over-approximated event step; this
module is one encoding of that text. One CP-SAT model holds the whole state of ``n`` aircraft
as unknowns (ranks a permutation of ``0..n-1``, *any subset* of the aircraft intruders,
origins, destinations, phases, cells, times), the invariant ``W`` on it, one event step
(actor, wait/appear/enter/arrive, the monitor, the decision with an admissible pick chosen
nondeterministically, the displaced set, the re-negotiation cascade unrolled to ``n - 1``
slots) and the demand "the monitor sees a violation of the property during the step, or the
state after the step is outside ``W``". INFEASIBLE: the step is inductive. FEASIBLE: a
counterexample to induction (a CTI: a state in ``W`` that leaves it or violates the property;
it need not be reachable, so it proves nothing about the protocol and the verdict is UNKNOWN).

Times are integers; the argument that this loses nothing is in :func:`time_scale`. The rules
are labelled as the document labels them (R1–R9); as in the Z3 induction, R4's preference order
(with R8's strategic plans) is left open — the pick is any admissible candidate, exact on the
modes of R6 in the no-stuck model — and R9's horizon is not part of an unbounded step.
:mod:`.cpsat_harness` checks kernel plays against this encoding.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from fractions import Fraction
from typing import Any

import numpy as np
from ortools.sat.python import cp_model

from aamverify.collaborative.induction.invariant import PROVABLE, InductionResult
from aamverify.collaborative.lattice import tables
from aamverify.collaborative.protocol import Protocol
from aamverify.collaborative.vocabulary import KINDS, MONITOR_KINDS, PHASES, TimingView
from aamverify.errors import InputError
from aamverify.verdict import Verdict

__all__ = ["DOC_GAPS", "MONITOR", "PHASES", "PROPS", "Scale", "prove_step",
           "ranking_fails", "ranking_step", "time_scale",
           "w_rank_step"]

PROPS = PROVABLE
#: Monitor kinds of each property (the vocabulary's names; no-stuck: every monitor kind).
MONITOR = {"exclusivity": KINDS["exclusivity"], "legality": KINDS["legality"],
           "no-stuck": MONITOR_KINDS}
NONE = -1  # no cell (no prev, no pend, not appeared)
#: Where this encoding departs from the document's text, and why.
DOC_GAPS = (
    "W-intruder, as first written ('a waiting intruder's next is later than every waiting "
    "regular's next'), is false in the initial state of collab_rec's aligned phase: the "
    "intruder's first attempt is at tick 0, the regulars' departures too. So Init => W failed "
    "there and the induction did not cover that phase. Amended (the document now says this): "
    "a waiting regular j with the same origin as a waiting intruder i enters first, "
    "next_j < next_i or next_j = next_i and rank_j < rank_i. At a tie the regular of higher "
    "priority acts first (R2); an intruder entering a cell other than a waiting regular's "
    "origin is not constrained (the entry monitor and W-res cover it). The amended W is "
    "inductive, and Init satisfies it for both sets under every priority order.",
)


@dataclass(frozen=True)
class Scale:
    """Integer time: ``q`` ticks per cell, early release ``e``, times in ``[-bound, bound]``."""

    q: int
    e: int
    bound: int
    n_times: int


def time_scale(n_aircraft: int, view: TimingView, dep: bool = False) -> Scale:
    """The integer scale at which the model is exact for real-valued times (the protocol's
    ``view`` counted at this scale's ``q``: its early release ``e``).

    Every time comparison of the model is a difference constraint ``x - y < c`` or
    ``x - y <= c`` (``y`` possibly the event time ``tau = 0``) with ``c`` a multiple of
    ``u = Q/2`` and ``|c| <= 2Q``. The time unknowns are the ``n`` times before the step, the
    ``n`` after it and the next event time after it: ``N = 2n + 1``; with ``dep`` (no-stuck)
    also the ``n`` departure times before the step and the ``n`` after it: ``N = 4n + 1``.
    Take any real solution of the model and the comparisons it makes true or false: a
    conjunction of difference constraints (a false ``<`` is a ``>=``), feasible over the
    reals iff its constraint graph
    (``N + 1`` nodes) has no negative cycle and no zero cycle through a strict edge. Tighten
    each strict ``< c`` to ``<= c - 1`` tick: a simple cycle's weight, a multiple of ``u``,
    drops by at most ``N + 1`` ticks, fewer than ``u`` when ``u > N + 1``, so a positive cycle
    stays positive, a zero one turns negative exactly when it has a strict edge, a negative one
    stays negative: the tightened integer system is feasible iff the real one is, and its
    shortest-path solution is integral and makes the same comparisons true. With ``Q = 4M``,
    ``M = 2N + 1``, ``u = 2M > N + 1``. That solution puts no time more than ``N`` edges of
    weight at most ``2Q + 1`` from ``tau``: ``|x| <= N(2Q + 1) <= 2Q(N + 1)``, the domain bound.
    So every real state and step, however long ago an aircraft arrived or however late a
    waiting one next attempts, has an integer twin within the bound on which every comparison
    of the model has the same outcome; INFEASIBLE over these integers is INFEASIBLE over the
    reals.
    """
    n_times = (4 if dep else 2) * n_aircraft + 1
    m = 2 * n_times + 1
    q = 4 * m
    return Scale(q, view.at(q).e, 2 * q * (n_times + 1), n_times)


@dataclass
class _State:
    """CP-SAT variables of one state between events (``time`` = t when flying or arrived, next
    attempt when waiting)."""

    w: list
    f: list
    a: list
    cur: list
    prev: list
    pend: list
    time: list
    dep: list | None = None  # no-stuck only: the time it entered the airspace


@dataclass
class _Static:
    rank: list
    intruder: list
    origin: list
    dest: list


@dataclass
class _Step:
    post: _State
    act: list
    waits: list
    entered: list
    flags: dict
    ok: object
    deciders: list  # per slot: list of literals, one per aircraft
    picks: list  # per slot: pick variable
    displaced: list  # per slot: literals of the aircraft it displaced
    overflow: object
    tau_post: object
    has_event_post: object
    stuck: list = field(default_factory=list)  # per slot (exact step): its decider is stuck
    #: no-stuck model: per aircraft, its first decision's ``(cell, valid, admissible in mode
    #: 0, in mode 1)`` candidate slots (slot 0: the actor's decision, nothing locked yet)
    first: list = field(default_factory=list)
    blocked: Any = None  # the ranking query: the leader is blocked (:func:`ranking_fails`)


class _Builder:
    """Reified CP-SAT building blocks, with every atom cached so that it is built once."""

    def __init__(self, protocol: Protocol, n: int, doc_intruder: bool = False,
                 stuck: bool = False, origins: tuple[int, ...] | None = None,
                 dests: tuple[int, ...] | None = None, exact: bool = True,
                 ranking: bool = False):
        r = protocol.rules
        self.ranking = ranking  # the ranking query's push (:func:`ranking_fails`)
        self.n = n
        self.doc_intruder = doc_intruder
        self.stuck = stuck  # the no-stuck model: departure times, stuck decisions
        self.exact = stuck and exact  # the decision exact on modes
        self.rules = r
        self.tb = tables(protocol.model.airspace.radius, r.candidates)
        self.cells = int(self.tb.inside.shape[0])
        airspace = tuple(int(c) for c in np.flatnonzero(self.tb.inside))
        self.mission = {"origin": _cell_set(origins, airspace, "origins"),
                        "dest": _cell_set(dests, airspace, "dests")}
        self.sc = time_scale(n, protocol.ticks, stuck)
        self.q, self.e = self.sc.q, self.sc.e
        self.m = cp_model.CpModel()
        self.true = self.m.new_bool_var("true")
        self.m.add(self.true == 1)
        self.false = self.true.negated()
        self._cache: dict = {}
        self.n_time_vars = 0
        cand = set()
        for c in range(self.cells):
            for x in self.tb.candidates[c]:
                if x >= 0 and (self.tb.inside[x] or r.may_leave_lattice):
                    cand.add((c, int(x)))
            if r.may_hover:
                cand.add((c, c))
        adj = {(c, x) for c in range(self.cells) for x in range(self.cells)
               if self.tb.distance[c, x] == 1}
        #: (cell, destination, progress cell) triples: the neighbours inside the airspace
        #: closer to the destination (R11's progress cells)
        self.closer = [(c, d, x) for c, x in sorted(adj) for d in range(self.cells)
                       if self.tb.inside[x] and self.tb.distance[x, d] < self.tb.distance[c, d]]
        self.relations = {"cand": cand, "adj": adj,
                          "nb-in": {(c, x) for c, x in adj if self.tb.inside[x]}}

    # --- variables -------------------------------------------------------------------------
    def cell(self, name: str):
        return self.m.new_int_var(NONE, self.cells - 1, name)

    def tvar(self, name: str):
        self.n_time_vars += 1
        return self.m.new_int_var(-self.sc.bound, self.sc.bound, name)

    def state(self, tag: str) -> _State:
        n = self.n
        return _State([self.m.new_bool_var(f"{tag}w{i}") for i in range(n)],
                      [self.m.new_bool_var(f"{tag}f{i}") for i in range(n)],
                      [self.m.new_bool_var(f"{tag}a{i}") for i in range(n)],
                      [self.cell(f"{tag}cur{i}") for i in range(n)],
                      [self.cell(f"{tag}prev{i}") for i in range(n)],
                      [self.cell(f"{tag}pend{i}") for i in range(n)],
                      [self.tvar(f"{tag}t{i}") for i in range(n)],
                      [self.tvar(f"{tag}dep{i}") for i in range(n)] if self.stuck else None)

    def represent(self, s: _State) -> None:
        """Assume the state is well written (:func:`_form_patterns`); a step must keep it so,
        which :func:`prove_step` checks like ``W``."""
        _forbid(self, _form_patterns(self, s))

    def static(self) -> _Static:
        n = self.n
        rank = [self.m.new_int_var(0, n - 1, f"rank{i}") for i in range(n)]
        self.m.add_all_different(rank)
        return _Static(rank, [self.m.new_bool_var(f"intruder{i}") for i in range(n)],
                       [self.m.new_int_var(0, self.cells - 1, f"origin{i}") for i in range(n)],
                       [self.m.new_int_var(0, self.cells - 1, f"dest{i}") for i in range(n)])

    # --- literals --------------------------------------------------------------------------
    def and_(self, *given):
        lits = [x for x in given if x is not self.true]
        if any(x is self.false for x in lits):
            return self.false
        if not lits:
            return self.true
        if len(lits) == 1:
            return lits[0]
        key = ("and", tuple(sorted(x.index for x in lits)))
        if key not in self._cache:
            b = self.m.new_bool_var("and")
            self.m.add_bool_and(lits).only_enforce_if(b)
            self.m.add_bool_or([x.negated() for x in lits]).only_enforce_if(b.negated())
            self._cache[key] = b
        return self._cache[key]

    def or_(self, *lits):
        return self.and_(*[x.negated() for x in lits]).negated()

    def le(self, x, y, c: int):
        """``x - y <= c`` (``x`` or ``y`` None for 0), fully reified."""
        key = ("le", -1 if x is None else x.index, -1 if y is None else y.index, c)
        if key not in self._cache:
            b = self.m.new_bool_var("le")
            expr = (0 if x is None else x) - (0 if y is None else y)
            self.m.add(expr <= c).only_enforce_if(b)
            self.m.add(expr > c).only_enforce_if(b.negated())
            self._cache[key] = b
        return self._cache[key]

    def lt(self, x, y, c: int):
        """``x - y < c``."""
        return self.le(x, y, c - 1)

    def teq(self, x, y, c: int):
        """``x - y == c``."""
        return self.and_(self.le(x, y, c), self.le(x, y, c - 1).negated())

    def ceq(self, x, y):
        """Cell ``x == y`` (``y`` a variable or a constant), fully reified."""
        ky = y if isinstance(y, int) else ("v", y.index)
        key = ("ceq", x.index, ky)
        if not isinstance(y, int):
            alt = ("ceq", y.index, ("v", x.index))
            if alt in self._cache:
                return self._cache[alt]
        if key not in self._cache:
            b = self.m.new_bool_var("ceq")
            self.m.add(x == y).only_enforce_if(b)
            self.m.add(x != y).only_enforce_if(b.negated())
            self._cache[key] = b
        return self._cache[key]

    def rel(self, name: str, x, y):
        """``(x, y)`` in the cell relation ``name`` (pairs of cells; NONE is in no pair),
        fully reified by an allowed table under the literal and a forbidden one under its
        negation."""
        key = ("rel", name, x.index, y.index)
        if key not in self._cache:
            b = self.m.new_bool_var(name)
            pairs = sorted(self.relations[name])
            self.m.add_allowed_assignments([x, y], pairs).only_enforce_if(b)
            self.m.add_forbidden_assignments([x, y], pairs).only_enforce_if(b.negated())
            self._cache[key] = b
        return self._cache[key]

    def inside(self, x):
        key = ("inside", x.index)
        if key not in self._cache:
            b = self.m.new_bool_var("inside")
            rows = [(NONE, 0)] + [(c, int(self.tb.inside[c])) for c in range(self.cells)]
            self.m.add_allowed_assignments([x, b], rows)
            self._cache[key] = b
        return self._cache[key]

    def member(self, x, name: str):
        """``x`` is one of the set's mission cells ``name`` ("origin" or "dest")."""
        key = ("member", name, x.index)
        if key not in self._cache:
            b = self.m.new_bool_var(name)
            cells = self.mission[name]
            rows = [(NONE, 0)] + [(c, int(c in cells)) for c in range(self.cells)]
            self.m.add_allowed_assignments([x, b], rows)
            self._cache[key] = b
        return self._cache[key]

    def candidate_slots(self, c) -> list[tuple]:
        """The decision's candidates of an aircraft in cell ``c``, one ``(cell, valid)`` pair
        per slot of the candidate table (and the hover, if allowed); an invalid slot (padding,
        or outside the lattice) has cell NONE."""
        key = ("slots", c.index)
        if key in self._cache:
            return self._cache[key]
        cand = self.tb.candidates
        cols = [[(NONE, NONE, 0)] for _ in range(cand.shape[1] + int(self.rules.may_hover))]
        for x in range(self.cells):
            for k in range(cand.shape[1]):
                y = int(cand[x, k])
                ok = y >= 0 and (bool(self.tb.inside[y]) or self.rules.may_leave_lattice)
                cols[k].append((x, y, 1) if ok else (x, NONE, 0))
            if self.rules.may_hover:
                cols[-1].append((x, x, 1))
        out = []
        for rows in cols:
            y, v = self.cell("cand"), self.m.new_bool_var("valid")
            self.m.add_allowed_assignments([c, y, v], rows)
            out.append((y, v))
        self._cache[key] = out
        return out

    def flag(self, on: bool):
        return self.true if on else self.false

    def fix_equal(self, a, b, when) -> None:
        self.m.add(a == b).only_enforce_if(when)


def _cell_set(cells: tuple[int, ...] | None, airspace: tuple[int, ...], what: str
              ) -> frozenset[int]:
    """The mission cells ``cells`` (None: every airspace cell), checked."""
    if cells is None:
        return frozenset(airspace)
    bad = [c for c in cells if c not in airspace]
    if not cells or bad:
        raise InputError(f"{what}: every cell must be an airspace cell (0..{max(airspace)}); "
                         f"got {list(cells)}")
    return frozenset(int(c) for c in cells)


def _form_patterns(b: _Builder, s: _State) -> list[tuple[str, list]]:
    """How a state is written (not part of ``W``, but assumed of the state before a step and
    so checked after it): one phase; a waiting aircraft has no cell, prev or pend; an arrived
    one no pend; a flying or arrived one is in a cell."""
    out = []
    for i in range(b.n):
        ph = (s.w[i], s.f[i], s.a[i])
        out.append((f"form: V{i} has no phase", [x.negated() for x in ph]))
        out += [(f"form: V{i} has two phases", [ph[x], ph[y]]) for x, y in ((0, 1), (0, 2), (1, 2))]
        out += [(f"form: waiting V{i} has a cell", [s.w[i], b.ceq(v, NONE).negated()])
                for v in (s.cur[i], s.prev[i], s.pend[i])]
        out.append((f"form: arrived V{i} has a pend", [s.a[i], b.ceq(s.pend[i], NONE).negated()]))
        out.append((f"form: V{i} appeared but is in no cell", [s.w[i].negated(),
                                                                b.ceq(s.cur[i], NONE)]))
    return out


def _holds(b: _Builder, st: _Static, s: _State, i: int, e: int) -> list[tuple]:
    """The holds of aircraft ``i`` (doc, "State between events"): (exists, cell, start, end)
    with start and end offsets from ``s.time[i]``; ``e`` the early release (0 for W-res)."""
    q = b.q
    return [(b.or_(s.f[i], s.a[i]), s.cur[i], 0, q - e),  # R1, R7: the cell it entered
            (b.and_(s.f[i], b.ceq(s.pend[i], NONE).negated()), s.pend[i], q,
             2 * q - e),  # R4: its reserved next cell
            (b.and_(s.w[i], st.intruder[i].negated()), st.origin[i], 0,
             q - e)]  # R3: a waiting regular's filed origin


def _w_patterns(b: _Builder, st: _Static, s: _State, tau, has_event, prop: str
                ) -> list[tuple[str, list]]:
    """``W`` as forbidden patterns: each (name, literals) whose conjunction ``W`` forbids.
    ``tau`` is the state's next event time (None for 0). ``no-stuck`` is W-stuck: the parts
    of both other properties, W-depart and W-mission."""
    n, q = b.n, b.q
    out: list[tuple[str, list]] = []
    t = s.time
    for i in range(n):  # W-time
        out.append((f"W-time: V{i} flying without a pend", [s.f[i], b.ceq(s.pend[i], NONE)]))
        out.append((f"W-time: V{i} flying, t > tau", [s.f[i], b.lt(tau, t[i], 0)]))
        out.append((f"W-time: V{i} flying, tau > t + Q", [s.f[i], b.lt(t[i], tau, -q)]))
        out.append((f"W-time: V{i} arrived, t > tau", [has_event, s.a[i], b.lt(tau, t[i], 0)]))
        out.append((f"W-time: V{i} waiting, next < tau", [s.w[i], b.lt(t[i], tau, 0)]))
    if prop in ("exclusivity", "no-stuck"):
        for i in range(n):
            for j in range(i + 1, n):
                for hi, (ei, ci, si, fi) in enumerate(_holds(b, st, s, i, 0)):
                    for hj, (ej, cj, sj, fj) in enumerate(_holds(b, st, s, j, 0)):
                        names = ("cur", "pend", "origin")
                        out.append((f"W-res: V{i} {names[hi]} and V{j} {names[hj]} overlap",
                                    [ei, ej, b.ceq(ci, cj), b.lt(t[i], t[j], fj - si),
                                     b.lt(t[j], t[i], fi - sj)]))
                out.append((f"W-edge: V{i} and V{j} about to swap",
                            [s.f[i], s.f[j], b.teq(t[i], t[j], 0),
                             b.ceq(s.pend[i], NONE).negated(), b.ceq(s.pend[i], s.cur[j]),
                             b.ceq(s.pend[j], s.cur[i])]))
            for j in range(n):
                if j == i:
                    continue
                out.append((f"W-edge: V{j} crossed from V{i}'s pend into V{i}'s cell",
                            [s.f[i], b.or_(s.f[j], s.a[j]), b.teq(t[j], t[i], q),
                             b.ceq(s.pend[i], NONE).negated(), b.ceq(s.cur[j], s.cur[i]),
                             b.ceq(s.prev[j], s.pend[i])]))
                both = [s.w[i], st.intruder[i], s.w[j], st.intruder[j].negated()]
                if b.doc_intruder:  # W-intruder as first written (DOC_GAPS)
                    out.append((f"W-intruder: waiting intruder V{i} not after waiting "
                                f"regular V{j}", [*both, b.le(t[i], t[j], 0)]))
                    continue
                # the amended W-intruder (DOC_GAPS; the document's): on a shared origin the
                # waiting regular enters first, or at the same time with higher priority
                same = b.ceq(st.origin[i], st.origin[j])
                out.append((f"W-intruder: waiting intruder V{i} before waiting regular V{j} "
                            "on its origin", [*both, same, b.lt(t[i], t[j], 0)]))
                out.append((f"W-intruder: waiting intruder V{i} ties with waiting regular V{j} "
                            "of lower priority on its origin",
                            [*both, same, b.teq(t[i], t[j], 0), b.lt(st.rank[i], st.rank[j], 0)]))
    if prop in ("legality", "no-stuck"):
        for i in range(n):
            out.append((f"W-leg: V{i}'s pend is not a neighbour inside",
                        [s.f[i], b.rel("nb-in", s.cur[i], s.pend[i]).negated()]))
            out.append((f"W-leg: V{i} outside the lattice",
                        [b.or_(s.f[i], s.a[i]), b.inside(s.cur[i]).negated()]))
            out.append((f"W-leg: waiting V{i}'s origin outside",
                        [s.w[i], b.inside(st.origin[i]).negated()]))
    if prop == "no-stuck":
        out += _depart_patterns(b, st, s)
    return out


def _depart_patterns(b: _Builder, st: _Static, s: _State) -> list[tuple[str, list]]:
    """W-depart and W-mission (doc, "No stuck state")."""
    n, q, t, dep = b.n, b.q, s.time, s.dep
    assert dep is not None  # W-depart is a no-stuck pattern: its states carry dep
    out: list[tuple[str, list]] = []
    reg = [b.and_(s.w[i], st.intruder[i].negated()) for i in range(n)]  # a waiting regular
    for i in range(n):
        entered = b.or_(s.f[i], s.a[i])
        out.append((f"W-depart: V{i} entered after it entered its cell",
                    [entered, b.lt(t[i], dep[i], 0)]))
        out.append((f"W-mission: V{i}'s origin is no mission origin",
                    [b.member(st.origin[i], "origin").negated()]))
        out.append((f"W-mission: V{i}'s destination is no mission destination",
                    [b.member(st.dest[i], "dest").negated()]))
        for j in range(n):
            if j == i:
                continue
            out.append((f"W-depart: waiting regulars V{i} and V{j} a cell time apart or more",
                        [reg[i], reg[j], b.lt(t[i], t[j], q).negated()]))
            out.append((f"W-depart: waiting regular V{i} after waiting intruder V{j}",
                        [reg[i], s.w[j], st.intruder[j], b.lt(t[j], t[i], 0)]))
            out.append((f"W-depart: waiting regular V{i} a cell time or more after V{j} "
                        "entered",
                        [reg[i], b.or_(s.f[j], s.a[j]), b.lt(t[i], dep[j], q).negated()]))
    return out


def _next_event(b: _Builder, s: _State):
    """``(tau, has_event)``: the next event time of ``s`` as a variable (the smallest attempt
    of a waiting aircraft or boundary of a flying one) and whether there is one."""
    tau = b.tvar("tau")
    elig = [b.or_(s.w[i], s.f[i]) for i in range(b.n)]
    has = b.or_(*elig)
    sel = [b.m.new_bool_var(f"sel{i}") for i in range(b.n)]
    b.m.add(sum(sel) == 1).only_enforce_if(has)
    b.m.add(sum(sel) == 0).only_enforce_if(has.negated())
    b.m.add(tau == 0).only_enforce_if(has.negated())
    for i in range(b.n):
        b.m.add(tau <= s.time[i]).only_enforce_if(s.w[i])
        b.m.add(tau <= s.time[i] + b.q).only_enforce_if(s.f[i])
        b.m.add_implication(sel[i], elig[i])
        b.m.add(tau == s.time[i]).only_enforce_if([sel[i], s.w[i]])
        b.m.add(tau == s.time[i] + b.q).only_enforce_if([sel[i], s.f[i]])
    return tau, has


def _step(b: _Builder, st: _Static, s: _State) -> _Step:
    """One event from ``s`` at ``tau = 0`` (doc, "One event (the step)"). In the no-stuck
    model (``b.stuck``) also the departure times, a stuck literal per decision slot (true only
    when its decider has no admissible candidate, the earlier picks admissible) and, with
    ``b.exact``, the decision exact on modes (doc, "No stuck state")."""
    m, n, q, e, r = b.m, b.n, b.q, b.e, b.rules
    t = s.time
    # R2: the actor has the smallest event time (0), then the smallest rank.
    act = [m.new_bool_var(f"act{i}") for i in range(n)]
    m.add_exactly_one(act)
    zero = []
    for i in range(n):
        m.add(t[i] >= 0).only_enforce_if(s.w[i])
        m.add(t[i] >= -q).only_enforce_if(s.f[i])
        zero.append(b.or_(b.and_(s.w[i], b.teq(t[i], None, 0)),
                          b.and_(s.f[i], b.teq(t[i], None, -q))))
        m.add_implication(act[i], zero[i])
    for i in range(n):
        for j in range(n):
            if i != j:
                m.add(st.rank[i] < st.rank[j]).only_enforce_if([act[i], zero[j]])
    post = b.state("post_")
    p = post
    waits, entered, arrives, appears = [], [], [], []
    for i in range(n):
        taken = []
        for j in range(n):
            if j == i:
                continue
            busy = b.or_(s.f[j], s.a[j])
            # R8: the intruder's entry cell taken by a hold of j over [t_j, t_j + Q - E) or
            # [t_j + Q, t_j + 2Q - E) against [0, Q) (R1, R4, R7)
            taken.append(b.and_(busy, b.ceq(s.cur[j], st.origin[i]),
                                b.lt(None, t[j], q - e), b.lt(t[j], None, q)))
            taken.append(b.and_(busy, b.ceq(s.pend[j], NONE).negated(),
                                b.ceq(s.pend[j], st.origin[i]),
                                b.lt(None, t[j], 2 * q - e), b.lt(t[j], None, 0)))
        wt = b.and_(s.w[i], st.intruder[i], b.or_(*taken)) if r.intruder_waits else b.false
        waits.append(wt)
        appears.append(b.and_(s.w[i], wt.negated()))
        arrives.append(b.and_(s.f[i], b.ceq(s.pend[i], st.dest[i])))
        entered.append(b.and_(act[i], wt.negated()))
        na = act[i].negated()
        for x, y in ((p.w, s.w), (p.f, s.f), (p.a, s.a), (p.cur, s.cur), (p.prev, s.prev),
                     (p.time, s.time)):
            b.fix_equal(x[i], y[i], na)
        wa = [act[i], wt]
        m.add(p.w[i] == 1).only_enforce_if(wa)
        m.add(p.cur[i] == NONE).only_enforce_if(wa)
        m.add(p.prev[i] == NONE).only_enforce_if(wa)
        m.add(p.time[i] >= 1).only_enforce_if(wa)  # retries at any later time
        ap = [act[i], appears[i]]  # R3, R8: it enters its origin
        m.add(p.f[i] == 1).only_enforce_if(ap)
        m.add(p.cur[i] == st.origin[i]).only_enforce_if(ap)
        m.add(p.prev[i] == NONE).only_enforce_if(ap)
        m.add(p.time[i] == 0).only_enforce_if(ap)
        fl = [act[i], s.f[i]]  # R1: at the end of its hold it enters its reserved cell
        m.add(p.prev[i] == s.cur[i]).only_enforce_if(fl)
        m.add(p.cur[i] == s.pend[i]).only_enforce_if(fl)
        m.add(p.time[i] == 0).only_enforce_if(fl)
        m.add(p.a[i] == arrives[i]).only_enforce_if(fl)
        m.add(p.f[i] + arrives[i] == 1).only_enforce_if(fl)
        m.add(p.w[i] == 0).only_enforce_if(fl)
        m.add_exactly_one([p.w[i], p.f[i], p.a[i]]).only_enforce_if(act[i])
        m.add_implication(act[i], s.a[i].negated())
        if b.stuck:  # dep: set to tau when it appears
            assert p.dep is not None and s.dep is not None
            now = b.and_(act[i], appears[i])
            m.add(p.dep[i] == 0).only_enforce_if(now)
            m.add(p.dep[i] == s.dep[i]).only_enforce_if(now.negated())
    # The monitor (R1, R7) at the actor entering cur' from prev' at 0, against the others'
    # state: legality, then the physical holds (no early release).
    kinds: dict[str, list] = {k: [] for k in ("illegal-move", "left-lattice", "cell-clash",
                                              "edge-clash")}
    for i in range(n):
        has_from = b.ceq(p.prev[i], NONE).negated()
        kinds["illegal-move"].append(b.and_(entered[i], has_from,
                                            b.rel("adj", p.prev[i], p.cur[i]).negated()))
        kinds["left-lattice"].append(b.and_(entered[i], b.inside(p.cur[i]).negated()))
        cc, ec = [], []
        for j in range(n):
            if j == i:
                continue
            busy = b.or_(s.f[j], s.a[j])
            cc.append(b.and_(busy, b.ceq(s.cur[j], p.cur[i]), b.lt(None, t[j], q)))
            ec.append(b.and_(busy, b.teq(t[j], None, 0), b.ceq(s.cur[j], p.prev[i]),
                             b.ceq(s.prev[j], p.cur[i])))
        kinds["cell-clash"].append(b.and_(entered[i], b.or_(*cc)))
        kinds["edge-clash"].append(b.and_(entered[i], has_from, b.or_(*ec)))
    flags = {k: b.or_(*v) for k, v in kinds.items()}
    ok = m.new_bool_var("ok")
    for v in flags.values():
        m.add_implication(ok, v.negated())
    # Decisions (R4-R6): slot 0 the actor, then the displaced, highest priority first (R5).
    pt = p.time
    pend = [b.cell(f"pend0_{j}") for j in range(n)]
    for j in range(n):
        m.add(pend[j] == NONE).only_enforce_if(act[j])
        m.add(pend[j] == s.pend[j]).only_enforce_if(act[j].negated())
    locked = [b.false] * n
    marked = [b.false] * n
    dec0 = [b.and_(act[i], b.or_(appears[i], b.and_(s.f[i], arrives[i].negated())))
            for i in range(n)]
    slots = n if r.notify_preempted else 1  # uninformed displaced aircraft never decide
    busy_p = [b.or_(p.f[j], p.a[j]) for j in range(n)]
    ns = [b.lt(None, pt[j], q) for j in range(n)]  # j's pend has not started: t_j + Q > 0
    deciders, picks, displaced = [], [], []
    first: list = [[] for _ in range(n)]
    # en[slot]: the slot's pick must be admissible (a step without a stuck decision, or an
    # earlier slot than the stuck one); stuck[slot]: the slot's decider is stuck.
    en = [m.new_bool_var(f"en{k}") for k in range(slots)] if b.stuck else [ok] * slots
    stuck = [m.new_bool_var(f"stuck{k}") for k in range(slots)] if b.stuck else []
    for k in range(len(stuck)):
        m.add_implication(ok, en[k])
        for k0 in range(k):
            m.add_implication(stuck[k], en[k0])
    higher = [[b.lt(st.rank[i], st.rank[j], 0) for j in range(n)] for i in range(n)]
    # R11 (progress variant): the leader's round may instead be a push, in the no-stuck model
    # only (a push round's picks are admissible in mode 1, which the coarse pick of the other
    # two allows already): the leader takes a progress cell, every pick of the round is any
    # admissible in mode 1 (the backtracking may try any), and a push that strands someone is
    # undone in the protocol, so no decision of a push round is stuck.
    # The ranking query (``b.ranking``) plays the push itself, the re-negotiations exact on
    # modes (the protocol's first attempt) and their stuck decisions counted.
    push = b.false
    if b.exact and r.leader_push:
        push = b.true if b.ranking else m.new_bool_var("push")
        for i in range(n):
            for j in range(n):
                if j != i:  # only the leader, the highest priority in flight, pushes
                    m.add_bool_or([s.f[j].negated(), higher[j][i].negated()]
                                  ).only_enforce_if([push, act[i]])

    def blocks(i: int, j: int, z, pend: list) -> tuple:
        """``(hard, pend block)`` of ``j`` against ``i``'s candidate ``z``: a hold of its
        cell (R1, R7) or filed origin (R3); its pend or the opposite crossing (R4)."""
        has_p = b.ceq(pend[j], NONE).negated()
        hit = b.and_(has_p, b.ceq(pend[j], z), b.lt(pt[i], pt[j], q - e),
                     b.lt(pt[j], pt[i], q))
        swap = (b.and_(has_p, b.ceq(pend[j], p.cur[i]), b.ceq(p.cur[j], z),
                       b.teq(pt[i], pt[j], 0)) if r.edge_reservations else b.false)
        hold_ovl = b.and_(b.lt(pt[i], pt[j], -e), b.lt(pt[j], pt[i], 2 * q))
        r3 = b.and_(p.w[j], st.intruder[j].negated(), b.ceq(st.origin[j], z), hold_ovl)
        ch = b.and_(busy_p[j], b.ceq(p.cur[j], z), hold_ovl)
        return b.or_(r3, ch), b.or_(hit, swap)

    for slot in range(slots):
        if slot == 0:
            d = dec0
        else:
            d = [m.new_bool_var(f"d{slot}_{j}") for j in range(n)]
            anyone = b.or_(*marked)
            m.add(sum(d) == 1).only_enforce_if(anyone)
            m.add(sum(d) == 0).only_enforce_if(anyone.negated())
            for j in range(n):
                m.add_implication(d[j], marked[j])
                for k in range(n):
                    if k != j:
                        m.add(st.rank[j] < st.rank[k]).only_enforce_if([d[j], marked[k]])
        x = m.new_int_var(0, b.cells - 1, f"pick{slot}")  # type: ignore[assignment]
        disp_by: list[list] = [[] for _ in range(n)]
        stuck_here: list = []
        sel: list = []  # no-stuck: the candidate slot picked
        for i in range(n):
            # soft[mode][j]: j's pend block does not count in mode 0 (R5: pre-emption) / 1 (R6:
            # rescue); locked: each aircraft decides at most once per round (R6)
            free = [b.and_(ns[j], locked[j].negated()) if j != i else b.false for j in range(n)]
            soft = [[b.and_(free[j], b.flag(r.preemption), higher[i][j]) for j in range(n)],
                    [b.and_(free[j], b.or_(b.and_(b.flag(r.preemption), higher[i][j]),
                                           b.flag(r.rescue))) for j in range(n)]]
            others = [j for j in range(n) if j != i]
            if not b.stuck:  # the coarse pick: any candidate cell without a hard block
                m.add_bool_or([b.rel("cand", p.cur[i], x)]).only_enforce_if([en[slot], d[i]])
                for j in others:
                    hard, pblock = blocks(i, j, x, pend)
                    m.add_bool_or([b.or_(hard, b.and_(pblock, soft[1][j].negated())).negated()]
                                ).only_enforce_if([en[slot], d[i]])
                    disp_by[j].append(b.and_(d[i], p.f[j], pblock, ns[j], locked[j].negated()))
                continue
            # The no-stuck model: the pick is one of the candidate slots, admissible in mode 1,
            # and in mode 0 if any slot is (exact); stuck when no slot is admissible.
            cands = b.candidate_slots(p.cur[i])
            if not sel:
                sel += [m.new_bool_var(f"sel{slot}_{k}") for k in range(len(cands))]
                m.add_exactly_one(sel).only_enforce_if(en[slot])
            adm: list[list] = [[], []]
            for k, (y, valid) in enumerate(cands):
                bl = {j: blocks(i, j, y, pend) for j in others}
                for mode in (0, 1):
                    adm[mode].append(b.and_(valid, *[
                        b.or_(bl[j][0], b.and_(bl[j][1], soft[mode][j].negated())).negated()
                        for j in others]))
                if slot == 0:
                    first[i].append((y, valid, adm[0][k], adm[1][k]))
                chosen = [en[slot], d[i], sel[k]]
                m.add(x == y).only_enforce_if(chosen)
                m.add_implication(b.and_(*chosen), adm[1][k])
                for j in others:
                    disp_by[j].append(b.and_(*chosen, p.f[j], bl[j][1], ns[j],
                                             locked[j].negated()))
            coarse = b.flag(slot == 0) if b.ranking and r.leader_push else push
            if b.exact:
                any0 = b.or_(*adm[0])
                for k in range(len(cands)):
                    m.add_implication(b.and_(en[slot], d[i], sel[k], any0, coarse.negated()),
                                      adm[0][k])
                if slot == 0 and r.leader_push:  # R11: the pushing leader gets closer
                    m.add_allowed_assignments([p.cur[i], st.dest[i], x], b.closer  # type: ignore[list-item]
                                              ).only_enforce_if([en[slot], d[i], push])
            counts = b.true if b.ranking else push.negated()  # a failed push is undone
            stuck_here.append(b.and_(d[i], counts, b.or_(*adm[1]).negated()))  # R6: stuck
        if b.stuck:
            m.add_implication(stuck[slot], b.or_(*stuck_here))
        new = [b.or_(*disp_by[j]) for j in range(n)]
        nxt = [b.cell(f"pend{slot + 1}_{j}") for j in range(n)]
        for j in range(n):
            m.add(nxt[j] == x).only_enforce_if(d[j])
            m.add(nxt[j] == pend[j]).only_enforce_if(d[j].negated())
        deciders.append(d)
        picks.append(x)
        displaced.append(new)
        marked = [b.or_(b.and_(marked[j], d[j].negated()), new[j]) for j in range(n)]
        locked = [b.or_(locked[j], d[j]) for j in range(n)]
        pend = nxt
    overflow = b.or_(*marked) if r.notify_preempted else b.false
    for j in range(n):
        m.add(p.pend[j] == pend[j])
    tau_post, has_post = _next_event(b, p)
    return _Step(p, act, waits, entered, flags, ok, deciders, picks, displaced, overflow,
                 tau_post, has_post, stuck, first)


def ranking_fails(b: _Builder, st: _Static, pre: _State, step: _Step, part: str = "all"
                  ) -> None:
    """The ranking query (doc, "Termination by a ranking function"): the next event is a
    decision of the leader after the departures (its entry into a cell other than its
    destination, every aircraft appeared, none in flight of higher priority), and either every
    progress cell of that cell is hard-blocked for its request (*blocked*: no admissible pick
    in mode 1, so no rule can bring it closer) or its push (``step`` built with
    ``b.ranking``) strands an aircraft whose re-negotiation takes its preferred mode, or
    outruns the unrolling. Without R11 (``leader_push = false``): no progress cell is
    admissible in mode 0, where R4 would pick the nearest. Needs the ranking builder."""
    if not b.ranking:
        raise ValueError("the ranking query needs a builder made with ranking=True")
    m, n = b.m, b.n
    higher = [[b.lt(st.rank[i], st.rank[j], 0) for j in range(n)] for i in range(n)]
    _forbid(b, _rank_patterns(b, st, pre))  # W-rank
    blocked = []
    for i in range(n):
        m.add(pre.w[i] == 0)  # after the departures
        act = step.act[i]
        m.add_implication(act, pre.f[i])
        m.add(pre.pend[i] != st.dest[i]).only_enforce_if(act)
        for j in range(n):
            if j != i:
                m.add_bool_or([pre.f[j].negated(), higher[j][i].negated()]).only_enforce_if(act)
        clauses = []
        for y, valid, adm0, adm1 in step.first[i]:
            closer = m.new_bool_var("closer")
            m.add_allowed_assignments([step.post.cur[i], st.dest[i], y], b.closer
                                      ).only_enforce_if(closer)
            m.add_forbidden_assignments([step.post.cur[i], st.dest[i], y], b.closer
                                        ).only_enforce_if(closer.negated())
            # without R11 the leader's pick is R4's, the nearest of mode 0 (R10 guards no one
            # for the leader), so it fails when no progress cell is free in mode 0
            adm = adm1 if b.rules.leader_push else adm0
            clauses.append(b.or_(valid.negated(), closer.negated(), adm.negated()))
        blocked.append(b.and_(act, *clauses))
    step.blocked = b.or_(*blocked)
    if b.rules.leader_push and part != "blocked":
        m.add_bool_or([step.blocked, *step.stuck, b.and_(step.ok, step.overflow)])
    else:
        m.add_bool_or([step.blocked])


def _rank_patterns(b: _Builder, st: _Static, s: _State) -> list[tuple[str, list]]:
    """W-rank's violations (doc, "Termination by a ranking function"): origin and destination
    equal; an arrived aircraft away from its destination, a flying one at it; one that came
    from a non-neighbour, from outside the airspace or less than one cell time after it
    appeared; one that came from nowhere but is not in its origin or entered it later than it
    appeared."""
    assert s.dep is not None, "W-rank needs the no-stuck model's departure times"
    out = []
    for i in range(b.n):
        at = b.ceq(s.cur[i], st.dest[i])
        busy = b.or_(s.f[i], s.a[i])
        came = b.and_(busy, b.ceq(s.prev[i], NONE).negated())
        fresh = b.and_(busy, b.ceq(s.prev[i], NONE))
        out += [("W-rank mission", [b.ceq(st.origin[i], st.dest[i])]),
                ("W-rank arrived", [s.a[i], at.negated()]), ("W-rank flying", [s.f[i], at]),
                ("W-rank prev", [came, b.rel("adj", s.prev[i], s.cur[i]).negated()]),
                ("W-rank prev inside", [came, b.inside(s.prev[i]).negated()]),
                ("W-rank dep", [came, b.le(s.dep[i], s.time[i], -b.q).negated()]),
                ("W-rank origin", [fresh, b.ceq(s.cur[i], st.origin[i]).negated()]),
                ("W-rank appeared", [fresh, b.teq(s.dep[i], s.time[i], 0).negated()])]
    return out


def w_rank_step(protocol: Protocol, n_aircraft: int = 4, time_limit_s: float = 60.0,
                origins: tuple[int, ...] | None = None, dests: tuple[int, ...] | None = None,
                workers: int = 1) -> InductionResult:
    """W-rank is inductive relative to W-stuck: no W-stuck state satisfying W-rank has a
    completed event (the coarse pick: any admissible, so R11's push rounds too) after which
    W-rank fails. With the no-stuck proof and ``Init ⇒ W-rank`` it holds in every reachable
    state."""
    start = time.perf_counter()
    b = _Builder(protocol, n_aircraft, False, True, origins, dests, exact=False)
    st = b.static()
    for i, r in enumerate(st.rank):
        b.m.add(r == i)
    pre = b.state("")
    b.represent(pre)
    _forbid(b, _w_patterns(b, st, pre, None, b.true, "no-stuck") + _rank_patterns(b, st, pre))
    step = _step(b, st, pre)
    b.m.add(step.ok == 1)
    b.m.add_bool_or([step.overflow.negated()])  # type: ignore[attr-defined]
    b.m.add_bool_or(_violations(b, _rank_patterns(b, st, step.post)))
    solver = _solver(time_limit_s - (time.perf_counter() - start), workers)
    status = solver.solve(b.m)
    wall = time.perf_counter() - start
    if status == cp_model.INFEASIBLE:
        return InductionResult("cpsat", "w-rank", Verdict.PROVED, wall, 1,
                               "W-rank relative to W-stuck: INFEASIBLE, inductive")
    return InductionResult("cpsat", "w-rank", Verdict.UNKNOWN, wall, 1,
                           f"W-rank relative to W-stuck: {solver.status_name(status)}")


def ranking_step(protocol: Protocol, n_aircraft: int = 4, time_limit_s: float = 60.0,
                 origins: tuple[int, ...] | None = None, dests: tuple[int, ...] | None = None,
                 workers: int = 1, part: str = "all") -> InductionResult:
    """Is there a W-stuck state whose next event is a decision of the leader that may leave it
    no closer (:func:`ranking_fails`; ``part = "blocked"``: the blocked half only)? PROVED
    (INFEASIBLE): at every decision of its own after
    the departures the leader has a progress cell and its push onto any of them completes at
    the first attempt. Otherwise UNKNOWN with the state, which need not be reachable (the
    kernel's plays decide that)."""
    start = time.perf_counter()
    b = _Builder(protocol, n_aircraft, False, True, origins, dests, True, ranking=True)
    st = b.static()
    for i, r in enumerate(st.rank):
        b.m.add(r == i)
    pre = b.state("")
    b.represent(pre)
    _forbid(b, _w_patterns(b, st, pre, None, b.true, "no-stuck"))
    step = _step(b, st, pre)
    ranking_fails(b, st, pre, step, part)
    solver = _solver(time_limit_s - (time.perf_counter() - start), workers)
    status = solver.solve(b.m)
    wall = time.perf_counter() - start
    what = (f"the leader's decisions after the departures, over every W-stuck state of "
            f"{n_aircraft} aircraft (Q = {b.q} ticks)")
    if status == cp_model.INFEASIBLE:
        return InductionResult("cpsat", "ranking", Verdict.PROVED, wall, 1,
                               f"{what}: INFEASIBLE, the leader gets closer at each")
    if status in (cp_model.FEASIBLE, cp_model.OPTIMAL):
        actor = [solver.boolean_value(x) for x in step.act].index(True)
        why = ("blocked" if solver.boolean_value(step.blocked)
               else "its push strands an aircraft")
        return InductionResult("cpsat", "ranking", Verdict.UNKNOWN, wall, 1,
                               f"{what}: FEASIBLE, V{actor} {why} (a W-state; reachability "
                               "is the kernel's)",
                               {"actor": f"V{actor}", "why": why,
                                "time_unit": f"Q = {b.q} ticks",
                                "pre": _decode_state(solver, st, pre, b.q, b.n)})
    return InductionResult("cpsat", "ranking", Verdict.UNKNOWN, wall, 1,
                           f"{what}: solver {solver.status_name(status)} within "
                           f"{time_limit_s:g} s")


def _forbid(b: _Builder, patterns: list[tuple[str, list]]) -> None:
    for _, lits in patterns:
        b.m.add_bool_or([x.negated() for x in lits])


def _violations(b: _Builder, patterns: list[tuple[str, list]]) -> list:
    """One literal per pattern, true only if the pattern holds (a violation of W)."""
    out = []
    for _, lits in patterns:
        v = b.m.new_bool_var("viol")
        b.m.add_bool_and(lits).only_enforce_if(v)
        out.append(v)
    return out


def _check_prop(prop: str) -> None:
    if prop not in PROPS:
        raise InputError(f"induction property {prop!r}: allowed {', '.join(PROPS)} (termination "
                         "needs the bounded engines)")


def _solver(time_limit_s: float, workers: int = 1) -> cp_model.CpSolver:
    """CP-SAT on at most two workers (shared machines); presolve's probing and symmetry
    search cost more than they save on these models (measured)."""
    s = cp_model.CpSolver()
    s.parameters.num_workers = min(2, max(1, workers))
    s.parameters.max_time_in_seconds = max(0.01, time_limit_s)
    s.parameters.cp_model_probing_level = 0
    s.parameters.symmetry_level = 0
    return s


def prove_step(protocol: Protocol, prop: str, n_aircraft: int = 4,
               time_limit_s: float = 60.0, by_rank: bool = True,
               doc_intruder: bool = False, workers: int = 1,
               origins: tuple[int, ...] | None = None, dests: tuple[int, ...] | None = None,
               exact_modes: bool = True) -> InductionResult:
    """Is ``W`` inductive for ``prop`` over one event step of ``n_aircraft`` aircraft?
    PROVED when no state in ``W`` has a step that violates ``prop`` (the monitor) or leaves
    ``W``; otherwise UNKNOWN, with the CTI when there is one.

    ``no-stuck`` (doc, "No stuck state"): no state in W-stuck has a step with a monitor
    violation of any kind, a stuck decision, or a post-state outside W-stuck; the decision is
    exact on modes (``exact_modes=False``: the coarser pick of the other two, which does not
    prove it). ``origins`` and ``dests`` are W-mission's cells (default: every airspace cell).

    Every constraint is built alike for every aircraft and pair, so the model is symmetric
    under renaming the aircraft; ``by_rank`` names them by rank (``rank_i = i``), which loses
    no state and spares the solver the ``n!`` symmetric copies. ``by_rank=False`` leaves the
    ranks an unknown permutation. ``doc_intruder`` uses W-intruder as first written
    instead of the amended one (:data:`DOC_GAPS`). ``workers``: CP-SAT workers (1 or 2)."""
    _check_prop(prop)
    if not 1 <= n_aircraft <= 8:
        raise InputError(f"n_aircraft = {n_aircraft}: allowed 1..8")
    start = time.perf_counter()
    b = _Builder(protocol, n_aircraft, doc_intruder, prop == "no-stuck", origins, dests,
                 exact_modes)
    st = b.static()
    if by_rank:
        for i, r in enumerate(st.rank):
            b.m.add(r == i)
    pre = b.state("")
    b.represent(pre)
    _forbid(b, _w_patterns(b, st, pre, None, b.true, prop))
    step = _step(b, st, pre)
    post_pats = (_w_patterns(b, st, step.post, step.tau_post, step.has_event_post, prop)
                 + _form_patterns(b, step.post))
    viol = _violations(b, post_pats)
    post_bad = b.and_(step.ok, b.or_(*viol, step.overflow))
    b.m.add_bool_or([step.flags[k] for k in MONITOR[prop]] + step.stuck + [post_bad])
    assert b.n_time_vars == b.sc.n_times, "time_scale counts the time unknowns"
    solver = _solver(time_limit_s - (time.perf_counter() - start), workers)
    status = solver.solve(b.m)
    wall = time.perf_counter() - start
    what = (f"1-induction of {prop} over one event of {n_aircraft} aircraft (every rank "
            f"permutation, any intruder subset, every real timing; Q = {b.q} ticks"
            + (f"; origins {_cells_text(b.mission['origin'])}, destinations "
               f"{_cells_text(b.mission['dest'])}"
               + ("" if b.exact else "; the coarse pick") if b.stuck else "") + ")")
    if status == cp_model.INFEASIBLE:
        return InductionResult("cpsat", prop, Verdict.PROVED, wall, 1,
                               f"{what}: INFEASIBLE, the step is inductive")
    if status in (cp_model.FEASIBLE, cp_model.OPTIMAL):
        cti = _cti(b, solver, st, pre, step, post_pats, prop)
        return InductionResult("cpsat", prop, Verdict.UNKNOWN, wall, 1,
                               f"{what}: not inductive, counterexample to induction: "
                               f"{cti['violation']}", cti)
    return InductionResult("cpsat", prop, Verdict.UNKNOWN, wall, 1,
                           f"{what}: solver {solver.status_name(status)} within "
                           f"{time_limit_s:g} s")


def _cells_text(cells: frozenset[int]) -> str:
    c = sorted(cells)
    return f"{c[0]}..{c[-1]}" if c == list(range(c[0], c[-1] + 1)) else ",".join(map(str, c))


def _cells_time(v: int, q: int) -> str:
    f = Fraction(v, q)
    return str(f) if f.denominator != 1 else str(f.numerator)


def _decode_state(solver, st: _Static, s: _State, q: int, n: int) -> list[dict]:
    out = []
    for i in range(n):
        ph = PHASES[[solver.boolean_value(x[i]) for x in (s.w, s.f, s.a)].index(True)]
        row = {"id": f"V{i}", "rank": solver.value(st.rank[i]),
               "intruder": solver.boolean_value(st.intruder[i]),
               "origin": solver.value(st.origin[i]), "dest": solver.value(st.dest[i]),
               "phase": ph}
        tv = solver.value(s.time[i])
        if ph == "waiting":
            row["next"] = _cells_time(tv, q)
        else:
            row.update(cur=solver.value(s.cur[i]), prev=solver.value(s.prev[i]),
                       t=_cells_time(tv, q))
            if s.dep is not None:
                row["dep"] = _cells_time(solver.value(s.dep[i]), q)
            if ph == "flying":
                row["pend"] = solver.value(s.pend[i])
        out.append(row)
    return out


def _cti(b: _Builder, solver, st: _Static, pre: _State, step: _Step,
         post_pats: list[tuple[str, list]], prop: str) -> dict:
    """A readable counterexample to induction; times in cell times (``tau = 0``)."""
    n, q = b.n, b.q
    actor = [solver.boolean_value(x) for x in step.act].index(True)
    flags = [k for k in MONITOR[prop] if solver.boolean_value(step.flags[k])]
    ok = solver.boolean_value(step.ok)
    broken = ([name for name, lits in post_pats if all(solver.boolean_value(x) for x in lits)]
              if ok else [])
    if ok and solver.boolean_value(step.overflow):
        broken.append("cascade longer than n - 1 re-negotiations")
    stuck = next((k for k, v in enumerate(step.stuck) if solver.boolean_value(v)), None)
    decisions = []
    if (ok or stuck is not None) and not flags:
        for k, (d, x, new) in enumerate(zip(step.deciders, step.picks, step.displaced,
                                            strict=True)):
            who = [i for i in range(n) if solver.boolean_value(d[i])]
            if not who:
                continue
            if k == stuck:
                decisions.append({"decider": f"V{who[0]}", "stuck": True,
                                  "cell": solver.value(step.post.cur[who[0]])})
                break
            decisions.append({"decider": f"V{who[0]}", "pick": solver.value(x),
                              "displaced": [f"V{j}" for j in range(n)
                                            if solver.boolean_value(new[j])]})
    if flags:
        violation = "monitor: " + ", ".join(flags)
    elif not ok and stuck is not None:
        d = decisions[-1]
        violation = (f"stuck: {d['decider']} (decision {len(decisions)} of the round) has no "
                     f"admissible candidate in cell {d['cell']}")
    else:
        violation = "state after the step outside W: " + "; ".join(broken)
    rules = b.rules
    return {"property": prop, "violation": violation, "monitor": flags, "broken": broken,
            "actor": f"V{actor}",
            "actor_waits": solver.boolean_value(step.waits[actor]),
            "time_unit": f"cell time (Q = {q} ticks; the event at 0)",
            "pre": _decode_state(solver, st, pre, q, n), "decisions": decisions,
            "post": _decode_state(solver, st, step.post, q, n) if ok else None,
            "rules": {k: getattr(rules, k) for k in (
                "preemption", "notify_preempted", "edge_reservations", "release", "candidates",
                "may_leave_lattice", "may_hover", "intruder_waits", "rescue")}}
