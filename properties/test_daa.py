"""Safety properties of the closed-loop DAA (``daa_u0.66nmi``, ``daa_u1.00nmi``) under the
perturbations of :data:`aamverify.flight.perturbations.DAA` (documented ranges, zero = the
paper).

The paper's DAA is not safe, and these suites say so: a property with a known counterexample is
``xfail(strict=True)`` — the test passes only when Hypothesis finds a violation (the kept
``@example`` first, then the search), and CI goes red if it ever stops finding one. Properties
with no known counterexample are plain tests: they pass when none is found within the profile's
budget, which is evidence, not proof. ``test_falsifier.py`` checks the search itself.
"""

from __future__ import annotations

import pytest
from hypothesis import example, given, target

from aamverify.falsify.margins import evaluate
from aamverify.falsify.strategies import case_strategy
from aamverify.flight.kinds import Case, setup_of
from aamverify.flight.perturbations import DAA
from aamverify.model import load_model

MODEL = load_model(None)
RANGES = {n: (s.lo, s.hi) for n, s in DAA.items()}
CASES = {s: case_strategy(setup_of(MODEL, s, kinds=("daa",)), RANGES)
         for s in ("daa_u0.66nmi", "daa_u1.00nmi")}


def check(prop: str, case: Case) -> None:
    """Fly the case; target its margin so the search climbs; fail on a violation."""
    out = evaluate(MODEL, case)
    target(-out.margins[prop], label=f"{prop} margin")
    assert not out.violated(prop), (f"{prop} violated: margin {out.margins[prop]:.3f}, HMD "
                                    f"{out.hmd_m:.3f} m at {out.hmd_time_s:.1f} s: {case}")


def paper(set_name: str, scenario: int, aircraft: tuple[int, ...] = (0, 1, 2, 3)) -> Case:
    """A case with no perturbation: the paper's scenario (or some of its aircraft)."""
    return Case("daa", set_name, scenario, aircraft)


# --- daa_u0.66nmi: DTHR equals the HMD threshold, so violations are everywhere ---------------

@pytest.mark.xfail(strict=True, raises=AssertionError, reason="known: HMD below 0.66 nmi")
@example(case=paper("daa_u0.66nmi", 0, (0, 1, 2)))  # shrunk: 1201.6 m at 811 s
@example(case=paper("daa_u0.66nmi", 24619, (0, 1)))  # shrunk: two aircraft, 1214.6 m
@given(case=CASES["daa_u0.66nmi"])
def test_hmd_daa_u066(case: Case) -> None:
    check("hmd", case)


@given(case=CASES["daa_u0.66nmi"])
def test_nmac_daa_u066(case: Case) -> None:
    check("nmac", case)


@pytest.mark.xfail(strict=True, raises=AssertionError, reason="known: timeout chains")
@example(case=paper("daa_u0.66nmi", 149))  # a timeout of the stateful DAA's 4,000-sample
@given(case=CASES["daa_u0.66nmi"])
def test_timeout_daa_u066(case: Case) -> None:
    check("timeout", case)


@pytest.mark.xfail(strict=True, raises=AssertionError, reason="known: chains fly out")
@example(case=paper("daa_u0.66nmi", 15577))  # an excursion of the stateful DAA's sample
@given(case=CASES["daa_u0.66nmi"])
def test_excursion_daa_u066(case: Case) -> None:
    check("excursion", case)


# --- daa_u1.00nmi ----------------------------------------------------------------------------

# Found by `aamverify fuzz --set daa_u1.00nmi --budget 10m --seed 1` after 1,450 examples
# (108 s): a 14 m/s wind and a 95 s delay of V3 bring two of scenario 0's aircraft to 1215.7 m
# (shrunk; the worst case seen, 1041.3 m, is kept too). The unperturbed set has no such case.
WIND_CASE = Case("daa", "daa_u1.00nmi", 0, (2, 3), {
    "delay_s": (0.0, 95.0), "wind_speed_mps": 14.0, "wind_from_deg": 252.0,
    "decision_period_s": 2.0})
WIND_WORST = Case("daa", "daa_u1.00nmi", 0, (2, 3), {
    "delay_s": (0.0, 97.03611498397674), "wind_speed_mps": 13.345987323208496,
    "wind_from_deg": 271.5595163228278})


@pytest.mark.xfail(strict=True, raises=AssertionError,
                   reason="known under perturbation: strong wind and a departure delay")
@example(case=WIND_CASE)
@example(case=WIND_WORST)
@given(case=CASES["daa_u1.00nmi"])
def test_hmd_daa_u100(case: Case) -> None:
    check("hmd", case)


@given(case=CASES["daa_u1.00nmi"])
def test_nmac_daa_u100(case: Case) -> None:
    check("nmac", case)


@pytest.mark.slow  # 20-35 s: every example flies 1,000 s chains
@pytest.mark.xfail(strict=True, raises=AssertionError, reason="known: timeout chains")
@example(case=paper("daa_u1.00nmi", 1430, (0, 1)))  # shrunk: a two-aircraft chain
@given(case=CASES["daa_u1.00nmi"])
def test_timeout_daa_u100(case: Case) -> None:
    check("timeout", case)


@pytest.mark.slow  # 20-35 s: every example flies 1,000 s chains
@pytest.mark.xfail(strict=True, raises=AssertionError, reason="known: chains fly out")
@example(case=paper("daa_u1.00nmi", 1430, (0, 1)))  # shrunk: 37.7 km from the centre
@given(case=CASES["daa_u1.00nmi"])
def test_excursion_daa_u100(case: Case) -> None:
    check("excursion", case)
