"""Falsification of the cell methods flown continuously (``strategic_u``, ``collab_u``,
``collab_rec``): perturbed flights of their schedules, their margins, and the threshold search.

A *cell case* is a scenario of a cell set and the perturbations of :data:`CELL_PERTURBATIONS`
applied to its flight (:func:`aamverify.sim_cells.fly_schedules`): the method's schedule is
computed as the campaign computes it (the proved Strategic plan; the Collaborative play at the
paper's timing), then the aircraft fly it late, fast or slow, from a wrong initial heading, in
a wind or with another decision period. ``collab_rec`` adds the intruder's appearance time
(:data:`COLLAB_REC_PERTURBATIONS`), which changes the play: the kernel negotiates from it. Zero
is the paper's scenario, flown bit for bit as the campaign flies it. Margins are
those of :mod:`aamverify.fuzz` (negative exactly when violated), plus ``cell``: the contract
tolerance minus the largest distance outside a cell held by plan.

:func:`threshold` finds the smallest size of one perturbation at which a property fails: a
Hypothesis search (targeting the margin) for a violating case within a bound, then a bisection
on the size of that case's perturbation (scaled toward zero) to the crossing, confirmed by
flying just below and just above it; the bound is then lowered to the crossing and the search
repeated, until a search finds no violation below the smallest crossing.
"""

from __future__ import annotations

import contextlib
import functools
import math
from collections.abc import Callable
from dataclasses import asdict, dataclass, field, replace

import numpy as np

from aamverify.errors import InputError
from aamverify.fuzz import (
    PERTURBATIONS,
    Outcome,
    PerturbationSpec,
    perturbation_values,
    values_from_json,
)
from aamverify.fuzz_rec import REC_PERTURBATIONS
from aamverify.model import Model
from aamverify.sim import Perturbation

__all__ = [
    "CELL_PERTURBATIONS",
    "CELL_PROPERTIES",
    "CELL_SETS",
    "COLLAB_REC_PERTURBATIONS",
    "CellCase",
    "Threshold",
    "cell_case_strategy",
    "cell_perturbations",
    "evaluate_cell",
    "fly_cell_case",
    "perturbation_of",
    "scaled",
    "size_of",
    "sized_perturbations",
    "threshold",
]

CELL_SETS = ("strategic_u", "collab_u", "collab_rec")
CELL_PROPERTIES = ("hmd", "nmac", "timeout", "excursion", "cell")

CELL_PERTURBATIONS: dict[str, PerturbationSpec] = {s.name: s for s in (
    PerturbationSpec("delay_s", "s", 0.0, 120.0, 0.0, True,
                     "departure delay: the aircraft flies its whole schedule this much later"),
    PerturbationSpec("speed_error_mps", "m/s", -4.44, 4.44, 0.0, True,
                     "airspeed error (±10 % of 44.4 m/s): ahead of or behind its schedule"),
    PerturbationSpec("heading_error_deg", "deg", -15.0, 15.0, 0.0, True,
                     "initial heading error, clockwise"),
    PerturbationSpec("wind_speed_mps", "m/s", 0.0, 15.0, 0.0, False, "constant wind speed"),
    PerturbationSpec("wind_from_deg", "deg", 0.0, 360.0, 0.0, False,
                     "direction the wind blows from, clockwise from North"),
    replace(PERTURBATIONS["decision_period_s"],
            doc="decision period Δt of the tracker (capture radius v·Δt follows); the "
                "schedule is the method's, unchanged"),
)}
#: ``collab_rec``'s vocabulary: the cell perturbations and the intruder's appearance time
#: (:data:`aamverify.fuzz_rec.REC_PERTURBATIONS`' range, the paper's 30 s as zero), which
#: changes the play itself: the kernel negotiates the intruder's cells from that time on.
COLLAB_REC_PERTURBATIONS: dict[str, PerturbationSpec] = {
    "appear_time_s": replace(
        REC_PERTURBATIONS["appear_time_s"],
        doc="the intruder's appearance time (its retries every 40 s after it, as the protocol "
            "file says): the play negotiates its cells from then on; an attempt exactly on a "
            "cell boundary (t = 0 …) is played with the regulars' moves, any other between "
            "them"),
    **CELL_PERTURBATIONS}


def cell_perturbations(set_name: str) -> dict[str, PerturbationSpec]:
    """The perturbation vocabulary of a cell set (``collab_rec`` adds the appearance time)."""
    return COLLAB_REC_PERTURBATIONS if set_name == "collab_rec" else CELL_PERTURBATIONS

