"""Safety and timeout properties of the coordination variant with both rules
(``models/coordination.toml``, docs/coordination.md; and variant (d), yield,
``models/coordination-yield.toml``, and variant (h), ``models/coordination-yield-toward.toml``,
on the same cases) on ``daa_u1.00nmi`` under the DAA
perturbations (documented ranges), as ``test_daa.py`` states them for the paper's DAA, and on
``daa_rec1.00nmi`` under the recovery sets' perturbations, as ``test_daa_rec.py`` does.

Its freedom from timeout *chains* is proved over the abstraction (``prove coordination``), but a
flight can still be late by the paper's 1,000 s clock (the proof's bound is 395 cell times) or
break an assumption of the abstraction: the timeout property has known counterexamples, kept
as a strict xfail with their ``@example``, as for the paper's DAA.
"""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import pytest
from hypothesis import example, given, settings, target

from aamverify.falsify.margins import evaluate
from aamverify.falsify.strategies import case_strategy
from aamverify.flight.kinds import Case, setup_of
from aamverify.flight.perturbations import DAA, RECOVERY
from aamverify.model import load_model

MODELS = Path(__file__).resolve().parents[1] / "models"
MODEL = load_model(MODELS / "coordination.toml")
YIELD = load_model(MODELS / "coordination-yield.toml")  # variant (d), the same cases
TOWARD = load_model(MODELS / "coordination-yield-toward.toml")  # variant (h), the same cases
RANGES = {n: (s.lo, s.hi) for n, s in DAA.items()}
CASES = case_strategy(setup_of(MODEL, "daa_u1.00nmi", kinds=("daa",)), RANGES)


def check(prop: str, case: Case, model=MODEL) -> None:
    """Fly the case; target its margin so the search climbs; fail on a violation."""
    out = evaluate(model, case)
    target(-out.margins[prop], label=f"{prop} margin")
    assert not out.violated(prop), (f"{prop} violated: margin {out.margins[prop]:.3f}, HMD "
                                    f"{out.hmd_m:.3f} m at {out.hmd_time_s:.1f} s: {case}")


# Found by `python benchmarks/fuzz.py --goal coordination --seeds 1` (137 examples): two of
# scenario 0's aircraft, departing 48 s and 81 s late, with 6 m / 1.5 m/s sensor noise.
NOISY_PAIR = Case("daa", "daa_u1.00nmi", 0, (0, 1), {
    "delay_s": (48.0, 81.0), "speed_error_mps": (0.0, 0.0), "heading_error_deg": (0.0, 0.0),
    "position_noise_m": 6.0, "velocity_noise_mps": 1.5, "wind_speed_mps": 1.0,
    "wind_from_deg": 117.0, "decision_period_s": 1.0}, 19)


@pytest.mark.xfail(strict=True, raises=AssertionError, reason="known: late arrivals remain")
@example(case=Case("daa", "daa_u1.00nmi", 26))  # unperturbed: a leader locked beside another
@example(case=NOISY_PAIR)
@given(case=CASES)
def test_timeout_coordination_u100(case: Case) -> None:
    check("timeout", case)


# Found by `python benchmarks/fuzz.py --goal coordination --seeds 4` (105 examples): one
# departure 67 s late, nothing else (HMD 1,059 m; exported: reports/coordination/).
LATE_DEPARTURE = Case("daa", "daa_u1.00nmi", 2177, (0, 1, 2, 3), {
    "delay_s": (0.0, 0.0, 67.0, 0.0), "speed_error_mps": (0.0, 0.0, 0.0, 0.0),
    "heading_error_deg": (0.0, 0.0, 0.0, 0.0), "position_noise_m": 0.0,
    "velocity_noise_mps": 0.0, "wind_speed_mps": 0.0, "wind_from_deg": 0.0,
    "decision_period_s": 1.0})


@pytest.mark.xfail(strict=True, raises=AssertionError,
                   reason="known under perturbation: an aircraft departing late into traffic")
@example(case=LATE_DEPARTURE)
@given(case=CASES)
def test_hmd_coordination_u100(case: Case) -> None:
    check("hmd", case)


@pytest.mark.parametrize("model", ["coordination", "yield", "toward"])
@given(case=CASES)
def test_nmac_u100(model: str, case: Case) -> None:
    """No NMAC under both rules, (d) and (h)."""
    check("nmac", case, {"coordination": MODEL, "yield": YIELD, "toward": TOWARD}[model])


# --- variant (d), yield (models/coordination-yield.toml): outside the proof a flight can time
# out (a leader forced more than leader_stalls times, an aircraft beyond reach_cells), and an
# aircraft departing late into traffic loses 0.66 nmi -------------------------------------------


