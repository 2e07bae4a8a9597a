"""The threshold search (:func:`aamverify.falsify.threshold.threshold`) on the cell sets: sizes
are distances from the paper's value, the search stays in the documented range, and the
crossing it reports is bracketed by flights that fail above it and hold below it."""

from __future__ import annotations

import pytest

from aamverify.errors import InputError
from aamverify.falsify.margins import evaluate
from aamverify.falsify.threshold import _bisect, _ranges_for, threshold
from aamverify.falsify.threshold import scaled as _scaled
from aamverify.falsify.threshold import size_of as _size_of
from aamverify.flight.kinds import Case
from aamverify.flight.perturbations import CELLS_WITH_INTRUDER
from aamverify.model import load_model

MODEL = load_model(None)
VOCAB = CELLS_WITH_INTRUDER  # a superset of strategic_u's: the same specs


def CellCase(set_name, scenario, values=None):  # noqa: N802
    return Case("cells", set_name, scenario, None, values or {})


def size_of(case, name):
    return _size_of(case, name, VOCAB)


def scaled(case, name, factor):
    return _scaled(case, name, factor, VOCAB)


def test_sizes_are_distances_from_the_zero_point_and_scaling_keeps_it() -> None:
    case = CellCase("collab_rec", 3, {"decision_period_s": 0.6, "appear_time_s": 90.0,
                                      "delay_s": (0.0, 12.0, 0.0, 4.0)})
    assert size_of(case, "decision_period_s") == pytest.approx(0.4)
    assert size_of(case, "appear_time_s") == pytest.approx(60.0)
    assert size_of(case, "delay_s") == pytest.approx(12.0)
    assert size_of(case, "wind_speed_mps") == 0.0  # absent: at its zero point
    half = scaled(case, "decision_period_s", 0.5)
    assert half.values["decision_period_s"] == pytest.approx(0.8)
    assert half.values["appear_time_s"] == 90.0  # the others unchanged
    assert scaled(case, "appear_time_s", 0.0).values["appear_time_s"] == 30.0
    assert scaled(case, "delay_s", 0.25).values["delay_s"] == pytest.approx((0, 3, 0, 1))


def test_search_ranges_lie_within_the_bound_and_the_documented_range() -> None:
    spec = CELLS_WITH_INTRUDER
    assert _ranges_for(spec["decision_period_s"], 1.0) == {"decision_period_s": (0.5, 2.0)}
    assert _ranges_for(spec["decision_period_s"], 0.2) == {"decision_period_s": (0.8, 1.2)}
    assert _ranges_for(spec["appear_time_s"], 270.0) == {"appear_time_s": (0.0, 300.0)}
    assert _ranges_for(spec["appear_time_s"], 10.0) == {"appear_time_s": (20.0, 40.0)}
    assert _ranges_for(spec["speed_error_mps"], 2.0) == {"speed_error_mps": (-2.0, 2.0)}
    assert _ranges_for(spec["delay_s"], 30.0) == {"delay_s": (0.0, 30.0)}
    assert _ranges_for(spec["wind_speed_mps"], 3.0) == {"wind_speed_mps": (0.0, 3.0),
                                                        "wind_from_deg": (0.0, 360.0)}


def test_the_appearance_time_is_sized_only_where_there_is_an_intruder() -> None:
    with pytest.raises(InputError, match="appear_time_s.*strategic_u: allowed delay_s"):
        threshold(MODEL, "strategic_u", "appear_time_s")
    with pytest.raises(InputError, match="wind_from_deg"):
        threshold(MODEL, "collab_rec", "wind_from_deg")


def test_bisection_brackets_the_crossing_of_a_late_aircraft() -> None:
    """V3 of strategic_u scenario 0 flying 60 s late loses 0.66 nmi; the bisection's two
    sizes are within the tolerance, the flight just above fails and the one just below holds
    (flown again here, not taken from the bisection)."""
    late = CellCase("strategic_u", 0, {"delay_s": (0.0, 0.0, 0.0, 60.0)})
    assert evaluate(MODEL, late).margins["hmd"] < 0
    below, above, case, margin = _bisect(MODEL, late, "delay_s", "hmd", 0.05, VOCAB)
    assert 0 < above - below <= 0.05 and 0 < below < 60
    assert margin < 0 and evaluate(MODEL, case).margins["hmd"] == margin
    held = scaled(late, "delay_s", below / 60.0)
    assert evaluate(MODEL, held).margins["hmd"] >= 0


@pytest.mark.slow
def test_the_search_reaches_a_known_crossing_and_confirms_its_bracket() -> None:
    """The seeded search over all of strategic_u must report a delay crossing no larger than
    the one bisected from a known late aircraft (it may find a smaller one elsewhere), with a
    failing flight at it and a holding one just below."""
    late = CellCase("strategic_u", 0, {"delay_s": (0.0, 0.0, 0.0, 60.0)})
    _, known, _, _ = _bisect(MODEL, late, "delay_s", "hmd", 0.12, VOCAB)
    res = threshold(MODEL, "strategic_u", "delay_s", examples=300, seed=0)
    assert res.size is not None and res.size <= known + 0.12
    assert res.case is not None and evaluate(MODEL, res.case).margins["hmd"] < 0
    assert res.below is not None and res.size - res.below <= 0.12 + 1e-9
    held = scaled(res.case, "delay_s", res.below / res.size)
    assert evaluate(MODEL, held).margins["hmd"] >= 0
    assert res.examples > 300 and res.searches >= 2  # the last search, below, found nothing