#: The perturbations :func:`threshold` sizes, by their distance from the zero point (the
#: wind's direction goes with its speed; the appearance time is ``collab_rec``'s only).
SIZED = ("delay_s", "speed_error_mps", "heading_error_deg", "wind_speed_mps",
         "decision_period_s", "appear_time_s")


def sized_perturbations(set_name: str) -> tuple[str, ...]:
    """The perturbations :func:`threshold` sizes on ``set_name`` (those of its vocabulary)."""
    vocab = cell_perturbations(set_name)
    return tuple(s for s in SIZED if s in vocab)


@dataclass(frozen=True)
class CellCase:
    """One perturbed cell scenario (JSON-able): per-aircraft values are tuples over all the
    scenario's aircraft."""

    set_name: str
    scenario: int
    values: dict = field(default_factory=dict)

    def value(self, name: str, n: int):
        spec = cell_perturbations(self.set_name)[name]
        v = self.values.get(name)
        if v is None:
            return (spec.zero,) * n if spec.per_aircraft else spec.zero
        return v

    def to_json(self) -> dict:
        d = asdict(self)
        d["values"] = {k: list(v) if isinstance(v, tuple) else v for k, v in self.values.items()}
        return d

    @staticmethod
    def from_json(d: dict) -> CellCase:
        """A case from its JSON object; one InputError naming the field otherwise."""
        values = values_from_json(d.get("values", {}),
                                  cell_perturbations(str(d.get("set_name"))), "cell case")
        try:
            scenario = int(d["scenario"])
        except (TypeError, ValueError, OverflowError):
            raise InputError(f"cell case scenario {d.get('scenario')!r}: allowed a scenario "
                             "id (an integer)") from None
        return CellCase(str(d["set_name"]), scenario, values)


def perturbation_of(case: CellCase, n: int) -> Perturbation:
    """The simulator's :class:`Perturbation` of a cell case (degrees to radians, the wind from
    its speed and direction); all zero gives ``Perturbation()`` itself."""
    ws = float(case.value("wind_speed_mps", n))
    wf = math.radians(float(case.value("wind_from_deg", n)))
    wind = (-ws * math.sin(wf), -ws * math.cos(wf)) if ws > 0 else (0.0, 0.0)
    return Perturbation(
        delay_s=tuple(float(v) for v in case.value("delay_s", n)),
        speed_error_mps=tuple(float(v) for v in case.value("speed_error_mps", n)),
        heading_error_rad=tuple(math.radians(float(v))
                                for v in case.value("heading_error_deg", n)),
        wind_mps=wind)


@functools.lru_cache(maxsize=16)
def _setup(model: Model, set_name: str, decision_period_s: float | None = None):
    from aamverify.campaign import campaign_setup

    if set_name not in CELL_SETS:
        raise InputError(f"set {set_name!r}: allowed the cell sets {', '.join(CELL_SETS)}")
    setup = campaign_setup(model, set_name)
    if decision_period_s is not None and decision_period_s != setup.flight.decision_period_s:
        fp = replace(setup.flight, decision_period_s=decision_period_s,
                     capture_radius_m=setup.flight.speed_mps * decision_period_s)
        setup = replace(setup, flight=fp)
    return setup


@functools.lru_cache(maxsize=4096)
def _schedules(model: Model, set_name: str, scenario: int, appear_s: float | None = None):
    from aamverify.campaign import cell_schedules
    from aamverify.cell_guidance import collaborative_play

    setup = _setup(model, set_name)
    setup.family.check_id(scenario)
    if appear_s is None:
        return cell_schedules(setup, scenario)
    assert setup.protocol is not None
    p = collaborative_play(setup.protocol, setup.family, scenario, appear_s)
    return setup.family.unrank(scenario), p.status, p.schedules


