"""The Z3 engine: an inductive invariant and a ranking function, checked over every state.

Unbounded: the checks quantify over every state of the abstraction's domain (any priority
order, any destinations, any distances), not over the reachable ones. Exclusivity is PROVED
when the invariant "a cleared aircraft outranks every other unarrived aircraft bound for its
destination" holds initially, is preserved by every round (C1–C6) and implies exclusivity.
Arrival is PROVED when rho = unarrived * L + phi(leader) falls at every round from every state
of the (proved) invariant, with rho >= L + 1 while anyone flies and rho < (n + 1) * L at the
start: every aircraft arrives within n * L - 1 rounds. A failed check is no counterexample by
itself: a bounded search from the initial states then looks for a real one (a reachable state
that breaks exclusivity, a reachable cycle with an aircraft unarrived), UNKNOWN if none.
"""

from __future__ import annotations

import time
from typing import Any

import z3

from aamverify.coordination.abstraction import Abstraction, Craft, State
from aamverify.coordination.result import EngineResult, Witness, settle
from aamverify.verdict import Verdict

__all__ = ["z3_engine"]

U, C, A = 0, 1, 2  # the vocabulary's phases, as solver constants


class _S:
    """One symbolic state: per aircraft destination, rank, phase, distance, stalls left."""

    def __init__(self, ab: Abstraction, tag: str) -> None:
        n = ab.n
        self.d = [z3.Int(f"d{i}_{tag}") for i in range(n)]
        self.r = [z3.Int(f"r{i}_{tag}") for i in range(n)]
        self.ph = [z3.Int(f"p{i}_{tag}") for i in range(n)]
        self.k = [z3.Int(f"k{i}_{tag}") for i in range(n)]
        self.b = [z3.Int(f"b{i}_{tag}") for i in range(n)]

    def fields(self) -> list[Any]:
        return [*self.d, *self.r, *self.ph, *self.k, *self.b]


def _dom(ab: Abstraction, s: _S) -> Any:
    n, out = ab.n, []
    for i in range(n):
        out += [s.d[i] >= 0, s.d[i] < n, s.r[i] >= 0, s.r[i] < n, s.ph[i] >= U, s.ph[i] <= A,
                s.b[i] >= 0, s.b[i] <= ab.stalls, s.k[i] <= ab.reach,
                z3.Implies(s.ph[i] == U, s.k[i] >= ab.floor),
                z3.Implies(s.ph[i] == C, s.k[i] >= 0), z3.Implies(s.ph[i] == A, s.k[i] == 0)]
    return z3.And(*out, z3.Distinct(*s.r) if n > 1 else True)


def _seq(ab: Abstraction, s: _S) -> Any:
    """The sequencing invariant (C3): a cleared aircraft outranks the rest of its queue."""
    return z3.And(True, *[z3.Implies(z3.And(s.d[i] == s.d[j], s.ph[i] == C, s.ph[j] != A),
                                     s.r[i] < s.r[j])
                          for i in range(ab.n) for j in range(ab.n) if i != j])


def _excl(ab: Abstraction, s: _S) -> Any:
    return z3.And(True, *[z3.Not(z3.And(s.d[i] == s.d[j], s.ph[i] == C, s.ph[j] == C))
                          for i in range(ab.n) for j in range(i + 1, ab.n)])


def _init(ab: Abstraction, s: _S) -> Any:
    lo, hi = ab.start
    return z3.And(_dom(ab, s), *[z3.And(s.ph[i] == U, s.b[i] == ab.stalls, s.k[i] >= lo,
                                        s.k[i] <= hi) for i in range(ab.n)])


def _lead(ab: Abstraction, s: _S, i: int) -> Any:
    """C4: aircraft i is the highest-priority unarrived one."""
    return z3.And(s.ph[i] != A, *[z3.Implies(s.ph[j] != A, s.r[i] < s.r[j])
                                  for j in range(ab.n) if j != i])


def _admitted(ab: Abstraction, s: _S, i: int) -> Any:
    if not ab.sequencing or ab.admit_occupied:
        return z3.BoolVal(True)
    return z3.And(True, *[z3.Not(z3.And(s.d[j] == s.d[i], s.ph[j] != A, s.r[j] < s.r[i]))
                          for j in range(ab.n) if j != i])


def _step(ab: Abstraction, s: _S, t: _S) -> Any:
    """One round (C1–C6) from s to t."""
    out = []
    for i in range(ab.n):  # C2: every aircraft steps, each deciding from the one snapshot s
        ph, k, b, ph2, k2, b2 = s.ph[i], s.k[i], s.b[i], t.ph[i], t.k[i], t.b[i]
        lo = z3.If(ph == U, ab.floor, 0)
        near = z3.And(ph2 == ph, k2 >= k - 1, k2 >= lo, k2 <= ab.reach)
        progress = z3.And(b2 == b, z3.If(
            ph == U,
            z3.If(k > ab.hold, z3.And(ph2 == U, k2 == k - 1),
                  z3.If(_admitted(ab, s, i), z3.And(ph2 == C, k2 == k),
                        z3.And(ph2 == U, k2 == k))),
            z3.If(k > 0, z3.And(ph2 == C, k2 == k - 1), z3.And(ph2 == A, k2 == 0))))  # C6
        move = z3.And(near, b2 == b)  # C5
        stall = z3.And(near, b > 0, b2 == b - 1)  # C4's forced manoeuvre
        live = (z3.If(_lead(ab, s, i), z3.Or(progress, stall), z3.Or(progress, move))
                if ab.priority_resolutions else z3.Or(progress, move))
        out.append(z3.And(t.d[i] == s.d[i], z3.If(ph == A, z3.And(ph2 == A, k2 == 0, b2 == b),
                                                      live)))
        if not ab.reorder:
            out.append(t.r[i] == s.r[i])  # C1
    return z3.And(*out, _dom(ab, t))


