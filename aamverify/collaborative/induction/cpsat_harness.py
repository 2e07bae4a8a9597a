"""The CP-SAT induction's encoding on concrete states: the harness that replays kernel plays
as states and steps of :mod:`.cpsat_step` (``tests/test_induction_cpsat.py``,
``reports/collaborative/arrival_analysis.py``).

:func:`kernel_states` rebuilds the between-event states of a play from its event log alone
(the vocabulary's event codes; it runs no semantics), and :class:`Checker` asks the encoding
whether each state is in ``W`` and each event a step — so a kernel play that the induction
would not allow is caught, whichever of the two is wrong.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from fractions import Fraction

import numpy as np
from ortools.sat.python import cp_model

from aamverify.collaborative.induction.cpsat_step import (
    NONE,
    _Builder,
    _check_prop,
    _forbid,
    _next_event,
    _solver,
    _step,
    _violations,
    _w_patterns,
    ranking_fails,
    time_scale,
)
from aamverify.collaborative.protocol import Protocol
from aamverify.collaborative.vocabulary import (
    APPEAR,
    ARRIVE,
    CELL_CLASH,
    EDGE_CLASH,
    ENTER,
    ILLEGAL_MOVE,
    LEFT_LATTICE,
    PROPERTY_OF,
    RESERVE,
    WAIT,
)
from aamverify.errors import InputError

__all__ = ["Aircraft", "RankingQuery", "Checker", "KernelEvent", "kernel_states"]


@dataclass(frozen=True)
class Aircraft:
    """One aircraft of a concrete state; ``time`` in model ticks with the event at 0."""

    rank: int
    intruder: bool
    origin: int
    dest: int
    phase: str
    cur: int = NONE
    prev: int = NONE
    pend: int = NONE
    time: int = 0
    dep: int = 0  # when it entered the airspace (no-stuck models only; free when waiting)


@dataclass
class _Fixable:
    """A model built once, whose state variables are fixed per query by copying it and
    narrowing their domains."""

    builder: _Builder
    slots: list = field(default_factory=list)  # (static, state) pairs, in query order


    def solve(self, states: list[tuple[Aircraft, ...]], extra: tuple = ()
              ) -> cp_model.CpSolver | None:
        """The solver after a feasible solve with ``states`` (one per slot) and ``extra``
        (variable, value) pairs fixed; None when infeasible."""
        model = self.builder.m.clone()
        proto = model.proto
        fixes = list(extra)
        for (st, s), rows in zip(self.slots, states, strict=True):
            for i, a in enumerate(rows):
                fixes += [(st.rank[i], a.rank), (st.intruder[i], int(a.intruder)),
                          (st.origin[i], a.origin), (st.dest[i], a.dest),
                          (s.w[i], int(a.phase == "waiting")),
                          (s.f[i], int(a.phase == "flying")),
                          (s.a[i], int(a.phase == "arrived")), (s.cur[i], a.cur),
                          (s.prev[i], a.prev), (s.pend[i], a.pend), (s.time[i], a.time)]
                if s.dep is not None:
                    fixes.append((s.dep[i], a.dep))
        for var, val in fixes:
            dom = proto.variables[var.index].domain
            if len(dom) != 2 or not dom[0] <= val <= dom[1]:
                raise ValueError(f"{var.name} = {val} outside its domain")
            dom[0] = val
            dom[1] = val
        solver = _solver(10.0, 1)
        status = solver.solve(model)
        if status == cp_model.UNKNOWN:
            raise RuntimeError("CP-SAT gave up on a fixed state")
        return solver if status in (cp_model.FEASIBLE, cp_model.OPTIMAL) else None

    def holds(self, states: list[tuple[Aircraft, ...]], extra: tuple = ()) -> bool:
        return self.solve(states, extra) is not None


class Checker:
    """The encoding's ``W`` and step on concrete states, for testing it against the kernel.

    Each query fixes the state variables of a model built once (``batch`` copies, so that one
    solve checks ``batch`` states or steps): :meth:`satisfies` (every state is in ``W``, both
    as ``W`` is enforced before a step and as its violation is looked for after one),
    :meth:`are_steps` (each ``pre -> post`` is a violation-free step of the model, with the
    kernel's picks if given). For ``no-stuck``: W-stuck (with ``origins``, ``dests``) and the
    step exact on modes, with departure times (its own time scale: :meth:`rescale` states to
    it)."""

    def __init__(self, protocol: Protocol, prop: str, n_aircraft: int, batch: int = 8,
                 doc_intruder: bool = False, origins: tuple[int, ...] | None = None,
                 dests: tuple[int, ...] | None = None):
        _check_prop(prop)
        stuck = prop == "no-stuck"
        self.scale = time_scale(n_aircraft, protocol.ticks, stuck)
        self.batch = batch

        def builder(doc: bool = False) -> _Builder:
            return _Builder(protocol, n_aircraft, doc, stuck, origins, dests)

        self._in = {k: self._w_model(builder(doc_intruder), prop, k, True) for k in {1, batch}}
        self._out = {k: self._w_model(builder(doc_intruder), prop, k, False)
                     for k in {1, batch}}
        self._step = {k: self._step_model(builder(), k) for k in {1, batch}}
        b = builder()
        st = b.static()
        pre = b.state("")
        b.represent(pre)
        self._free_step = _step(b, st, pre)
        self._free = _Fixable(b, [(st, pre)])

    @staticmethod
    def _w_model(b: _Builder, prop: str, copies: int, enforce: bool) -> _Fixable:
        fx = _Fixable(b)
        viol = []
        for _ in range(copies):
            st = b.static()
            s = b.state("")
            b.represent(s)
            tau, has = _next_event(b, s)
            pats = _w_patterns(b, st, s, tau, has, prop)
            if enforce:
                _forbid(b, pats)
            else:
                viol += _violations(b, pats)
            fx.slots.append((st, s))
        if not enforce:
            b.m.add_bool_or(viol)
        return fx

    @staticmethod
    def _step_model(b: _Builder, copies: int) -> tuple[_Fixable, list]:
        fx, picks = _Fixable(b), []
        for _ in range(copies):
            st = b.static()
            pre = b.state("")
            b.represent(pre)
            step = _step(b, st, pre)
            b.m.add(step.ok == 1)
            picks.append(step.picks)
            fx.slots += [(st, pre), (st, step.post)]
        return fx, picks

    def _chunks(self, items: list) -> list[tuple[int, list]]:
        """``(copies, chunk)``: full batches, then the rest one by one."""
        full = len(items) - len(items) % self.batch
        return ([(self.batch, items[k:k + self.batch]) for k in range(0, full, self.batch)]
                + [(1, [x]) for x in items[full:]])

    def satisfies(self, states: list[tuple[Aircraft, ...]]) -> bool:
        """Is every state in ``W``? (The two encodings of ``W`` must agree.)"""
        for k, chunk in self._chunks(list(states)):
            inside = self._in[k].holds(chunk)
            if inside == self._out[k].holds(chunk):
                raise AssertionError("the two encodings of W disagree on a state")
            if not inside:
                return False
        return True

    def monitor(self, pre: tuple[Aircraft, ...]) -> set[str]:
        """The monitor's verdicts on the event from ``pre`` (they depend on ``pre`` alone)."""
        solver = self._free.solve([pre])
        assert solver is not None, "every state has a next event"
        return {k for k, v in self._free_step.flags.items() if solver.boolean_value(v)}

    def can_complete(self, pre: tuple[Aircraft, ...], picks: tuple[int, ...]) -> bool:
        """Can the event from ``pre`` end without a violation or a stuck decision, with its
        first decisions picking ``picks``?"""
        step = self._free_step
        extra = ((step.ok, 1), *zip(step.picks, picks, strict=False))
        return self._free.holds([pre], extra)

    def can_be_stuck(self, pre: tuple[Aircraft, ...], picks: tuple[int, ...]) -> bool:
        """(no-stuck) Can the event from ``pre`` have a stuck decision right after decisions
        that picked ``picks`` (admissibly)?"""
        step = self._free_step
        if not step.stuck:
            raise ValueError("stuck decisions are in the no-stuck model only")
        extra = ((step.stuck[len(picks)], 1), *zip(step.picks, picks, strict=False))
        return self._free.holds([pre], extra)

    def rescale(self, events: list[KernelEvent], q_from: int) -> list[KernelEvent]:
        """``events`` (times in ``q_from`` ticks per cell) in this checker's ticks."""
        def shift(s: tuple[Aircraft, ...]) -> tuple[Aircraft, ...]:
            return tuple(dataclasses.replace(a, time=self._tick(a.time, q_from),
                                             dep=self._tick(a.dep, q_from)) for a in s)
        return [KernelEvent(shift(e.pre), shift(e.post), e.kinds, e.picks) for e in events]

    def _tick(self, v: int, q_from: int) -> int:
        f = Fraction(v * self.scale.q, q_from)
        if f.denominator != 1:
            raise ValueError(f"time {v} / {q_from} is no whole tick at Q = {self.scale.q}")
        return int(f)

    def are_steps(self, steps: list[tuple]) -> bool:
        """Is every ``(pre, post)`` or ``(pre, post, picks)`` a violation-free step?"""
        for k, chunk in self._chunks(list(steps)):
            fx, slot_picks = self._step[k]
            states, extra = [], []
            for c, (pre, post, *picks) in enumerate(chunk):
                states += [pre, post]
                if picks and picks[0] is not None:
                    extra += list(zip(slot_picks[c], picks[0], strict=False))
            if not fx.holds(states, tuple(extra)):
                return False
        return True


class RankingQuery:
    """The ranking query (:func:`.cpsat_step.ranking_fails`) on concrete states: may the next
    event from a state be a decision of the leader that leaves it no closer? Times in
    :attr:`scale` ticks (the no-stuck model's; :meth:`Checker.rescale`)."""

    def __init__(self, protocol: Protocol, n_aircraft: int,
                 origins: tuple[int, ...] | None = None, dests: tuple[int, ...] | None = None):
        self.scale = time_scale(n_aircraft, protocol.ticks, True)
        b = _Builder(protocol, n_aircraft, False, True, origins, dests, ranking=True)
        st = b.static()
        pre = b.state("")
        b.represent(pre)
        _forbid(b, _w_patterns(b, st, pre, None, b.true, "no-stuck"))
        ranking_fails(b, st, pre, _step(b, st, pre))
        self._fx = _Fixable(b, [(st, pre)])

    def fails(self, pre: tuple[Aircraft, ...]) -> bool:
        return self._fx.holds([pre])


_ENTRY = (ENTER, ILLEGAL_MOVE, LEFT_LATTICE, CELL_CLASH, EDGE_CLASH)


@dataclass(frozen=True)
class KernelEvent:
    """One event of a kernel play: the states before and after it (times shifted so that the
    event is at 0, in model ticks), the kinds it logged and the cells its decisions picked."""

    pre: tuple[Aircraft, ...]
    post: tuple[Aircraft, ...]
    kinds: tuple[int, ...]
    picks: tuple[int, ...]

    @property
    def complete(self) -> bool:
        """The play went on after it (no violation, STUCK or LATE)."""
        return not set(self.kinds) & set(PROPERTY_OF)


def kernel_states(inst, log: np.ndarray, q_kernel: int, q_model: int) -> list[KernelEvent]:
    """The between-event states of a kernel play, rebuilt from its event log alone."""
    if q_model % q_kernel:
        raise InputError(f"model Q = {q_model} is not a multiple of the kernel's {q_kernel}")
    k = q_model // q_kernel
    n = len(inst.origin)
    phase = ["waiting"] * n
    cur, prev, pend = [NONE] * n, [NONE] * n, [NONE] * n
    tm = [int(inst.attempts[i, 0]) for i in range(n)]
    dep = list(tm)  # the departure once appeared (before: the first attempt, unused)
    tries = [0] * n

    def snap(at: int) -> tuple[Aircraft, ...]:
        return tuple(Aircraft(int(inst.rank[i]), bool(inst.is_intruder[i]),
                              int(inst.origin[i]), int(inst.dest[i]), phase[i], cur[i],
                              prev[i], pend[i], (tm[i] - at) * k, (dep[i] - at) * k)
                     for i in range(n))

    events: list[list] = []
    for row in log:
        kind = int(row[2])
        after_appear = bool(events) and events[-1][-1][2] == APPEAR
        if not events or kind in (WAIT, APPEAR) or (kind in _ENTRY and not after_appear):
            events.append([])
        events[-1].append(tuple(int(v) for v in row))
    out = []
    for ev in events:
        at = ev[0][0]
        before = snap(at)
        for tick, i, kind, cell, other in ev:
            if kind == WAIT:
                tries[i] += 1
                if tries[i] < inst.attempts.shape[1] and inst.attempts[i, tries[i]] >= 0:
                    tm[i] = int(inst.attempts[i, tries[i]])
            elif kind == APPEAR:
                phase[i] = "flying"
                dep[i] = tick
            elif kind == ENTER:
                prev[i], cur[i], pend[i], tm[i] = other, cell, NONE, tick
            elif kind == ARRIVE:
                phase[i] = "arrived"
            elif kind == RESERVE:
                pend[i] = cell
        out.append(KernelEvent(before, snap(at), tuple(r[2] for r in ev),
                               tuple(r[3] for r in ev if r[2] == RESERVE)))
    return out
