"""The verdict rule of ``prove collaborative``: every part of every property decided by at
least two independent engines, none contradicting another.

The parts: exclusivity, legality, and termination's two parts — *no stuck state* (deadlock)
and *arrival within H* (livelock). Exclusivity, legality and no-stuck are decided by the
explicit kernel, the lockstep interpreter and the Z3 and CP-SAT inductions; arrival within H by
the explicit kernel and the lockstep interpreter (and the reference interpreter, when it runs:
the two interpreters, playing every play, decide every part). A part
that fewer than two engines decide is UNKNOWN, never PROVED, and names the engines missing;
a PROVED against a COUNTEREXAMPLE is a contradiction (``prove`` exits 4).
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass

from aamverify.collaborative.result import EngineResult
from aamverify.collaborative.vocabulary import PARTS, PROPERTIES
from aamverify.verdict import MIN_ENGINES, Verdict, decide, explain_decision

__all__ = ["EXPECTED", "MIN_ENGINES", "PartVerdict", "Ruling", "engine_part", "rule"]

#: The engines expected to decide each part (named when one is missing).
EXPECTED = {"exclusivity": ("explicit", "lockstep", "z3", "cpsat"),
            "legality": ("explicit", "lockstep", "z3", "cpsat"),
            "no-stuck": ("explicit", "lockstep", "z3", "cpsat"),
            "arrival": ("explicit", "lockstep")}


def engine_part(result: EngineResult, part: str) -> Verdict:
    """What ``result`` decided about ``part``: its own verdict on the part when it gives one;
    for termination's parts, a PROVED termination proves both (an unattributed termination
    counterexample decides neither part: it counts at the property level)."""
    if part in result.parts:
        return result.parts[part]
    if part in PROPERTIES:
        return result.verdicts[part]
    return Verdict.PROVED if result.verdicts["termination"] == Verdict.PROVED else Verdict.UNKNOWN


@dataclass(frozen=True)
class PartVerdict:
    """One part under the rule: the engines' answers, who decided, who is missing."""

    part: str
    verdict: Verdict
    by_engine: dict[str, Verdict]
    decided_by: tuple[str, ...]
    missing: tuple[str, ...]
    contradiction: bool

    def explain(self) -> str:
        """One line: who decided the part, and for an UNKNOWN which engine is missing."""
        line = explain_decision(self.verdict, self.by_engine, self.decided_by,
                                self.contradiction)
        if self.contradiction or self.verdict != Verdict.UNKNOWN:
            return line
        return f"{line}; missing {', '.join(self.missing) or 'a second engine'}"


def _part(part: str, results: Iterable[EngineResult]) -> PartVerdict:
    by = {r.engine: engine_part(r, part) for r in results}
    verdict, decided, contradiction = decide(by)
    missing = tuple(e for e in EXPECTED[part] if e not in decided)
    return PartVerdict(part, verdict, by, decided, missing, contradiction)


@dataclass(frozen=True)
class Ruling:
    """The rule applied to a set of engine results."""

    parts: dict[str, PartVerdict]
    properties: dict[str, Verdict]
    #: properties on which one engine's PROVED meets another's COUNTEREXAMPLE (at the
    #: property level or on one of its parts)
    contradicted: tuple[str, ...]

    @property
    def agree(self) -> bool:
        return not self.contradicted

    @property
    def verdict(self) -> Verdict:
        return Verdict.combine(self.properties.values())


def rule(results: Iterable[EngineResult]) -> Ruling:
    """Every part of every property decided by at least two engines, none contradicting."""
    results = tuple(results)
    parts = {p: _part(p, results) for ps in PARTS.values() for p in ps}
    props: dict[str, Verdict] = {}
    contradicted = []
    for prop, names in PARTS.items():
        mine = [parts[p] for p in names]
        whole = {r.verdicts[prop] for r in results} - {Verdict.UNKNOWN}
        found = sum(r.verdicts[prop] == Verdict.COUNTEREXAMPLE for r in results)
        if any(p.contradiction for p in mine) or len(whole) > 1:
            contradicted.append(prop)
            props[prop] = Verdict.COUNTEREXAMPLE
        elif any(p.verdict == Verdict.COUNTEREXAMPLE for p in mine) or found >= MIN_ENGINES:
            props[prop] = Verdict.COUNTEREXAMPLE
        elif all(p.verdict == Verdict.PROVED for p in mine):
            props[prop] = Verdict.PROVED
        else:
            props[prop] = Verdict.UNKNOWN
    return Ruling(parts, props, tuple(contradicted))
