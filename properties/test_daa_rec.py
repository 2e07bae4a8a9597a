"""Safety properties of the DAA recovery sets (``daa_rec0.66nmi``, ``daa_rec1.00nmi``: regulars
on their strategic plans with DAA, a DAA-cooperative intruder) under the perturbations of
:data:`aamverify.flight.perturbations.RECOVERY` — the intruder's appearance time (0 … 300 s,
paper 30 s), the decision period (0.5 … 2 s, paper 1 s), and the ``daa_u`` perturbations: a
departure delay per regular (0 … 120 s), airspeed (±4.44 m/s) and initial heading (±15°)
errors per aircraft, position (≤ 200 m) and velocity (≤ 5 m/s) sensor noise, a wind up to
15 m/s — and with fewer regulars.

A pair already within a property's threshold when it first exists (an intruder appearing on a
regular) is *appeared in conflict*: its separation counts only once it has separated
(``aamverify.falsify.margins.appeared_in_conflict``, docs/sim.md), so such pop-ups are not
violations of the loop; ``test_a_pop_up_is_appeared_in_conflict`` keeps the one the search
found.

Known counterexamples are ``xfail(strict=True)`` (the test passes only when the violation is
found, its ``@example`` first); the others are plain tests: evidence within the profile's
budget, not proof. A recovery flight costs about 0.2 s, so these run a fifth of the profile's
examples (``ci``: 20 each; ``long``: 400).
"""

from __future__ import annotations

import pytest
from hypothesis import example, given, settings, target

from aamverify.falsify.margins import evaluate
from aamverify.falsify.strategies import case_strategy
from aamverify.flight.kinds import Case, setup_of
from aamverify.flight.perturbations import RECOVERY
from aamverify.model import load_model

MODEL = load_model(None)
RANGES = {n: (s.lo, s.hi) for n, s in RECOVERY.items()}
EXAMPLES = max(10, settings.default.max_examples // 5)
R066, R100 = "daa_rec0.66nmi", "daa_rec1.00nmi"


def cases(set_name: str):
    return case_strategy(setup_of(MODEL, set_name, kinds=("daa-recovery",)), RANGES)


def check(prop: str, case: Case) -> None:
    """Fly the case; target its margin so the search climbs; fail on a violation."""
    out = evaluate(MODEL, case)
    target(-out.margins[prop], label=f"{prop} margin")
    assert not out.violated(prop), (f"{prop} violated: margin {out.margins[prop]:.3f}, HMD "
                                    f"{out.hmd_m:.3f} m at {out.hmd_time_s:.1f} s: {case}")


def paper(set_name: str, scenario: int, regulars: tuple[int, ...] = (0, 1, 2)) -> Case:
    """The paper's scenario (intruder at 30 s, Δt = 1 s), or some of its regulars."""
    return Case("daa-recovery", set_name, scenario, regulars)


# --- daa_rec0.66nmi --------------------------------------------------------------------------

@pytest.mark.xfail(strict=True, raises=AssertionError, reason="known: HMD below 0.66 nmi")
@settings(max_examples=EXAMPLES)
@example(case=paper(R066, 0, (2,)))  # shrunk: one regular and the intruder, 1208.1 m
@given(case=cases(R066))
def test_hmd_daa_rec066(case: Case) -> None:
    check("hmd", case)


# `aamverify fuzz --set daa_rec1.00nmi --budget 5m --seed 1` (423 examples, 67 s, before the
# appeared-in-conflict rule): an intruder appearing at its origin centroid just as a regular's
# plan takes it through that cell. At 270 s V0 of scenario 0 is at cell 10's centroid, the
# intruder's origin: 11.5 m apart on appearance (9.2 m closest), nothing a DAA can resolve —
# appeared in conflict; at 241 s, beyond 0.66 nmi on appearance with 5 s of warning: 1209 m,
# a violation of the loop.
POP_UP = {"appear_time_s": 270.0}
LATE_WARNING = {"appear_time_s": 241.0}


@pytest.mark.parametrize("set_name", [R066, R100])
def test_a_pop_up_is_appeared_in_conflict(set_name: str) -> None:
    out = evaluate(MODEL, Case("daa-recovery", set_name, 0, (0,), POP_UP))
    assert out.hmd_m < 152.4  # the raw minimum: the pop-up itself
    for prop in ("hmd", "nmac"):
        assert [p[:2] for p in out.appeared_in_conflict[prop]] == [(0, 1)]
        assert not out.violated(prop)


@settings(max_examples=EXAMPLES)
@given(case=cases(R066))
def test_nmac_daa_rec066(case: Case) -> None:
    # none known once pop-ups are appeared in conflict (test_a_pop_up_is_appeared_in_conflict)
    check("nmac", case)


@pytest.mark.xfail(strict=True, raises=AssertionError, reason="known: timeout chains")
@settings(max_examples=EXAMPLES)
@example(case=paper(R066, 27487))  # 36 s of flight still to go at the timeout
@given(case=cases(R066))
def test_timeout_daa_rec066(case: Case) -> None:
    check("timeout", case)


# found by this test's own ci-profile search once the daa_u perturbations were added: two
# regulars 54 and 74 s late, one 2 m/s fast, 45 m of position noise, a 12.75 m/s wind: 11.3 km
# from the centre. Each of the four is needed (without any one: inside, 8.0 km).
LATE_IN_WIND = Case("daa-recovery", R066, 612, (0, 1, 2), {
    "delay_s": (54.3125, 74.5, 0.0), "speed_error_mps": (0.0, 2.0, 0.0, 0.0),
    "position_noise_m": 45.0, "wind_speed_mps": 12.75, "wind_from_deg": 8.0}, 5424310)


@pytest.mark.xfail(strict=True, raises=AssertionError,
                   reason="known under perturbation: late regulars in a wind fly out")
@settings(max_examples=EXAMPLES)
@example(case=LATE_IN_WIND)
@given(case=cases(R066))
def test_excursion_daa_rec066(case: Case) -> None:
    # the 1,000-scenario study saw 18 excursions (1.8 %); unperturbed, a bounded search meets
    # none
    check("excursion", case)


# --- daa_rec1.00nmi --------------------------------------------------------------------------

@pytest.mark.xfail(strict=True, raises=AssertionError,
                   reason="known under perturbation: a late intruder appearing near a regular")
@settings(max_examples=EXAMPLES)
@example(case=Case("daa-recovery", R100, 0, (0,), LATE_WARNING))  # shrunk: 1209.0 m at 246.5 s
@given(case=cases(R100))
def test_hmd_daa_rec100(case: Case) -> None:
    # unperturbed none is known: the 1,000-scenario study's minimum is 1,774 m
    check("hmd", case)


@settings(max_examples=EXAMPLES)
@given(case=cases(R100))
def test_nmac_daa_rec100(case: Case) -> None:
    # none known once pop-ups are appeared in conflict (test_a_pop_up_is_appeared_in_conflict)
    check("nmac", case)


@pytest.mark.xfail(strict=True, raises=AssertionError, reason="known: timeout chains")
@settings(max_examples=EXAMPLES)
@example(case=paper(R100, 27487, (0, 1)))  # shrunk: two regulars and the intruder
@given(case=cases(R100))
def test_timeout_daa_rec100(case: Case) -> None:
    check("timeout", case)


@pytest.mark.xfail(strict=True, raises=AssertionError, reason="known: chains fly out")
@settings(max_examples=EXAMPLES)
@example(case=paper(R100, 5867, (0, 2)))  # shrunk: 20.4 km from the centre
@given(case=cases(R100))
def test_excursion_daa_rec100(case: Case) -> None:
    check("excursion", case)
