"""What the induction proofs of exclusivity and legality state, and the ``Init ⇒ W`` check.

The inductive step is decided by two independent encodings (:mod:`.induction_z3`,
:mod:`.induction_cpsat`); a step proves a property of a set only together with this module's
check that the set's initial states satisfy W (``docs/protocols/collaborative.md``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from aamverify.collaborative import semantics as sem
from aamverify.collaborative.configs import Configs
from aamverify.errors import InputError
from aamverify.verdict import Verdict

PROVABLE = ("exclusivity", "legality", "no-stuck")


@dataclass(frozen=True)
class InductionResult:
    """One engine's answer on the inductive step of one property."""

    engine: str
    prop: str
    verdict: Verdict  # PROVED, or UNKNOWN (not inductive, or the solver gave up)
    wall_s: float
    queries: int
    detail: str
    cti: dict | None  # a counterexample to induction (a W-state, not necessarily reachable)


def check_property_name(prop: str) -> None:
    if prop not in PROVABLE:
        raise InputError(f"induction proves {', '.join(PROVABLE)}; got property {prop!r}")


def init_violations(configs: Configs, radius: int) -> list[str]:
    """Why the set's initial states are not all in W (empty: ``Init ⇒ W`` holds)."""
    tb = sem.tables(radius)
    reg = configs.is_intruder == 0
    origins = configs.missions[:, :, 0]
    out = []
    if not tb.inside[origins].all():
        out.append("an origin lies outside the airspace")
    ro = origins[:, reg]
    srt = np.sort(ro, axis=1)
    if (srt[:, 1:] == srt[:, :-1]).any():
        out.append("two regular aircraft share an origin")
    first = configs.attempts[:, :, 0]  # (W, n)
    for k in np.flatnonzero(~reg):
        for j in np.flatnonzero(reg):
            same = origins[:, j] == origins[:, k]  # (S,)
            if not same.any():
                continue
            before = first[:, j] < first[:, k]  # (W,)
            tie = first[:, j] == first[:, k]
            for ranks in configs.ranks:
                ok = before | (tie & (ranks[j] < ranks[k]))
                if not ok.all():
                    out.append("a regular sharing the intruder's origin may enter after it")
                    break
    out = list(dict.fromkeys(out))
    if (first < 0).any():
        out.append("an aircraft has no entry attempt")
    return out


def by_induction(engine: str, protocol, configs: Configs,
                 time_limit_s: float) -> dict[str, InductionResult]:
    """The induction verdicts of ``engine`` ("z3" or "cpsat") for a set: the inductive step of
    each provable property, valid for the set only when its initial states are in W."""
    import time

    start = time.perf_counter()
    bad = init_violations(configs, protocol.model.airspace.radius)
    if bad:
        return {p: InductionResult(engine, p, Verdict.UNKNOWN, time.perf_counter() - start, 0,
                                   "Init => W fails: " + "; ".join(bad), None)
                for p in PROVABLE}
    if engine == "z3":
        from aamverify.collaborative.induction_z3 import prove_step
    else:
        from aamverify.collaborative.induction_cpsat import prove_step
    n = configs.missions.shape[1]
    out = {}
    for p in PROVABLE:
        left = time_limit_s - (time.perf_counter() - start)
        out[p] = (prove_step(protocol, p, n, left) if left > 0 else InductionResult(
            engine, p, Verdict.UNKNOWN, time.perf_counter() - start, 0, "time limit reached",
            None))
    return out
