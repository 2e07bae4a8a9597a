"""The tracking tube: how far a flown aircraft may be from its reference (docs/separation.md).

Not proved yet. The tracker of :mod:`aamverify.flight.cells` picks, once per decision period, the
least-cost command of a grid and golden-section search; a certificate for it (a barrier or
Lyapunov function checked symbolically and by a second method) has not been built. This module
states the claim the prover needs and answers UNKNOWN for it, so no separation bound of the
flown aircraft is ever reported PROVED on a measured tube.
"""

from __future__ import annotations

from dataclasses import dataclass

from aamverify.verdict import Verdict

__all__ = ["TubeResult", "prove_tube"]


@dataclass(frozen=True)
class TubeResult:
    """``verdict`` for "every flown aircraft stays within ``width`` m of its reference";
    ``engines`` that decided it; ``reason`` when it is not PROVED."""

    verdict: Verdict
    width: float | None
    engines: tuple[str, ...]
    reason: str


def prove_tube() -> TubeResult:
    """UNKNOWN: no certificate exists yet (the measured largest tracking error, 3.8 m over the
    committed study, is a measurement and is not used)."""
    return TubeResult(Verdict.UNKNOWN, None, (),
                      "no barrier/Lyapunov certificate of the tracker yet (not measured in)")
