"""Verdicts shared by every prover (docs/architecture.md, "What it answers")."""

from collections.abc import Mapping
from enum import StrEnum

__all__ = ["MIN_ENGINES", "Verdict", "decide", "explain_decision"]

#: The verdict rule: a claim is PROVED (or refuted) only when this many engines decide it.
MIN_ENGINES = 2


class Verdict(StrEnum):
    """The outcome of a proof. UNKNOWN (a timeout, a resource limit, a solver's "unknown") is
    never PROVED; COUNTEREXAMPLE means a property or a cross-check failed on a concrete case."""

    PROVED = "PROVED"
    COUNTEREXAMPLE = "COUNTEREXAMPLE"
    UNKNOWN = "UNKNOWN"

    @staticmethod
    def combine(verdicts) -> "Verdict":
        """Overall verdict of many: any counterexample wins, then any unknown; none is UNKNOWN."""
        seen = set(verdicts)
        if Verdict.COUNTEREXAMPLE in seen:
            return Verdict.COUNTEREXAMPLE
        if Verdict.UNKNOWN in seen or not seen:
            return Verdict.UNKNOWN
        return Verdict.PROVED


def decide(by_engine: Mapping[str, Verdict]) -> tuple[Verdict, tuple[str, ...], bool]:
    """One claim under the verdict rule: ``(verdict, the engines that decided it, whether two
    of them contradict)``. Two deciding engines that agree give their verdict; a PROVED
    against a COUNTEREXAMPLE is a COUNTEREXAMPLE and a contradiction; fewer than
    :data:`MIN_ENGINES` deciding give UNKNOWN, never PROVED."""
    decided = tuple(e for e, v in by_engine.items() if v != Verdict.UNKNOWN)
    said = {by_engine[e] for e in decided}
    if len(said) > 1:
        return Verdict.COUNTEREXAMPLE, decided, True
    if len(decided) >= MIN_ENGINES:
        return said.pop(), decided, False
    return Verdict.UNKNOWN, decided, False


def explain_decision(verdict: Verdict, by_engine: Mapping[str, Verdict],
                     decided_by: tuple[str, ...], contradiction: bool) -> str:
    """One line: who decided the claim, or why it is UNKNOWN."""
    if contradiction:
        said = ", ".join(f"{e} {v}" for e, v in by_engine.items() if v != Verdict.UNKNOWN)
        return f"ENGINES CONTRADICT EACH OTHER ({said})"
    who = ", ".join(decided_by) or "no engine"
    if verdict != Verdict.UNKNOWN:
        return f"decided by {who}"
    return f"decided by {who}{' only' if decided_by else ''}; at least {MIN_ENGINES} needed"