def fly_cell_case(model: Model, case: CellCase):
    """``(setup, status, flight, metrics, contract excess per aircraft)`` of a cell case."""
    from aamverify.sim_cells import contract_excess, fly_schedules, measure_flight

    unknown = sorted(set(case.values) - set(cell_perturbations(case.set_name)))
    if unknown:
        raise InputError(f"cell case of {case.set_name}: perturbation {unknown[0]!r}: allowed "
                         f"{', '.join(cell_perturbations(case.set_name))}")
    dt = case.values.get("decision_period_s")
    appear = case.values.get("appear_time_s")
    timeout = _setup(model, case.set_name).flight.timeout_s
    if dt is not None and not 0 < float(dt) <= timeout:
        raise InputError(f"cell case decision_period_s {dt!r}: allowed 0 < Δt <= the timeout "
                         f"({timeout:g} s)")
    if appear is not None and not 0 <= float(appear) < timeout:
        raise InputError(f"cell case appear_time_s {appear!r}: allowed 0 <= appearance < the "
                         f"timeout ({timeout:g} s)")
    setup = _setup(model, case.set_name, None if dt is None else float(dt))
    _, status, schedules = _schedules(model, case.set_name, case.scenario,
                                      None if appear is None else float(appear))
    n = len(schedules)
    _check_values(case, n, setup.flight)
    flight = fly_schedules(setup.family.lattice, schedules, setup.flight,
                           perturbation_of(case, n))
    m = measure_flight(flight, setup.metrics)
    excess = contract_excess(setup.family.lattice, flight, setup.metrics.substeps)
    return setup, status, flight, m, excess


def _check_values(case: CellCase, n: int, fp) -> None:
    """One InputError for values the flight cannot take: a per-aircraft value not one per
    aircraft, a delay outside [0, timeout), a speed error leaving no speed."""
    for name, spec in cell_perturbations(case.set_name).items():
        v = case.value(name, n)
        if spec.per_aircraft and len(v) != n:
            raise InputError(f"cell case {name}: {len(v)} values: allowed one per aircraft "
                             f"({n})")
    if not all(0 <= d < fp.timeout_s for d in case.value("delay_s", n)):
        raise InputError(f"cell case delay_s {case.value('delay_s', n)}: allowed 0 <= delay < "
                         f"the timeout ({fp.timeout_s:g} s)")
    if not all(fp.speed_mps + e > 0 for e in case.value("speed_error_mps", n)):
        raise InputError(f"cell case speed_error_mps {case.value('speed_error_mps', n)}: "
                         f"allowed > -{fp.speed_mps:g} m/s (a positive airspeed)")


def evaluate_cell(model: Model, case: CellCase) -> Outcome:
    """Fly and measure a cell case; every property's margin (negative = violated)."""
    from aamverify.campaign import CONTRACT_TOLERANCE_M

    setup, _, flight, m, excess = fly_cell_case(model, case)
    traj = flight.trajectory
    mp = setup.metrics
    present = np.array([s.appears for s in flight.schedules])
    if (traj.arrived | ~present).all():
        t_margin = setup.flight.timeout_s - float(traj.end_time_s[present].max())
    else:
        last = traj.state[traj.end_step, np.arange(traj.n_aircraft), :2]
        togo = np.hypot(*(last - traj.destinations).T) / traj.speed
        t_margin = -float(togo[~traj.arrived & present].max())
    hmd = m.hmd_m if math.isfinite(m.hmd_m) else 1e9
    margins = {"hmd": hmd - mp.hmd_violation_m, "nmac": hmd - mp.nmac_m, "timeout": t_margin,
               "excursion": mp.excursion_radius_m - m.max_radius_m,
               "cell": CONTRACT_TOLERANCE_M - float(excess.max())}
    return Outcome(margins, m.hmd_m, m.hmd_time_s, m.timeout, m.excursion, m.max_radius_m,
                   int(m.arrived.sum()))


def n_aircraft(model: Model, set_name: str) -> int:
    return int(_setup(model, set_name).family.n_aircraft)


def cell_case_strategy(set_name: str, n_scenarios: int, n: int,
                       ranges: dict[str, tuple[float, float]],
                       scenarios: tuple[int, ...] | None = None):
    """Cell cases of a set: a scenario id (shrinks toward 0, or the first of ``scenarios``),
    then every perturbation within ``ranges`` as an offset from its zero point (shrinks toward
    the paper's value)."""
    from hypothesis import strategies as st

    ids = st.integers(0, n_scenarios - 1) if not scenarios else st.sampled_from(scenarios)

    vocab = cell_perturbations(set_name)

    def value(name: str):
        spec = vocab[name]
        return perturbation_values(spec, *ranges.get(name, (spec.zero, spec.zero)))

    @st.composite
    def draw_case(draw) -> CellCase:
        sid = draw(ids)
        values: dict = {}
        for name, spec in vocab.items():
            if name not in ranges:
                continue
            values[name] = (tuple(draw(value(name)) for _ in range(n)) if spec.per_aircraft
                            else draw(value(name)))
        return CellCase(set_name, sid, values)

    return draw_case()


# --- the threshold search --------------------------------------------------------------------


