"""Safety of Strategic plans flown continuously (``strategic_u``) under the perturbations of
:data:`aamverify.flight.perturbations.CELLS` (documented ranges; zero = the paper's scenario,
the campaign's flight bit for bit).

A proved plan keeps the aircraft apart *if they keep to it*; a late or slow aircraft does not,
and these suites say so: with the full ranges, HMD, NMAC and the held-cell contract have known
counterexamples (``xfail(strict=True)``: the test passes only when the violation is found, its
``@example`` first), and so has excursion since the decision period is a perturbation (a long
period in a strong wind). Timeout, and HMD under small perturbations, have none known: plain
tests, evidence within the profile's budget, not proof.
"""

from __future__ import annotations

import pytest
from cells_common import EXAMPLES, FULL, SMALL, cases, check, delayed, slow_in_wind
from hypothesis import example, given, settings

from aamverify.flight.kinds import Case

S = "strategic_u"
# `benchmarks/fuzz.py --goal cells`: V3 of scenario 0 departing 35.1 s late loses 0.66 nmi
# (bisected: holds at 35.0 s); 90 s late it comes within 500 ft.
LATE = delayed(S, 0, 35.1)


@pytest.mark.xfail(strict=True, raises=AssertionError, reason="known: a late departure")
@settings(max_examples=EXAMPLES)
@example(case=LATE)
@given(case=cases(S, FULL))
def test_hmd_strategic(case: Case) -> None:
    check("hmd", case)


@pytest.mark.xfail(strict=True, raises=AssertionError, reason="known: a late departure")
@settings(max_examples=EXAMPLES)
@example(case=delayed(S, 0, 90.0))  # HMD 14.5 m
@example(case=slow_in_wind(S, 12345, 0.0))
@given(case=cases(S, FULL))
def test_nmac_strategic(case: Case) -> None:
    check("nmac", case)


@pytest.mark.xfail(strict=True, raises=AssertionError, reason="known: a late aircraft is not "
                   "in the cell its plan holds")
@settings(max_examples=EXAMPLES)
@example(case=delayed(S, 0, 30.0))  # 1.3 km outside
@given(case=cases(S, FULL))
def test_cell_contract_strategic(case: Case) -> None:
    check("cell", case)


@settings(max_examples=EXAMPLES)
@given(case=cases(S, FULL))
def test_timeout_strategic(case: Case) -> None:
    check("timeout", case)


# found by this test's ci-profile search once the decision period became a cell perturbation:
# scenario 0 in a 12 m/s wind from the North with Δt = 2 s. Downwind V1 covers 111 m per
# decision step, and its decision positions pass its destination (8 km from the centre) 158.7 m
# away at 414 s, outside the capture radius v·Δt = 88.8 m (from airspeed); it loops 10.51 km
# out and arrives at 548 s. With Δt = 1 s the same wind keeps it inside (10.02 km).
LONG_PERIOD_IN_WIND = Case("cells", S, 0, None, {"wind_speed_mps": 12.0, "wind_from_deg": 0.0,
                                                  "decision_period_s": 2.0})


@pytest.mark.xfail(strict=True, raises=AssertionError,
                   reason="known: a 2 s decision period in a 12 m/s wind misses a destination")
@settings(max_examples=EXAMPLES)
@example(case=LONG_PERIOD_IN_WIND)
@given(case=cases(S, FULL))
def test_excursion_strategic(case: Case) -> None:
    check("excursion", case)


@settings(max_examples=EXAMPLES)
@given(case=cases(S, SMALL))
def test_hmd_strategic_small_perturbations(case: Case) -> None:
    check("hmd", case)
