"""Verdicts shared by every prover (docs/architecture.md, "What it answers")."""

from enum import StrEnum

__all__ = ["Verdict"]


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
