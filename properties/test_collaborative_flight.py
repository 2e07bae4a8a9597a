"""Safety of Collaborative plays flown continuously (``collab_u``, ``collab_rec``; the safe
protocol file at the paper's timing) under the perturbations of
:data:`aamverify.flight.perturbations.CELLS` (documented ranges; zero = the paper's scenario,
the campaign's flight bit for bit), ``collab_rec`` also under the intruder's appearance time
(:data:`aamverify.flight.perturbations.CELLS_WITH_INTRUDER`, 0 … 300 s, paper 30 s), which changes
the play itself.

The negotiated cells keep the aircraft apart if they keep to their schedule; perturbed flights
do not. Known counterexamples are ``xfail(strict=True)`` (the test passes only when the violation
is found, its ``@example`` first); the others are plain tests, evidence within the profile's
budget, not proof.
"""

from __future__ import annotations

import pytest
from cells_common import EXAMPLES, FULL, SMALL, cases, check, delayed, full, slow_in_wind
from hypothesis import example, given, settings

from aamverify.flight.kinds import Case

U, REC = "collab_u", "collab_rec"

# --- collab_u ---------------------------------------------------------------------------------


@pytest.mark.xfail(strict=True, raises=AssertionError, reason="known: a late departure")
@settings(max_examples=EXAMPLES)
@example(case=delayed(U, 0, 90.0))
@given(case=cases(U, FULL))
def test_hmd_collab_u(case: Case) -> None:
    check("hmd", case)


@pytest.mark.xfail(strict=True, raises=AssertionError, reason="known: a late departure")
@settings(max_examples=EXAMPLES)
@example(case=delayed(U, 0, 90.0))
@given(case=cases(U, FULL))
def test_nmac_collab_u(case: Case) -> None:
    check("nmac", case)


@pytest.mark.xfail(strict=True, raises=AssertionError, reason="known: a late aircraft is not "
                   "in the cell it negotiated")
@settings(max_examples=EXAMPLES)
@example(case=delayed(U, 0, 30.0))
@given(case=cases(U, FULL))
def test_cell_contract_collab_u(case: Case) -> None:
    check("cell", case)


@pytest.mark.xfail(strict=True, raises=AssertionError, reason="known: slow in a 15 m/s wind")
@settings(max_examples=EXAMPLES)
@example(case=slow_in_wind(U, 0, 0.0))  # 0.8 km beyond the excursion radius
@given(case=cases(U, FULL))
def test_excursion_collab_u(case: Case) -> None:
    check("excursion", case)


@settings(max_examples=EXAMPLES)
@given(case=cases(U, FULL))
def test_timeout_collab_u(case: Case) -> None:
    check("timeout", case)


@settings(max_examples=EXAMPLES)
@given(case=cases(U, SMALL))
def test_hmd_collab_u_small_perturbations(case: Case) -> None:
    check("hmd", case)


# --- collab_rec (the regulars on their strategic plans, the intruder negotiating) -------------

FULL_REC = full(REC)
#: Only the appearance time (0 … 300 s), the flight otherwise the paper's: the play negotiated
#: from any appearance, flown on schedule.
APPEAR = {"appear_time_s": FULL_REC["appear_time_s"]}


@pytest.mark.xfail(strict=True, raises=AssertionError, reason="known: slow in a wind")
@settings(max_examples=EXAMPLES)
@example(case=slow_in_wind(REC, 0, 0.0))
@given(case=cases(REC, FULL_REC))
def test_hmd_collab_rec(case: Case) -> None:
    check("hmd", case)


@pytest.mark.xfail(strict=True, raises=AssertionError, reason="known: slow in a wind")
@settings(max_examples=EXAMPLES)
@example(case=slow_in_wind(REC, 7, 0.0))
@given(case=cases(REC, FULL_REC))
def test_nmac_collab_rec(case: Case) -> None:
    check("nmac", case)


@pytest.mark.xfail(strict=True, raises=AssertionError, reason="known: a late aircraft is not "
                   "in the cell it holds")
@settings(max_examples=EXAMPLES)
@example(case=delayed(REC, 0, 30.0))
@given(case=cases(REC, FULL_REC))
def test_cell_contract_collab_rec(case: Case) -> None:
    check("cell", case)


@settings(max_examples=EXAMPLES)
@given(case=cases(REC, FULL_REC))
def test_timeout_collab_rec(case: Case) -> None:
    check("timeout", case)


@settings(max_examples=EXAMPLES)
@given(case=cases(REC, FULL_REC))
def test_excursion_collab_rec(case: Case) -> None:
    check("excursion", case)


@settings(max_examples=EXAMPLES)
@given(case=cases(REC, SMALL))
def test_hmd_collab_rec_small_perturbations(case: Case) -> None:
    check("hmd", case)


@settings(max_examples=EXAMPLES)
@given(case=cases(REC, APPEAR))
def test_hmd_collab_rec_any_appearance_time(case: Case) -> None:
    check("hmd", case)


@settings(max_examples=EXAMPLES)
@given(case=cases(REC, APPEAR))
def test_cell_contract_collab_rec_any_appearance_time(case: Case) -> None:
    check("cell", case)
