"""What the induction proofs of exclusivity and legality state, and the ``Init ⇒ W`` check.

The inductive step is decided by two independent encodings (:mod:`.z3_step`,
:mod:`.cpsat_step`); a step proves a property of a set only together with this module's
check that the set's initial states satisfy W (``docs/protocols/collaborative.md``).
"""

from __future__ import annotations

import importlib
import time
from dataclasses import dataclass

import numpy as np

from aamverify.collaborative.configs import Configs
from aamverify.collaborative.lattice import tables
from aamverify.collaborative.protocol import Protocol
from aamverify.errors import InputError
from aamverify.scenarios import RecoveryFamily, UniformFamily
from aamverify.verdict import Verdict

__all__ = ["PROVABLE", "InductionResult", "by_induction", "check_property_name",
           "depart_violations", "family_init_violations", "init_violations"]

#: What the inductions prove: exclusivity, legality and termination's no-stuck part.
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
    cti: dict | None = None  # a counterexample to induction (a W-state, maybe unreachable)


def check_property_name(prop: str) -> None:
    if prop not in PROVABLE:
        raise InputError(f"induction proves {', '.join(PROVABLE)}; got property {prop!r}")


def init_violations(configs: Configs, radius: int) -> list[str]:
    """Why the set's initial states are not all in W (empty: ``Init ⇒ W`` holds)."""
    tb = tables(radius)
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


def family_init_violations(configs: Configs, radius: int) -> list[str]:
    """:func:`init_violations` for every configuration of ``configs``' family, not only its
    rows (a sampled set): the families are built with distinct regular origins on the outer
    ring and an intruder origin none of the regulars' (``scenarios.py``), so what is left to
    check is that the outer ring lies in the airspace and that every aircraft has an entry
    attempt in every timing row (all rows of the family are kept in a sample)."""
    out = []
    fam = configs.family
    if not isinstance(fam, UniformFamily | RecoveryFamily):
        return ["not a uniform or recovery family"]
    if not tables(radius).inside[list(fam.lattice.outer_cells)].all():
        out.append("an origin lies outside the airspace")
    if (configs.attempts[:, :, 0] < 0).any():
        out.append("an aircraft has no entry attempt")
    return out


def depart_violations(configs: Configs, q: int) -> list[str]:
    """Why the set's initial states are not in W-depart (the no-stuck proof's extra part):
    the regulars depart within one cell time (``q`` ticks) of each other, and not after the
    intruder's first attempt."""
    reg = configs.is_intruder == 0
    first = configs.attempts[:, :, 0]  # (W, n)
    out = []
    if reg.any():
        dep = first[:, reg]
        if (dep.max(axis=1) - dep.min(axis=1) >= q).any():
            out.append("the regulars' departures span a cell time or more")
        if (~reg).any() and (first[:, ~reg].min(axis=1) < dep.max(axis=1)).any():
            out.append("an intruder attempts before a regular departs")
    return out


def by_induction(engine: str, protocol: Protocol, configs: Configs, time_limit_s: float,
                 props: tuple[str, ...] = ("exclusivity", "legality"),
                 whole_family: bool = False) -> dict[str, InductionResult]:
    """The induction verdicts of ``engine`` ("z3" or "cpsat") for a set: the inductive step of
    each of ``props`` the engine encodes, valid for the set only when its initial states are
    in W (checked here). ``no-stuck`` costs minutes; the others seconds. With
    ``whole_family`` (``configs`` a sample of a set too large to list) ``Init ⇒ W`` is checked
    over the whole family and W-mission allows the whole outer ring, so a proof still covers
    the set."""
    start = time.perf_counter()
    mod = importlib.import_module(f"aamverify.collaborative.induction.{engine}_step")
    n = configs.missions.shape[1]
    radius = protocol.model.airspace.radius
    bad = (family_init_violations if whole_family else init_violations)(configs, radius)
    out = {}
    for p in (p for p in props if p in mod.PROPS):
        why = bad + (depart_violations(configs, protocol.ticks.q)
                     if p == "no-stuck" else [])
        left = time_limit_s - (time.perf_counter() - start)
        if why or left <= 0:
            out[p] = InductionResult(engine, p, Verdict.UNKNOWN, time.perf_counter() - start, 0,
                                     "Init => W fails: " + "; ".join(why) if why
                                     else "time limit reached", None)
        elif p == "no-stuck":
            cells = configs.missions
            if whole_family:
                ring = tuple(sorted(int(c) for c in configs.family.lattice.outer_cells))
                origins, dests = ring, ring
            else:
                origins = tuple(sorted(set(cells[:, :, 0].ravel().tolist())))
                dests = tuple(sorted(set(cells[:, :, 1].ravel().tolist())))
            out[p] = mod.prove_step(protocol, p, n, left, origins=origins, dests=dests)
        else:
            out[p] = mod.prove_step(protocol, p, n, left)
    return out
