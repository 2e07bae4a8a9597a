"""Hypothesis strategies of the cases of any set, and the user's ranges over its vocabulary.

A searched case is drawn as: a scenario id (shrinking toward 0, or toward the first of the
given scenarios), the aircraft it flies when its kind chooses them (shrinking toward fewer:
at least two of a ``daa`` scenario's aircraft, at least one regular of a ``daa-recovery`` one,
whose intruder always flies; every aircraft of a cell scenario), then each perturbation of the
ranges as an offset from its zero point (shrinking toward the paper's value, or the range's
nearest end), and the sensor noise's seed when there is noise.
"""

from __future__ import annotations

import functools
import math
import operator
from typing import Any

from hypothesis import strategies as st

from aamverify.errors import InputError
from aamverify.flight.kinds import Case, FlightSetup
from aamverify.flight.perturbations import PerturbationSpec, Vocabulary

__all__ = ["case_strategy", "parse_ranges", "perturbation_values"]


def parse_ranges(items: list[str] | None, vocabulary: Vocabulary,
                 where: str = "") -> dict[str, tuple[float, float]]:
    """``NAME=LO:HI`` overrides over the documented ranges (the default for every name) of a
    perturbation ``vocabulary``; ``where`` names the set in the error of an unknown name."""
    ranges = {n: (s.lo, s.hi) for n, s in vocabulary.items()}
    for item in items or ():
        name, sep, rng = item.partition("=")
        if name not in vocabulary:
            raise InputError(f"--perturb {item!r}: unknown perturbation {name!r}"
                             f"{' for ' + where if where else ''}: allowed "
                             f"{', '.join(vocabulary)}")
        spec = vocabulary[name]
        lo_s, sep2, hi_s = rng.partition(":")
        try:
            lo, hi = float(lo_s), float(hi_s)
        except ValueError:
            lo = hi = math.nan
        if not sep or not sep2 or not (spec.lo <= lo <= hi <= spec.hi):
            raise InputError(f"--perturb {item!r}: allowed {name}=LO:HI with "
                             f"{spec.lo:g} <= LO <= HI <= {spec.hi:g} ({spec.unit})")
        ranges[name] = (lo, hi)
    return ranges


def perturbation_values(spec: PerturbationSpec, lo: float, hi: float) -> st.SearchStrategy:
    """One perturbation in [lo, hi], drawn as an offset from its zero point so that it shrinks
    toward the paper's value (or the range's nearest end)."""
    if lo == hi:
        return st.just(lo)
    return st.floats(lo - spec.zero, hi - spec.zero, allow_nan=False).map(
        functools.partial(operator.add, spec.zero))


def case_strategy(setup: FlightSetup, ranges: dict[str, tuple[float, float]],
                  scenarios: tuple[int, ...] | None = None) -> st.SearchStrategy[Case]:
    """Cases of the set of ``setup`` over ``ranges`` (perturbations not named there stay at
    their zero points); ``scenarios`` restricts the scenario ids."""
    kind, vocab, fam = setup.flight_kind, setup.vocabulary, setup.family
    pool = kind.choosable(fam.n_aircraft)
    ids = st.integers(0, fam.count - 1) if not scenarios else st.sampled_from(scenarios)

    def value(name: str) -> st.SearchStrategy:
        return perturbation_values(vocab[name], *ranges[name])

    @st.composite
    def draw_case(draw: Any) -> Case:
        sid = draw(ids)
        aircraft = None
        n_flying = fam.n_aircraft
        if kind.aircraft_key is not None:
            aircraft = tuple(sorted(draw(st.lists(st.integers(0, pool - 1),
                                                  min_size=kind.min_flying, max_size=pool,
                                                  unique=True))))
            n_flying = len(aircraft) + (1 if kind.fixed_intruder else 0)
        values: dict[str, Any] = {}
        for name, spec in vocab.items():
            if name not in ranges:
                continue
            if spec.per_aircraft:
                k = len(aircraft or ()) if spec.per_regular else n_flying
                values[name] = tuple(float(draw(value(name))) for _ in range(k))
            else:
                values[name] = float(draw(value(name)))
        noisy = values.get("position_noise_m", 0) > 0 or values.get("velocity_noise_mps", 0) > 0
        seed = draw(st.integers(0, 2**32 - 1)) if noisy else 0
        return Case(kind.name, setup.set_name, sid, aircraft, values, seed)

    return draw_case()