def _rho(ab: Abstraction, s: _S) -> Any:
    unarrived = z3.Sum([z3.If(p != A, 1, 0) for p in s.ph])
    phi = z3.Sum([z3.If(_lead(ab, s, i), s.b[i] * (ab.work_max + 1)
                        + z3.If(s.ph[i] == U, s.k[i] + 2, s.k[i] + 1), 0)
                  for i in range(ab.n)])
    return unarrived * ab.tenure + phi


def _valid(claim: Any, time_limit: float) -> Verdict:
    """PROVED if ``claim`` holds for every assignment, COUNTEREXAMPLE if not, else UNKNOWN."""
    solver = z3.Solver()
    solver.set("timeout", int(time_limit * 1000))
    solver.add(z3.Not(claim))
    res = solver.check()
    if res == z3.unsat:
        return Verdict.PROVED
    return Verdict.COUNTEREXAMPLE if res == z3.sat else Verdict.UNKNOWN


def _state(ab: Abstraction, m: z3.ModelRef, s: _S) -> State:
    val = [[m.eval(v, model_completion=True).as_long() for v in vs]
           for vs in (s.d, s.r, s.ph, s.k, s.b)]
    return tuple(Craft(*(val[f][i] for f in range(5))) for i in range(ab.n))


def _search(ab: Abstraction, depth: int, lasso: bool, time_limit: float) -> Witness | None:
    """Bounded search from the initial states: a run reaching a state that breaks exclusivity,
    or (``lasso``) a run whose last state equals an earlier one with an aircraft unarrived."""
    solver = z3.Solver()
    solver.set("timeout", int(time_limit * 1000))
    states = [_S(ab, "0")]
    solver.add(_init(ab, states[0]))
    for t in range(depth + 1):
        if t:
            states.append(_S(ab, str(t)))
            solver.add(_step(ab, states[-2], states[-1]))
        last = states[-1]
        solver.push()
        if lasso:
            loops = [z3.And(*[a == b for a, b in zip(last.fields(), states[j].fields(),
                                                     strict=True)]) for j in range(t)]
            solver.add(z3.Or(False, *loops), z3.Or(*[p != A for p in last.ph]))
        else:
            solver.add(z3.Not(_excl(ab, last)))
        if solver.check() == z3.sat:
            m = solver.model()
            run = tuple(_state(ab, m, s) for s in states)
            if lasso:
                loop = next(j for j in range(t) if run[j] == run[t])
                return Witness(run[:t], loop)
            return Witness(run)
        solver.pop()
    return None


def z3_engine(ab: Abstraction, time_limit: float = 60.0, depth: int | None = None
              ) -> EngineResult:
    """Decide the claimed properties by induction and ranking; search when a check fails."""
    t0 = time.perf_counter()
    depth = 2 * ab.reach + 4 if depth is None else depth
    s, t = _S(ab, "s"), _S(ab, "t")
    verdicts: dict[str, Verdict] = {}
    witnesses: dict[str, Witness | None] = {}
    notes = []
    seq_ok = ab.sequencing and _valid(z3.Implies(z3.And(_dom(ab, s), _seq(ab, s), _step(ab, s, t)),
                                                 _seq(ab, t)), time_limit) == Verdict.PROVED
    inv_s = z3.And(_dom(ab, s), _seq(ab, s)) if seq_ok else _dom(ab, s)
    if "exclusivity" in ab.claims:
        holds = seq_ok and _valid(z3.Implies(inv_s, _excl(ab, s)), time_limit) == Verdict.PROVED
        v, w, note = settle("exclusivity", holds, lambda: _search(ab, depth, False, time_limit),
                            ab.bound, depth)
        verdicts["exclusivity"], witnesses["exclusivity"] = v, w
        notes.append(note)
    rho_s, rho_t = _rho(ab, s), _rho(ab, t)
    live = z3.Or(*[p != A for p in s.ph])
    checks = [z3.Implies(z3.And(inv_s, _step(ab, s, t), live), rho_t < rho_s),
              z3.Implies(z3.And(inv_s, live), rho_s >= ab.tenure + 1),
              z3.Implies(_init(ab, s), rho_s <= (ab.n + 1) * ab.tenure - 1)]
    got = [_valid(c, time_limit) for c in checks]
    v, w, note = settle("arrival", all(v == Verdict.PROVED for v in got),
                        lambda: _search(ab, depth, True, time_limit), ab.bound, depth)
    verdicts["arrival"], witnesses["arrival"] = v, w
    notes.append(note)
    return EngineResult("z3", verdicts, witnesses, round(time.perf_counter() - t0, 3),
                        "; ".join(notes), {"search_depth": depth})
