"""The CP-SAT engine: the same claims as the Z3 engine's, encoded independently for OR-Tools.

Each check is a CP-SAT model of its negation over a pair of states (every state of the domain,
not only the reachable ones); INFEASIBLE proves the claim. The checks: the sequencing invariant
is inductive and implies exclusivity; the ranking function rho = unarrived * L + phi(leader)
falls at every round, is at least L + 1 while anyone flies and below (n + 1) * L at the start.
When a check fails, a bounded search from the initial states looks for a real counterexample
(a reachable exclusivity clash, a reachable cycle with an aircraft unarrived), UNKNOWN if none.
"""

from __future__ import annotations

import time
from typing import Any

from ortools.sat.python import cp_model

from aamverify.coordination.abstraction import Abstraction, Craft, State
from aamverify.coordination.result import EngineResult, Witness, settle
from aamverify.verdict import Verdict

__all__ = ["cpsat_engine"]


class _Enc:
    """One CP-SAT model with helpers for reified literals over the abstraction's states."""

    def __init__(self, ab: Abstraction) -> None:
        self.ab = ab
        self.m = cp_model.CpModel()
        self.true = self.m.new_constant(1)

    def both(self, lits: list[Any]) -> Any:
        """A literal equal to the conjunction of ``lits``."""
        if not lits:
            return self.true
        x = self.m.new_bool_var("")
        self.m.add_bool_and(lits).only_enforce_if(x)
        self.m.add_bool_or([lit.negated() for lit in lits]).only_enforce_if(x.negated())
        return x

    def either(self, lits: list[Any]) -> Any:
        """A literal equal to the disjunction of ``lits``."""
        return self.both([lit.negated() for lit in lits]).negated()

    def test(self, expr: Any, neg: Any) -> Any:
        """A literal equal to the linear constraint ``expr`` (``neg`` its negation)."""
        x = self.m.new_bool_var("")
        self.m.add(expr).only_enforce_if(x)
        self.m.add(neg).only_enforce_if(x.negated())
        return x

    def state(self) -> dict[str, list[Any]]:
        """A state of the domain: ranges, the phase literals, distinct ranks."""
        ab, m, n = self.ab, self.m, self.ab.n
        s: dict[str, list[Any]] = {
            "d": [m.new_int_var(0, n - 1, "d") for _ in range(n)],
            "r": [m.new_int_var(0, n - 1, "r") for _ in range(n)],
            "ph": [m.new_int_var(0, 2, "ph") for _ in range(n)],
            "k": [m.new_int_var(0, ab.reach, "k") for _ in range(n)],
            "b": [m.new_int_var(0, ab.stalls, "b") for _ in range(n)],
            "U": [m.new_bool_var("U") for _ in range(n)],
            "C": [m.new_bool_var("C") for _ in range(n)],
            "A": [m.new_bool_var("A") for _ in range(n)]}
        for i in range(n):
            m.add_exactly_one([s["U"][i], s["C"][i], s["A"][i]])
            m.add(s["ph"][i] == s["C"][i] + 2 * s["A"][i])
            m.add(s["k"][i] >= ab.floor).only_enforce_if(s["U"][i])
            m.add(s["k"][i] == 0).only_enforce_if(s["A"][i])
        m.add_all_different(s["r"])
        return s

    def lower(self, s: dict, i: int, j: int) -> Any:
        """Aircraft j outranks aircraft i (a smaller rank)."""
        return self.test(s["r"][j] < s["r"][i], s["r"][j] >= s["r"][i])

    def same(self, s: dict, i: int, j: int) -> Any:
        return self.test(s["d"][i] == s["d"][j], s["d"][i] != s["d"][j])

    def seq(self, s: dict) -> Any:
        """C3's invariant: a cleared aircraft outranks the rest of its destination's queue."""
        n = self.ab.n
        bad = [self.both([self.same(s, i, j), s["C"][i], s["A"][j].negated(), self.lower(s, i, j)])
               for i in range(n) for j in range(n) if i != j]
        return self.either(bad).negated()

    def excl(self, s: dict) -> Any:
        n = self.ab.n
        bad = [self.both([self.same(s, i, j), s["C"][i], s["C"][j]])
               for i in range(n) for j in range(i + 1, n)]
        return self.either(bad).negated()

    def lead(self, s: dict, i: int) -> Any:
        """C4: i is the highest-priority unarrived aircraft."""
        others = [self.either([s["A"][j], self.lower(s, j, i)])
                  for j in range(self.ab.n) if j != i]
        return self.both([s["A"][i].negated(), *others])

    def admitted(self, s: dict, i: int) -> Any:
        ab = self.ab
        if not ab.sequencing or ab.admit_occupied:
            return self.true
        blocks = [self.both([self.same(s, i, j), s["A"][j].negated(), self.lower(s, i, j)])
                  for j in range(ab.n) if j != i]
        return self.either(blocks).negated()

    def init(self, s: dict) -> None:
        lo, hi = self.ab.start
        for i in range(self.ab.n):
            self.m.add(s["ph"][i] == 0)
            self.m.add(s["b"][i] == self.ab.stalls)
            self.m.add_linear_constraint(s["k"][i], lo, hi)

    def step(self, s: dict, t: dict) -> None:
        """Constrain t to be one round (C1–C6) after s."""
        ab, m = self.ab, self.m
        for i in range(ab.n):  # C2: every aircraft steps, each deciding from the one snapshot s
            ph, k, b, ph2, k2, b2 = (s["ph"][i], s["k"][i], s["b"][i], t["ph"][i], t["k"][i],
                                     t["b"][i])
            m.add(t["d"][i] == s["d"][i])
            if not ab.reorder:
                m.add(t["r"][i] == s["r"][i])  # C1
            gone = s["A"][i]
            m.add(ph2 == 2).only_enforce_if(gone)
            m.add(b2 == b).only_enforce_if(gone)
            prog, move, stall = (m.new_bool_var("prog"), m.new_bool_var("move"),
                                 m.new_bool_var("stall"))
            far = self.test(k > ab.hold, k <= ab.hold)
            zero = self.test(k == 0, k != 0)
            adm = self.admitted(s, i)
            u, c = s["U"][i], s["C"][i]
            m.add(b2 == b).only_enforce_if(prog)
            for case, phase, dk in (([u, far], 0, -1), ([u, far.negated(), adm], 1, 0),
                                    ([u, far.negated(), adm.negated()], 0, 0),
                                    ([c, zero.negated()], 1, -1)):
                m.add(ph2 == phase).only_enforce_if([prog, *case])
                m.add(k2 == k + dk).only_enforce_if([prog, *case])
            m.add(ph2 == 2).only_enforce_if([prog, c, zero])  # C6
            for lit in (move, stall):  # C5 and C4's forced manoeuvre
                m.add(ph2 == ph).only_enforce_if(lit)
                m.add(k2 >= k - 1).only_enforce_if(lit)
            m.add(b2 == b).only_enforce_if(move)
            m.add(b >= 1).only_enforce_if(stall)
            m.add(b2 == b - 1).only_enforce_if(stall)
            if ab.priority_resolutions:
                lead = self.lead(s, i)
                m.add_bool_or([prog, stall]).only_enforce_if([gone.negated(), lead])
                m.add_bool_or([prog, move]).only_enforce_if([gone.negated(), lead.negated()])
            else:
                m.add_bool_or([prog, move]).only_enforce_if(gone.negated())

    def rho(self, s: dict) -> Any:
        ab, m = self.ab, self.m
        top = ab.stalls * (ab.work_max + 1) + ab.work_max
        parts = []
        for i in range(ab.n):
            phi = m.new_int_var(0, top, "phi")
            lead = self.lead(s, i)
            m.add(phi == s["b"][i] * (ab.work_max + 1) + s["k"][i] + 2 * s["U"][i]
                  + s["C"][i]).only_enforce_if(lead)
            m.add(phi == 0).only_enforce_if(lead.negated())
            parts.append(phi)
        return ab.tenure * sum(lit.negated() for lit in s["A"]) + sum(parts)

    def solve(self, time_limit: float) -> tuple[Verdict, cp_model.CpSolver]:
        """INFEASIBLE: PROVED (the model is a claim's negation); a solution: COUNTEREXAMPLE."""
        solver = cp_model.CpSolver()
        solver.parameters.max_time_in_seconds = time_limit
        solver.parameters.num_workers = 1
        status = solver.solve(self.m)
        if status == cp_model.INFEASIBLE:
            return Verdict.PROVED, solver
        if status in (cp_model.FEASIBLE, cp_model.OPTIMAL):
            return Verdict.COUNTEREXAMPLE, solver
        return Verdict.UNKNOWN, solver