@pytest.mark.xfail(strict=True, raises=AssertionError, reason="known: flights outside the proof")
@example(case=Case("daa", "daa_u1.00nmi", 6449))  # unperturbed (the full set: linear, A3)
@given(case=CASES)
def test_timeout_yield_u100(case: Case) -> None:
    check("timeout", case, YIELD)


# Found by `python benchmarks/fuzz.py --goal coordination --models
# models/coordination-yield.toml --seeds 4` (105 examples): the same departure, 60 s late.
@pytest.mark.xfail(strict=True, raises=AssertionError,
                   reason="known under perturbation: an aircraft departing late into traffic")
@example(case=replace(LATE_DEPARTURE, values={**LATE_DEPARTURE.values,
                                              "delay_s": (0.0, 0.0, 60.0, 0.0)}))
@given(case=CASES)
def test_hmd_yield_u100(case: Case) -> None:
    check("hmd", case, YIELD)


# --- variant (h), yield toward the destination (models/coordination-yield-toward.toml): no
# timeout and no HMD loss at 1.0 nmi on the flown sets, but under perturbation both remain ---

# Found by `python benchmarks/fuzz.py --goal coordination --models
# models/coordination-yield-toward.toml --seeds 0` (87 examples; (f)'s seed 0 found it too):
# two aircraft, one 1.6 m/s slow, in a 14.75 m/s wind; the second, cleared, circles 90-790 m
# from its centroid without being captured (the paper's DAA and every variant time out alike).
WINDY_PAIR = Case("daa", "daa_u1.00nmi", 122412, (1, 2), {
    "delay_s": (0.0, 0.0), "speed_error_mps": (0.0, -1.625), "heading_error_deg": (0.0, 0.0),
    "position_noise_m": 0.0, "velocity_noise_mps": 0.0, "wind_speed_mps": 14.75,
    "wind_from_deg": 303.5, "decision_period_s": 1.0}, 0)


@pytest.mark.xfail(strict=True, raises=AssertionError, reason="known: strong wind")
@example(case=WINDY_PAIR)
@given(case=CASES)
def test_timeout_toward_u100(case: Case) -> None:
    check("timeout", case, TOWARD)


# Found by the same benchmark, seed 8 (191 examples): scenario 140, V1 departing 56 s late,
# nothing else: it appears beside traffic that does not look at it (the yield rule).
LATE_V1 = Case("daa", "daa_u1.00nmi", 140, (0, 1, 2), {
    "delay_s": (0.0, 56.0, 0.0), "speed_error_mps": (0.0, 0.0, 0.0),
    "heading_error_deg": (0.0, 0.0, 0.0), "position_noise_m": 0.0, "velocity_noise_mps": 0.0,
    "wind_speed_mps": 0.0, "wind_from_deg": 0.0, "decision_period_s": 1.0})


@pytest.mark.xfail(strict=True, raises=AssertionError,
                   reason="known under perturbation: an aircraft departing late into traffic")
@example(case=LATE_V1)
@given(case=CASES)
def test_hmd_toward_u100(case: Case) -> None:
    check("hmd", case, TOWARD)


# --- the recovery sets (docs/coordination.md "The recovery sets") ---------------------------
# The rules flown in the daa_rec loop, over the recovery sets' own perturbations (the intruder's
# appearance, fewer regulars, and the daa_u ones); a recovery flight costs more, so a fifth of
# the profile's examples, as in test_daa_rec.py.

REC_RANGES = {n: (s.lo, s.hi) for n, s in RECOVERY.items()}
REC_CASES = case_strategy(setup_of(MODEL, "daa_rec1.00nmi", kinds=("daa-recovery",)),
                          REC_RANGES)
