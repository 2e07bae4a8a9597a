"""What the cell-method property suites share: the check, the example budget, the ranges.

Not a test module (pytest collects ``test_*.py`` only)."""

from __future__ import annotations

from hypothesis import settings, target

from aamverify.falsify.margins import evaluate
from aamverify.falsify.strategies import case_strategy
from aamverify.flight.kinds import Case, setup_of
from aamverify.flight.perturbations import CELLS
from aamverify.model import load_model

MODEL = load_model(None)
FULL = {n: (s.lo, s.hi) for n, s in CELLS.items()}


def full(set_name: str) -> dict[str, tuple[float, float]]:
    """Every documented range of a set's vocabulary (``collab_rec`` adds the appearance
    time)."""
    return {n: (s.lo, s.hi) for n, s in setup_of(MODEL, set_name).vocabulary.items()}



# Small perturbations, each below the smallest crossing `benchmarks/fuzz.py --goal cells`
# found (reports/fuzz/README.md): delay 10 s, airspeed ±1 m/s, heading ±15°, wind 2 m/s.
SMALL = {"delay_s": (0.0, 10.0), "speed_error_mps": (-1.0, 1.0),
         "heading_error_deg": (-15.0, 15.0), "wind_speed_mps": (0.0, 2.0),
         "wind_from_deg": (0.0, 360.0)}
#: A fifth of the profile's examples (ci: 20, long: 400): a cell flight costs ~20 ms plus, on
#: a scenario not met before, its plan or play; the whole properties step stays within budget.
EXAMPLES = max(10, settings.default.max_examples // 5)


def cases(set_name: str, ranges: dict):
    return case_strategy(setup_of(MODEL, set_name, kinds=("cells",)), ranges)


def check(prop: str, case: Case) -> None:
    """Fly the case; target its margin so the search climbs; fail on a violation."""
    out = evaluate(MODEL, case)
    target(-out.margins[prop], label=f"{prop} margin")
    assert not out.violated(prop), (f"{prop} violated: margin {out.margins[prop]:.3f}, HMD "
                                    f"{out.hmd_m:.3f} m at {out.hmd_time_s:.1f} s: {case}")


def delayed(set_name: str, scenario: int, delay_s: float, aircraft: int = 3,
            n: int = 4) -> Case:
    """The scenario with one aircraft departing ``delay_s`` late, the others on time."""
    d = [0.0] * n
    d[aircraft] = delay_s
    return Case("cells", set_name, scenario, None, {"delay_s": tuple(d)})


def slow_in_wind(set_name: str, scenario: int, from_deg: float) -> Case:
    """Every aircraft 10 % slow in a 15 m/s wind."""
    return Case("cells", set_name, scenario, None, {"speed_error_mps": (-4.44,) * 4,
                                                    "wind_speed_mps": 15.0,
                                                    "wind_from_deg": from_deg})
