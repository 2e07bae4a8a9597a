"""Safety properties of the DAA recovery sets (``daa_rec0.66nmi``, ``daa_rec1.00nmi``: regulars
on their strategic plans with DAA, a DAA-cooperative intruder) under the perturbations of
:data:`aamverify.fuzz_rec.REC_PERTURBATIONS` — the intruder's appearance time (0 … 300 s,
paper 30 s) and the decision period (0.5 … 2 s, paper 1 s) — and with fewer regulars.

Known counterexamples are ``xfail(strict=True)`` (the test passes only when the violation is
found, its ``@example`` first); the others are plain tests: evidence within the profile's
budget, not proof. A recovery flight costs about 0.2 s, so these run a fifth of the profile's
examples (``ci``: 20 each; ``long``: 400).
"""

from __future__ import annotations

import pytest
from hypothesis import example, given, settings, target

from aamverify.fuzz_rec import (
    REC_PERTURBATIONS,
    RecCase,
    evaluate_rec,
    rec_case_strategy,
    rec_family,
)
from aamverify.model import load_model

MODEL = load_model(None)
RANGES = {n: (s.lo, s.hi) for n, s in REC_PERTURBATIONS.items()}
EXAMPLES = max(10, settings.default.max_examples // 5)
R066, R100 = "daa_rec0.66nmi", "daa_rec1.00nmi"


def cases(set_name: str):
    fam = rec_family(MODEL, set_name)
    return rec_case_strategy(set_name, fam.count, fam.n_aircraft - 1, RANGES)


def check(prop: str, case: RecCase) -> None:
    """Fly the case; target its margin so the search climbs; fail on a violation."""
    out = evaluate_rec(MODEL, case)
    target(-out.margins[prop], label=f"{prop} margin")
    assert not out.violated(prop), (f"{prop} violated: margin {out.margins[prop]:.3f}, HMD "
                                    f"{out.hmd_m:.3f} m at {out.hmd_time_s:.1f} s: {case}")


def paper(set_name: str, scenario: int, regulars: tuple[int, ...] = (0, 1, 2)) -> RecCase:
    """The paper's scenario (intruder at 30 s, Δt = 1 s), or some of its regulars."""
    return RecCase(set_name, scenario, regulars)


# --- daa_rec0.66nmi --------------------------------------------------------------------------

@pytest.mark.xfail(strict=True, raises=AssertionError, reason="known: HMD below 0.66 nmi")
@settings(max_examples=EXAMPLES)
@example(case=paper(R066, 0, (2,)))  # shrunk: one regular and the intruder, 1208.1 m
@given(case=cases(R066))
def test_hmd_daa_rec066(case: RecCase) -> None:
    check("hmd", case)


# `aamverify fuzz --set daa_rec1.00nmi --budget 5m --seed 1` (423 examples, 67 s): an intruder
# appearing at its origin centroid just as a regular's plan takes it through that cell. At
# 270 s V0 of scenario 0 is at cell 10's centroid, the intruder's origin: 9.2 m apart on
# appearance, nothing a DAA can resolve; at 241 s, 5 s of warning: 1209 m.
POP_UP = {"appear_time_s": 270.0}
LATE_WARNING = {"appear_time_s": 241.0}


@pytest.mark.xfail(strict=True, raises=AssertionError,
                   reason="known under perturbation: the intruder appears on a regular")
@settings(max_examples=EXAMPLES)
@example(case=RecCase(R066, 0, (0,), POP_UP))
@given(case=cases(R066))
def test_nmac_daa_rec066(case: RecCase) -> None:
    check("nmac", case)


@pytest.mark.xfail(strict=True, raises=AssertionError, reason="known: timeout chains")
@settings(max_examples=EXAMPLES)
@example(case=paper(R066, 27487))  # 36 s of flight still to go at the timeout
@given(case=cases(R066))
def test_timeout_daa_rec066(case: RecCase) -> None:
    check("timeout", case)


@settings(max_examples=EXAMPLES)
@given(case=cases(R066))
def test_excursion_daa_rec066(case: RecCase) -> None:
    # the 1,000-scenario study saw 18 excursions (1.8 %); the bounded search meets none
    check("excursion", case)


# --- daa_rec1.00nmi --------------------------------------------------------------------------

@pytest.mark.xfail(strict=True, raises=AssertionError,
                   reason="known under perturbation: a late intruder appearing near a regular")
@settings(max_examples=EXAMPLES)
@example(case=RecCase(R100, 0, (0,), LATE_WARNING))  # shrunk: 1209.0 m at 246.5 s
@given(case=cases(R100))
def test_hmd_daa_rec100(case: RecCase) -> None:
    # unperturbed none is known: the 1,000-scenario study's minimum is 1,774 m
    check("hmd", case)


@pytest.mark.xfail(strict=True, raises=AssertionError,
                   reason="known under perturbation: the intruder appears on a regular")
@settings(max_examples=EXAMPLES)
@example(case=RecCase(R100, 0, (0,), POP_UP))
@given(case=cases(R100))
def test_nmac_daa_rec100(case: RecCase) -> None:
    check("nmac", case)


@pytest.mark.xfail(strict=True, raises=AssertionError, reason="known: timeout chains")
@settings(max_examples=EXAMPLES)
@example(case=paper(R100, 27487, (0, 1)))  # shrunk: two regulars and the intruder
@given(case=cases(R100))
def test_timeout_daa_rec100(case: RecCase) -> None:
    check("timeout", case)


@pytest.mark.xfail(strict=True, raises=AssertionError, reason="known: chains fly out")
@settings(max_examples=EXAMPLES)
@example(case=paper(R100, 5867, (0, 2)))  # shrunk: 20.4 km from the centre
@given(case=cases(R100))
def test_excursion_daa_rec100(case: RecCase) -> None:
    check("excursion", case)