def _state(ab: Abstraction, solver: cp_model.CpSolver, s: dict) -> State:
    return tuple(Craft(*(solver.value(s[f][i]) for f in ("d", "r", "ph", "k", "b")))
                 for i in range(ab.n))


def _claim(ab: Abstraction, build: Any, time_limit: float, seq: bool = False) -> Verdict:
    """Check one claim: ``build(enc, s, t)`` adds its negation over the states s, t."""
    enc = _Enc(ab)
    s, t = enc.state(), enc.state()
    if seq:
        enc.m.add_bool_and([enc.seq(s)])
    build(enc, s, t)
    return enc.solve(time_limit)[0]


def _search(ab: Abstraction, depth: int, lasso: bool, time_limit: float) -> Witness | None:
    """Bounded search from the initial states (a fresh model per depth)."""
    for d in range(1 if lasso else 0, depth + 1):
        enc = _Enc(ab)
        states = [enc.state() for _ in range(d + 1)]
        enc.init(states[0])
        for a, b in zip(states, states[1:], strict=False):
            enc.step(a, b)
        last = states[-1]
        if lasso:
            eqs = [enc.both([enc.test(x == y, x != y) for f in ("d", "r", "ph", "k", "b")
                             for x, y in zip(last[f], states[j][f], strict=True)])
                   for j in range(d)]
            enc.m.add_bool_or(eqs)
            enc.m.add_bool_or([lit.negated() for lit in last["A"]])
        else:
            enc.m.add_bool_and([enc.excl(last).negated()])
        verdict, solver = enc.solve(time_limit)
        if verdict == Verdict.COUNTEREXAMPLE:
            run = tuple(_state(ab, solver, s) for s in states)
            if lasso:
                return Witness(run[:d], next(j for j in range(d) if run[j] == run[d]))
            return Witness(run)
    return None


