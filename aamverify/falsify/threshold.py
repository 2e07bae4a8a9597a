"""How large a perturbation a set survives: the smallest size of one perturbation (its distance
from the zero point, the others at theirs) at which a property fails on some scenario.

A Hypothesis search (targeting the margin) finds a violating case within a bound; the size of
that case's perturbation is then bisected (the case scaled toward zero) to the crossing,
confirmed by flying just below and just above it; the bound is lowered to the crossing and the
search repeated, until a search finds no violation below the smallest crossing. It runs over
any set whose vocabulary has the perturbation (the cell sets' crossings are the ones the
reports quote).
"""

from __future__ import annotations

import contextlib
from collections.abc import Callable
from dataclasses import asdict, dataclass, field, replace

from hypothesis import HealthCheck, given, settings, target
from hypothesis import seed as hseed

from aamverify.errors import InputError
from aamverify.falsify.margins import evaluate
from aamverify.falsify.strategies import case_strategy
from aamverify.flight.kinds import Case, FlightSetup, setup_of
from aamverify.flight.perturbations import PerturbationSpec, Vocabulary
from aamverify.model import Model

__all__ = ["SIZED", "Threshold", "scaled", "size_of", "sized_perturbations", "threshold"]

#: The perturbations :func:`threshold` sizes, by their distance from the zero point (the
#: wind's direction goes with its speed).
SIZED = ("delay_s", "speed_error_mps", "heading_error_deg", "wind_speed_mps",
         "decision_period_s", "appear_time_s")


def sized_perturbations(setup: FlightSetup) -> tuple[str, ...]:
    """The perturbations :func:`threshold` sizes on a set (those of its vocabulary)."""
    return tuple(s for s in SIZED if s in setup.vocabulary)


def size_of(case: Case, name: str, vocabulary: Vocabulary) -> float:
    """The size of one perturbation of a case: its largest distance from the zero point over
    the aircraft (the wind: its speed; the decision period: |Δt − 1 s|)."""
    zero = vocabulary[name].zero
    v = case.values.get(name, zero)
    return (float(max(abs(x - zero) for x in v)) if isinstance(v, tuple)
            else abs(float(v) - zero))


def scaled(case: Case, name: str, factor: float, vocabulary: Vocabulary) -> Case:
    """The case with perturbation ``name`` scaled by ``factor`` about its zero point (the
    others unchanged): 0 is the paper's value, 1 the case itself."""
    zero = vocabulary[name].zero
    v = case.values.get(name, zero)
    new = (tuple(zero + (x - zero) * factor for x in v) if isinstance(v, tuple)
           else zero + (float(v) - zero) * factor)
    return replace(case, values={**case.values, name: new})


def _ranges_for(spec: PerturbationSpec, bound: float) -> dict[str, tuple[float, float]]:
    """The search ranges of one sized perturbation: within ``bound`` of its zero point, inside
    its documented range."""
    rng = {spec.name: (max(spec.lo, spec.zero - bound), min(spec.hi, spec.zero + bound))}
    if spec.name == "wind_speed_mps":
        rng["wind_from_deg"] = (0.0, 360.0)
    return rng


@dataclass
class Threshold:
    """The result of :func:`threshold`: the smallest crossing found (``None``: no violation
    within the range), the case at it, and what was searched."""

    set_name: str
    name: str
    prop: str
    bound: float
    size: float | None = None  # the smallest size at which the property fails
    below: float | None = None  # the largest size confirmed to hold, just below it
    case: Case | None = None  # the violating case, scaled to just above the crossing
    margin_at: float | None = None
    examples: int = 0
    searches: int = 0
    history: list[tuple[float, float, int]] = field(default_factory=list)  # (bound, size, id)

    def to_json(self) -> dict:
        d = asdict(self)
        d["case"] = None if self.case is None else self.case.to_json()
        return d


def _search_body(model: Model, prop: str, res: Threshold, found: dict
                 ) -> Callable[[Case], None]:
    """The test body of one search: fly, count, target −margin, record and fail a violation."""
    def body(case: Case) -> None:
        out = evaluate(model, case)
        res.examples += 1
        target(-out.margins[prop], label=f"{prop} margin")
        if out.margins[prop] < 0:
            found["case"] = case
            raise AssertionError("violated")

    return body


def _bisect(model: Model, case: Case, name: str, prop: str, tol: float, vocab: Vocabulary
            ) -> tuple[float, float, Case, float]:
    """Bisect the scale of ``name`` in a violating case down to the crossing: ``(size just
    below, size just above, case just above, its margin)``; the unscaled case violates, the
    unperturbed one (scale 0) must hold."""
    size = size_of(case, name, vocab)
    if evaluate(model, scaled(case, name, 0.0, vocab)).margins[prop] < 0:
        raise ValueError("the unperturbed scenario already violates the property")
    lo, hi = 0.0, 1.0
    while (hi - lo) * size > tol:
        mid = 0.5 * (lo + hi)
        if evaluate(model, scaled(case, name, mid, vocab)).margins[prop] < 0:
            hi = mid
        else:
            lo = mid
    above = scaled(case, name, hi, vocab)
    return lo * size, hi * size, above, evaluate(model, above).margins[prop]


def threshold(model: Model, set_name: str, name: str, prop: str = "hmd", *,
              bound: float | None = None, examples: int = 300, seed: int = 0,
              tol: float | None = None, max_searches: int = 8,
              progress: Callable[[Threshold], object] | None = None) -> Threshold:
    """The smallest size of perturbation ``name`` (its distance from the zero point, the others
    at theirs) at which ``prop`` fails on some scenario of ``set_name``, within ``bound`` of
    the zero point (default: the whole documented range).

    Each search is ``examples`` Hypothesis examples (seeded; ``target`` on −margin so it
    climbs; its violation shrunk toward smaller perturbations); the violating case is then
    bisected to ``tol`` (default 0.1 % of the bound). The next search is bounded by the crossing
    found; the result is the smallest crossing, and the last search (``examples`` examples)
    found nothing below it."""
    setup = setup_of(model, set_name)
    sized = sized_perturbations(setup)
    if name not in sized:
        raise InputError(f"perturbation {name!r} of {set_name}: allowed {', '.join(sized)}")
    props = setup.flight_kind.properties
    if prop not in props:
        raise InputError(f"property {prop!r}: allowed {', '.join(props)}")
    vocab = setup.vocabulary
    spec = vocab[name]
    bound = (max(spec.zero - spec.lo, spec.hi - spec.zero) if bound is None
             else float(bound))
    tol = bound * 1e-3 if tol is None else tol
    res = Threshold(set_name, name, prop, bound)
    current = bound
    for k in range(max_searches):
        found: dict = {}
        body = _search_body(model, prop, res, found)
        test = given(case_strategy(setup, _ranges_for(spec, current)))(body)
        test = hseed(seed * 1_000_003 + k)(test)
        test = settings(max_examples=examples, database=None, deadline=None,
                        suppress_health_check=list(HealthCheck), report_multiple_bugs=False,
                        print_blob=False, derandomize=False)(test)
        res.searches += 1
        with contextlib.suppress(AssertionError):  # a violation: found["case"]
            test()
        if "case" not in found:
            break
        below, above, case, margin = _bisect(model, found["case"], name, prop, tol, vocab)
        res.history.append((current, above, case.scenario))
        if res.size is None or above < res.size:
            res.size, res.below, res.case, res.margin_at = above, below, case, margin
        if progress is not None:
            progress(res)
        if above >= current - tol:  # no progress: the bound is the crossing
            break
        current = above - tol
    return res
