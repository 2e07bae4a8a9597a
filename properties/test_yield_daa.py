"""Timeout and safety properties of the yield variant (``models/coordination-yield.toml``,
docs/coordination.md "(d) Yield") on ``daa_u1.00nmi`` under the DAA perturbations (documented
ranges), as ``test_coordinated_daa.py`` states them for both rules.

Its freedom from timeout chains is proved over the abstraction (``prove coordination``); a
flight that breaks an assumption (a leader forced more than ``leader_stalls`` times by a
lower-priority aircraft within DTHR, an aircraft beyond ``reach_cells``) is outside the proof
and can still time out, and an aircraft departing late into traffic loses 0.66 nmi: both kept
as strict xfails with their ``@example``.
"""

from __future__ import annotations

from pathlib import Path

import pytest
from hypothesis import example, given, target

from aamverify.falsify.margins import evaluate
from aamverify.falsify.strategies import case_strategy
from aamverify.flight.kinds import Case, setup_of
from aamverify.flight.perturbations import DAA
from aamverify.model import load_model

MODEL = load_model(Path(__file__).resolve().parents[1] / "models" / "coordination-yield.toml")
RANGES = {n: (s.lo, s.hi) for n, s in DAA.items()}
CASES = case_strategy(setup_of(MODEL, "daa_u1.00nmi", kinds=("daa",)), RANGES)


def check(prop: str, case: Case) -> None:
    """Fly the case; target its margin so the search climbs; fail on a violation."""
    out = evaluate(MODEL, case)
    target(-out.margins[prop], label=f"{prop} margin")
    assert not out.violated(prop), (f"{prop} violated: margin {out.margins[prop]:.3f}, HMD "
                                    f"{out.hmd_m:.3f} m at {out.hmd_time_s:.1f} s: {case}")


# Found by flying the whole set (campaign run --model models/coordination-yield.toml):
# unperturbed, two aircraft fly out side by side (linear chain; V1 beyond reach_cells, A3).
@pytest.mark.xfail(strict=True, raises=AssertionError, reason="known: flights outside the proof")
@example(case=Case("daa", "daa_u1.00nmi", 6449))
@given(case=CASES)
def test_timeout_yield_u100(case: Case) -> None:
    check("timeout", case)


# Found by `python benchmarks/fuzz.py --goal coordination --models
# models/coordination-yield.toml --seeds 4` (105 examples): one departure 60 s late.
LATE_DEPARTURE = Case("daa", "daa_u1.00nmi", 2177, (0, 1, 2, 3), {
    "delay_s": (0.0, 0.0, 60.0, 0.0), "speed_error_mps": (0.0, 0.0, 0.0, 0.0),
    "heading_error_deg": (0.0, 0.0, 0.0, 0.0), "position_noise_m": 0.0,
    "velocity_noise_mps": 0.0, "wind_speed_mps": 0.0, "wind_from_deg": 0.0,
    "decision_period_s": 1.0})


@pytest.mark.xfail(strict=True, raises=AssertionError,
                   reason="known under perturbation: an aircraft departing late into traffic")
@example(case=LATE_DEPARTURE)
@given(case=CASES)
def test_hmd_yield_u100(case: Case) -> None:
    check("hmd", case)


@given(case=CASES)
def test_nmac_yield_u100(case: Case) -> None:
    check("nmac", case)
