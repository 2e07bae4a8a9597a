"""What an engine answers about a set: a verdict per property, with a witness for each
counterexample. Shared by the explicit, Z3 and CP-SAT engines so that they compare directly."""

from __future__ import annotations

from dataclasses import dataclass, field

from aamverify.verdict import Verdict

PROPERTIES = ("exclusivity", "termination", "legality")
STATEMENTS = {
    "exclusivity": "no cell is held by two aircraft over overlapping intervals, and no edge is "
                   "crossed by two aircraft in opposite directions at the same instant",
    "termination": "every aircraft reaches its destination within H cell times of its first "
                   "entry attempt; no aircraft is ever left without a legal next cell (no "
                   "deadlock, no livelock, no stuck state)",
    "legality": "every move is to a neighbouring cell inside the airspace (a fixed-wing aircraft "
                "neither hovers, jumps nor leaves the lattice)",
}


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
