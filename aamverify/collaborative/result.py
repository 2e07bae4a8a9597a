"""What an engine answers about a set: a verdict per property, with a witness for each
counterexample. Shared by every proof method so that their answers compare directly (the
properties are the vocabulary's)."""

from __future__ import annotations

from dataclasses import dataclass, field

from aamverify.verdict import Verdict

__all__ = ["EngineResult"]


@dataclass(frozen=True)
class EngineResult:
    """One engine's verdicts over one set."""

    engine: str
    verdicts: dict[str, Verdict]
    witnesses: dict[str, dict | None]  # {"missions": [[o, d], ...], "timing": w, "priority": r}
    queries: int
    wall_s: float
    detail: str
    #: verdicts on parts of a property decided on their own, e.g. ``{"no-stuck": PROVED}`` (the
    #: deadlock part of termination, by induction) while termination as a whole is UNKNOWN
    parts: dict[str, Verdict] = field(default_factory=dict)

    @property
    def verdict(self) -> Verdict:
        return Verdict.combine(self.verdicts.values())
