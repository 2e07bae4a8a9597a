"""The explicit engine: every reachable state of the abstraction, explored exhaustively.

A depth-first search from every initial state over :func:`~.abstraction.successors` decides
both properties outright for the sizes it can hold: exclusivity (some reachable state breaks
it, or none does), arrival (a reachable cycle with an aircraft unarrived is a run that never
ends; with none, the longest run to everyone arrived is the exact worst case, compared with the
stated bound). Past ``max_states`` it gives UNKNOWN, never a guess.
"""

from __future__ import annotations

import time

from aamverify.coordination.abstraction import (
    Abstraction,
    State,
    excluded,
    initial_states,
    successors,
)
from aamverify.coordination.result import EngineResult, Witness
from aamverify.coordination.vocabulary import ARRIVED
from aamverify.verdict import Verdict

__all__ = ["MAX_DOMAIN", "MAX_STATES", "domain_size", "explicit_engine"]

MAX_STATES = 200_000
#: The most states the domain may have (an upper bound on the reachable ones) for the engine to
#: start at all; a larger abstraction is UNKNOWN at once.
MAX_DOMAIN = 1_000_000


def domain_size(ab: Abstraction) -> int:
    """An upper bound on the reachable states: per aircraft phase, distance and stalls, to the
    power n, times the destination partitions (at most n^n)."""
    per = ((ab.reach - ab.floor + 1) + (ab.reach + 1) + 1) * (ab.stalls + 1)
    return per ** ab.n * ab.n ** ab.n


def _decided(ab: Abstraction, lasso: Witness | None, clash: Witness | None) -> bool:
    """Both claims have a counterexample: nothing left to explore."""
    return lasso is not None and (clash is not None or "exclusivity" not in ab.claims)


def explicit_engine(ab: Abstraction, max_states: int = MAX_STATES) -> EngineResult:
    """Explore every reachable state; decide exclusivity (when claimed) and arrival."""
    t0 = time.perf_counter()
    if domain_size(ab) > MAX_DOMAIN:
        return EngineResult("explicit", dict.fromkeys(ab.claims, Verdict.UNKNOWN),
                            dict.fromkeys(ab.claims), 0.0,
                            f"not run: up to {domain_size(ab):,} states, more than "
                            f"{MAX_DOMAIN:,} (UNKNOWN; try --aircraft 3 --reach 4 --stalls 1)",
                            {"states": 0, "complete": False})
    depth: dict[State, int] = {}  # finished states: the most rounds to everyone arrived
    on_stack: set[State] = set()
    lasso: Witness | None = None
    clash: Witness | None = None
    too_big = False
    for init in initial_states(ab):
        if init in depth or too_big or _decided(ab, lasso, clash):
            continue
        path = [init]
        succ = [list(successors(ab, init))]
        stack = [iter(succ[-1])]
        on_stack.add(init)
        while stack and not _decided(ab, lasso, clash):
            if len(depth) + len(on_stack) > max_states:
                too_big = True
                break
            s = path[-1]
            if clash is None and not excluded(s):
                clash = Witness(tuple(path))
            nxt = next(stack[-1], None)
            if nxt is None:  # every successor done: s is finished
                stack.pop()
                path.pop()
                done = succ.pop()
                on_stack.discard(s)
                if all(a.phase == ARRIVED for a in s):
                    depth[s] = 0
                else:  # (meaningless once a cycle is found: only exclusivity is then read)
                    depth[s] = 1 + max(depth.get(t, 0) for t in done)
                continue
            if nxt in on_stack:
                if lasso is None and any(a.phase != ARRIVED for a in nxt):
                    lasso = Witness(tuple(path), path.index(nxt))
                continue
            if nxt not in depth:
                path.append(nxt)
                on_stack.add(nxt)
                succ.append(list(successors(ab, nxt)))
                stack.append(iter(succ[-1]))
    wall = round(time.perf_counter() - t0, 3)
    verdicts: dict[str, Verdict] = {}
    witnesses: dict[str, Witness | None] = {}
    if too_big:
        detail = f"more than {max_states:,} states: not explored in full (UNKNOWN)"
        return EngineResult("explicit", dict.fromkeys(ab.claims, Verdict.UNKNOWN),
                            dict.fromkeys(ab.claims), wall, detail,
                            {"states": len(depth) + len(on_stack), "complete": False})
    worst = max((depth[s] for s in initial_states(ab) if s in depth), default=0)
    if "exclusivity" in ab.claims:
        verdicts["exclusivity"] = Verdict.PROVED if clash is None else Verdict.COUNTEREXAMPLE
        witnesses["exclusivity"] = clash
    if lasso is not None:
        verdicts["arrival"], witnesses["arrival"] = Verdict.COUNTEREXAMPLE, lasso
        detail = f"a reachable cycle of {len(lasso.states) - (lasso.loop or 0)} round(s) in " \
                 "which an aircraft never arrives"
    elif worst > ab.bound:
        verdicts["arrival"], witnesses["arrival"] = Verdict.COUNTEREXAMPLE, None
        detail = f"worst case {worst} rounds exceeds the bound {ab.bound}"
    else:
        verdicts["arrival"], witnesses["arrival"] = Verdict.PROVED, None
        detail = f"{len(depth):,} reachable states, no cycle; worst case {worst} rounds " \
                 f"<= bound {ab.bound}"
    return EngineResult("explicit", verdicts, witnesses, wall, detail,
                        {"states": len(depth), "complete": not _decided(ab, lasso, clash),
                         "worst_rounds": None if lasso is not None else worst})