def cpsat_engine(ab: Abstraction, time_limit: float = 60.0, depth: int | None = None
                 ) -> EngineResult:
    """Decide the claimed properties by invariant and ranking; search when a check fails."""
    t0 = time.perf_counter()
    depth = 2 * ab.reach + 4 if depth is None else depth
    verdicts: dict[str, Verdict] = {}
    witnesses: dict[str, Witness | None] = {}
    notes = []

    def inductive(enc: _Enc, s: dict, t: dict) -> None:
        enc.step(s, t)
        enc.m.add_bool_and([enc.seq(t).negated()])

    seq_ok = ab.sequencing and _claim(ab, inductive, time_limit, seq=True) == Verdict.PROVED
    if "exclusivity" in ab.claims:
        def clash(enc: _Enc, s: dict, t: dict) -> None:
            enc.m.add_bool_and([enc.excl(s).negated()])

        holds = seq_ok and _claim(ab, clash, time_limit, seq=True) == Verdict.PROVED
        v, w, note = settle("exclusivity", holds, lambda: _search(ab, depth, False, time_limit),
                            ab.bound, depth)
        verdicts["exclusivity"], witnesses["exclusivity"] = v, w
        notes.append(note)

    def falls(enc: _Enc, s: dict, t: dict) -> None:
        enc.step(s, t)
        enc.m.add_bool_or([lit.negated() for lit in s["A"]])
        enc.m.add(enc.rho(t) >= enc.rho(s))

    def floor(enc: _Enc, s: dict, t: dict) -> None:
        enc.m.add_bool_or([lit.negated() for lit in s["A"]])
        enc.m.add(enc.rho(s) <= ab.tenure)

    def start(enc: _Enc, s: dict, t: dict) -> None:
        enc.init(s)
        enc.m.add(enc.rho(s) >= (ab.n + 1) * ab.tenure)

    got = [_claim(ab, f, time_limit, seq=seq_ok) for f in (falls, floor, start)]
    v, w, note = settle("arrival", all(v == Verdict.PROVED for v in got),
                        lambda: _search(ab, depth, True, time_limit), ab.bound, depth)
    verdicts["arrival"], witnesses["arrival"] = v, w
    notes.append(note)
    return EngineResult("cpsat", verdicts, witnesses, round(time.perf_counter() - t0, 3),
                        "; ".join(notes), {"search_depth": depth})