def size_of(case: CellCase, name: str) -> float:
    """The size of one perturbation of a case: its largest distance from the zero point over
    the aircraft (the wind: its speed; the decision period: |Δt − 1 s|)."""
    zero = cell_perturbations(case.set_name)[name].zero
    v = case.values.get(name, zero)
    return (float(max(abs(x - zero) for x in v)) if isinstance(v, tuple)
            else abs(float(v) - zero))


def scaled(case: CellCase, name: str, factor: float) -> CellCase:
    """The case with perturbation ``name`` scaled by ``factor`` about its zero point (the
    others unchanged): 0 is the paper's value, 1 the case itself."""
    zero = cell_perturbations(case.set_name)[name].zero
    v = case.values.get(name, zero)
    new = (tuple(zero + (x - zero) * factor for x in v) if isinstance(v, tuple)
           else zero + (float(v) - zero) * factor)
    return CellCase(case.set_name, case.scenario, {**case.values, name: new})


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
    case: CellCase | None = None  # the violating case, scaled to just above the crossing
    margin_at: float | None = None
    examples: int = 0
    searches: int = 0
    history: list[tuple[float, float, int]] = field(default_factory=list)  # (bound, size, id)

    def to_json(self) -> dict:
        d = asdict(self)
        d["case"] = None if self.case is None else self.case.to_json()
        return d


def _search_body(model: Model, prop: str, res: Threshold, found: dict
                 ) -> Callable[[CellCase], None]:
    """The test body of one search: fly, count, target −margin, record and fail a violation."""
    from hypothesis import target

    def body(case: CellCase) -> None:
        out = evaluate_cell(model, case)
        res.examples += 1
        target(-out.margins[prop], label=f"{prop} margin")
        if out.margins[prop] < 0:
            found["case"] = case
            raise AssertionError("violated")

    return body


def _bisect(model: Model, case: CellCase, name: str, prop: str, tol: float
            ) -> tuple[float, float, CellCase, float]:
    """Bisect the scale of ``name`` in a violating case down to the crossing: ``(size just
    below, size just above, case just above, its margin)``; the unscaled case violates, the
    unperturbed one (scale 0) must hold."""
    size = size_of(case, name)
    if evaluate_cell(model, scaled(case, name, 0.0)).margins[prop] < 0:
        raise ValueError("the unperturbed scenario already violates the property")
    lo, hi = 0.0, 1.0
    while (hi - lo) * size > tol:
        mid = 0.5 * (lo + hi)
        if evaluate_cell(model, scaled(case, name, mid)).margins[prop] < 0:
            hi = mid
        else:
            lo = mid
    above = scaled(case, name, hi)
    return lo * size, hi * size, above, evaluate_cell(model, above).margins[prop]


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
    from hypothesis import HealthCheck, given, settings
    from hypothesis import seed as hseed

    sized = sized_perturbations(set_name)
    if name not in sized:
        raise InputError(f"perturbation {name!r} of {set_name}: allowed {', '.join(sized)}")
    if prop not in CELL_PROPERTIES:
        raise InputError(f"property {prop!r}: allowed {', '.join(CELL_PROPERTIES)}")
    spec = cell_perturbations(set_name)[name]
    bound = (max(spec.zero - spec.lo, spec.hi - spec.zero) if bound is None
             else float(bound))
    tol = bound * 1e-3 if tol is None else tol
    setup = _setup(model, set_name)
    n = setup.family.n_aircraft
    res = Threshold(set_name, name, prop, bound)
    current = bound
    for k in range(max_searches):
        found: dict = {}
        body = _search_body(model, prop, res, found)
        test = given(cell_case_strategy(set_name, setup.family.count, n,
                                        _ranges_for(spec, current)))(body)
        test = hseed(seed * 1_000_003 + k)(test)
        test = settings(max_examples=examples, database=None, deadline=None,
                        suppress_health_check=list(HealthCheck), report_multiple_bugs=False,
                        print_blob=False, derandomize=False)(test)
        res.searches += 1
        with contextlib.suppress(AssertionError):  # a violation: found["case"]
            test()
        if "case" not in found:
            break
        below, above, case, margin = _bisect(model, found["case"], name, prop, tol)
        res.history.append((current, above, case.scenario))
        if res.size is None or above < res.size:
            res.size, res.below, res.case, res.margin_at = above, below, case, margin
        if progress is not None:
            progress(res)
        if above >= current - tol:  # no progress: the bound is the crossing
            break
        current = above - tol
    return res
