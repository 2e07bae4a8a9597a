"""The verdict rule of ``prove coordination``: every claimed property decided by at least two
engines, none contradicting (as ``prove collaborative``'s, docs/protocols/collaborative.md "The
verdict rule"). A property that fewer than two engines decide is UNKNOWN, never PROVED; a PROVED
against a COUNTEREXAMPLE is a contradiction, reported as COUNTEREXAMPLE and ``agree = False``."""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass

from aamverify.coordination.result import EngineResult
from aamverify.verdict import MIN_ENGINES, Verdict, decide, explain_decision

__all__ = ["MIN_ENGINES", "PropertyVerdict", "Ruling", "rule"]


@dataclass(frozen=True)
class PropertyVerdict:
    """One property under the rule: each engine's answer and who decided."""

    prop: str
    verdict: Verdict
    by_engine: dict[str, Verdict]
    decided_by: tuple[str, ...]
    contradiction: bool

    def explain(self) -> str:
        """One line: who decided, or why the property is UNKNOWN."""
        return explain_decision(self.verdict, self.by_engine, self.decided_by,
                                self.contradiction)


@dataclass(frozen=True)
class Ruling:
    """The rule applied to the engines' results over the claimed properties."""

    properties: dict[str, PropertyVerdict]

    @property
    def agree(self) -> bool:
        return not any(p.contradiction for p in self.properties.values())

    @property
    def verdict(self) -> Verdict:
        return Verdict.combine(p.verdict for p in self.properties.values())


def rule(results: Iterable[EngineResult], claims: Iterable[str]) -> Ruling:
    """Each claimed property: two deciding engines that agree, else UNKNOWN (or, when they
    contradict, COUNTEREXAMPLE)."""
    results = tuple(results)
    out = {}
    for prop in claims:
        by = {r.engine: r.verdicts.get(prop, Verdict.UNKNOWN) for r in results}
        verdict, decided, contra = decide(by)
        out[prop] = PropertyVerdict(prop, verdict, by, decided, contra)
    return Ruling(out)