REC_EXAMPLES = max(10, settings.default.max_examples // 5)


@pytest.mark.xfail(strict=True, raises=AssertionError, reason="known: late arrivals remain")
@settings(max_examples=REC_EXAMPLES)
@example(case=Case("daa-recovery", "daa_rec1.00nmi", 861, (0, 1, 2)))  # unperturbed; it maps
@given(case=REC_CASES)
def test_timeout_coordination_rec100(case: Case) -> None:
    check("timeout", case)


# Found by `python benchmarks/fuzz.py --goal coordination --coord-set daa_rec1.00nmi --seeds 9`
# (165 examples): V1 departing 51 s late, V0 4 m/s fast; HMD 1,220.3 m at 58.8 s, 8 s after V1
# appears, the same flight as the paper's DAA's (no rule acts that early).
LATE_REGULAR = Case("daa-recovery", "daa_rec1.00nmi", 0, (0, 1, 2), {
    "decision_period_s": 1.0, "delay_s": (0.0, 51.0, 0.0),
    "speed_error_mps": (4.0, 0.0, 0.0, 0.0), "heading_error_deg": (0.0, 0.0, 0.0, 0.0),
    "position_noise_m": 0.0, "velocity_noise_mps": 0.0, "wind_speed_mps": 0.0,
    "wind_from_deg": 0.0})


@pytest.mark.xfail(strict=True, raises=AssertionError,
                   reason="known under perturbation: a regular departing late into traffic")
@settings(max_examples=REC_EXAMPLES)
@example(case=LATE_REGULAR)
@given(case=REC_CASES)
def test_hmd_coordination_rec100(case: Case) -> None:
    check("hmd", case)


# Found by CI's own search of this property for (h) (the parametrised test's examples): two
# regulars, V0 4 m/s fast, V1 departing 77 s late, 3 s before an NMAC with V0 passing its
# origin (HMD 130.7 m at 80.0 s) - the same flight under the paper's DAA and every variant:
# no DAA acts before an aircraft appears, and no rule governs departures.
LATE_NMAC_REC = Case("daa-recovery", "daa_rec1.00nmi", 0, (0, 1), {
    "appear_time_s": 30.0, "decision_period_s": 1.0, "delay_s": (0.0, 77.0),
    "speed_error_mps": (4.0, 0.0, 0.0), "heading_error_deg": (0.0, 0.0, 0.0),
    "position_noise_m": 0.0, "velocity_noise_mps": 0.0, "wind_speed_mps": 0.0,
    "wind_from_deg": 0.0}, 0)


@pytest.mark.xfail(strict=True, raises=AssertionError,
                   reason="known under perturbation: a regular departing into another")
@pytest.mark.parametrize("model", ["coordination", "toward"])
@settings(max_examples=REC_EXAMPLES)
@example(case=LATE_NMAC_REC)
@given(case=REC_CASES)
def test_nmac_rec100(model: str, case: Case) -> None:
    """NMAC under both rules and (h): a late departure into traffic (LATE_NMAC_REC)."""
    check("nmac", case, {"coordination": MODEL, "toward": TOWARD}[model])


# --- variant (h) on the recovery sets: the same kinds of counterexample ---------------------

# Found by `python benchmarks/fuzz.py --goal coordination --models
# models/coordination-yield-toward.toml --coord-set daa_rec1.00nmi --seeds 1` (57 examples):
# the regulars 1 m/s fast, V2 departing 8 s late, in a 15 m/s wind.
WINDY_REC = Case("daa-recovery", "daa_rec1.00nmi", 280525, (0, 1, 2), {
    "appear_time_s": 30.0, "decision_period_s": 1.0, "delay_s": (0.0, 0.0, 8.0),
    "speed_error_mps": (1.0, 1.0, 1.0, 0.0), "heading_error_deg": (0.0, 0.0, 0.0, 0.0),
    "position_noise_m": 0.0, "velocity_noise_mps": 0.0, "wind_speed_mps": 15.0,
    "wind_from_deg": 95.0})


@pytest.mark.xfail(strict=True, raises=AssertionError, reason="known: strong wind")
@settings(max_examples=REC_EXAMPLES)
@example(case=WINDY_REC)
@given(case=REC_CASES)
def test_timeout_toward_rec100(case: Case) -> None:
    check("timeout", case, TOWARD)


# The same benchmark's seeds 7 and 9 (27 and 6 examples): LATE_REGULAR's kind, two regulars,
# V1 52 s late, V0 4 m/s fast (LATE_REGULAR itself, 51 s late with three regulars, keeps
# 0.66 nmi under (h)).
LATE_PAIR_REC = Case("daa-recovery", "daa_rec1.00nmi", 0, (0, 1), {
    "appear_time_s": 30.0, "decision_period_s": 1.0, "delay_s": (0.0, 52.0),
    "speed_error_mps": (4.0, 0.0, 0.0), "heading_error_deg": (0.0, 0.0, 0.0),
    "position_noise_m": 0.0, "velocity_noise_mps": 0.0, "wind_speed_mps": 0.0,
    "wind_from_deg": 0.0})


@pytest.mark.xfail(strict=True, raises=AssertionError,
                   reason="known under perturbation: a regular departing late into traffic")
@settings(max_examples=REC_EXAMPLES)
@example(case=LATE_PAIR_REC)
@given(case=REC_CASES)
def test_hmd_toward_rec100(case: Case) -> None:
    check("hmd", case, TOWARD)
