"""What an engine answers about an abstraction: a verdict per property it decided, with a
witness for each counterexample (a run of states, replayed by the reference semantics)."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

from aamverify.verdict import Verdict

__all__ = ["EngineResult", "Witness", "settle"]


@dataclass(frozen=True)
class Witness:
    """A counterexample: a run of states from an initial one; ``loop`` is the index the last
    state steps back to (a lasso: an aircraft that never arrives), None for a run ending in a
    state that breaks exclusivity."""

    states: tuple
    loop: int | None = None


@dataclass(frozen=True)
class EngineResult:
    """One engine's verdicts over one abstraction."""

    engine: str
    verdicts: dict[str, Verdict]
    witnesses: dict[str, Witness | None]
    wall_s: float
    detail: str
    #: figures of the engine, e.g. states explored or the worst case found
    figures: dict = field(default_factory=dict)

    @property
    def verdict(self) -> Verdict:
        return Verdict.combine(self.verdicts.values())


def settle(claim: str, proved: bool, search: Callable[[], Witness | None], bound: int,
           depth: int) -> tuple[Verdict, Witness | None, str]:
    """A claim's (``exclusivity`` or ``arrival``) ``(verdict, witness, note)`` in a symbolic
    engine: PROVED by its certificate, else a search from the initial states for a real
    counterexample, up to ``depth`` rounds (none found: UNKNOWN). ``bound``: the arrival bound
    the certificate gives, in rounds."""
    if claim == "exclusivity":
        proved_note, failed, found, none = ("exclusivity by an inductive invariant",
                                            "exclusivity: invariant not inductive",
                                            "a reachable clash", f"none within {depth} rounds")
    else:
        proved_note, failed, found, none = (f"arrival: rho falls every round, bound {bound} "
                                            "rounds", "arrival: rho does not always fall",
                                            "a reachable cycle", f"no cycle within {depth} rounds")
    if proved:
        return Verdict.PROVED, None, proved_note
    w = search()
    return (Verdict.UNKNOWN if w is None else Verdict.COUNTEREXAMPLE, w,
            f"{failed}; {found if w else none}")
