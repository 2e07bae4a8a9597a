"""Falsification: Hypothesis searches perturbed DAA scenarios for property violations.

A *case* is a scenario of a ``daa_u*`` set, the aircraft of it that fly (at least two; the
shrinker drops the others it can), and the perturbations of :data:`PERTURBATIONS`, each within
a documented range whose zero point is the paper's own scenario. :func:`evaluate` flies a case
(:func:`aamverify.sim.simulate` with a :class:`aamverify.sim.Perturbation`) and measures it;
each property has a *margin* that is negative exactly when it is violated:

- ``hmd``: exact HMD − 0.66 nmi (m);
- ``nmac``: exact HMD − 500 ft (m);
- ``timeout``: when every aircraft arrived, the timeout minus the last arrival (s); else minus
  the time the farthest aircraft still needed (its distance to go / its airspeed);
- ``excursion``: excursion radius − the largest distance from the centre (m).

:func:`search` runs Hypothesis in *rounds* (a fixed number of examples each, its own seed
derived from the search seed), which gives a wall-time budget; each round calls
``hypothesis.target`` with −margin so that, once half its examples have run, Hypothesis
hill-climbs toward violations, and its database carries the best examples (the Pareto front)
into the next round. A violation is shrunk by Hypothesis (fewest aircraft, smallest
perturbations, lowest scenario id); the search reports both the shrunk case and the worst
margin seen. Workers run rounds in parallel, each with a database of its own; the databases
are merged at the end (:func:`merge_databases`).

The search runs over any set of the model (:func:`fuzz_set`): the ``daa_u*`` cases here, the
recovery cases of :mod:`aamverify.fuzz_rec` (``daa_rec*``: the intruder's appearance time and
the decision period) and the cell cases of :mod:`aamverify.fuzz_cells` (``strategic_u``,
``collab_u``, ``collab_rec``: the schedules flown late, fast or slow, in a wind); each kind has
its own perturbation vocabulary and properties.
"""

from __future__ import annotations

import functools
import json
import math
import operator
import os
import shutil
import time
from collections.abc import Callable, Generator, Iterator, Mapping
from contextlib import closing
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from aamverify.errors import InputError
from aamverify.metrics import MetricParams, ScenarioMetrics, measure
from aamverify.model import Model
from aamverify.sim import Perturbation, Trajectory, simulate

if TYPE_CHECKING:
    from aamverify.campaign import CampaignSetup

__all__ = [
    "Case",
    "FuzzSet",
    "Outcome",
    "PERTURBATIONS",
    "PROPERTIES",
    "PerturbationSpec",
    "SearchResult",
    "case_strategy",
    "daa_margins",
    "evaluate",
    "evaluate_case",
    "fuzz_set",
    "merge_databases",
    "outcome_of",
    "parse_budget",
    "parse_ranges",
    "perturbation_values",
    "search",
    "values_from_json",
    "wind_vector",
    "write_counterexample",
]

PROPERTIES = ("hmd", "nmac", "timeout", "excursion")


@dataclass(frozen=True)
class PerturbationSpec:
    """One perturbation: its documented range, the paper's value, whether it is per aircraft."""

    name: str
    unit: str
    lo: float
    hi: float
    zero: float
    per_aircraft: bool
    doc: str


PERTURBATIONS: dict[str, PerturbationSpec] = {s.name: s for s in (
    PerturbationSpec("delay_s", "s", 0.0, 120.0, 0.0, True,
                     "departure delay (rounded up to a decision instant)"),
    PerturbationSpec("speed_error_mps", "m/s", -4.44, 4.44, 0.0, True,
                     "airspeed error (±10 % of 44.4 m/s)"),
    PerturbationSpec("heading_error_deg", "deg", -15.0, 15.0, 0.0, True,
                     "initial heading error, clockwise"),
    PerturbationSpec("position_noise_m", "m", 0.0, 200.0, 0.0, False,
                     "standard deviation per axis of the position error the DAA sees"),
    PerturbationSpec("velocity_noise_mps", "m/s", 0.0, 5.0, 0.0, False,
                     "standard deviation per axis of the velocity error the DAA sees"),
    PerturbationSpec("wind_speed_mps", "m/s", 0.0, 15.0, 0.0, False, "constant wind speed"),
    PerturbationSpec("wind_from_deg", "deg", 0.0, 360.0, 0.0, False,
                     "direction the wind blows from, clockwise from North"),
    PerturbationSpec("decision_period_s", "s", 0.5, 2.0, 1.0, False,
                     "decision period Δt (capture radius v·Δt follows)"),
)}


def parse_ranges(items: list[str] | None,
                 vocabulary: Mapping[str, PerturbationSpec] | None = None,
                 where: str = "") -> dict[str, tuple[float, float]]:
    """``NAME=LO:HI`` overrides over the documented ranges (the default for every name) of a
    perturbation ``vocabulary`` (default: the ``daa_u`` sets', :data:`PERTURBATIONS`);
    ``where`` names the set in the error of an unknown name."""
    vocab = PERTURBATIONS if vocabulary is None else vocabulary
    ranges = {n: (s.lo, s.hi) for n, s in vocab.items()}
    for item in items or ():
        name, sep, rng = item.partition("=")
        if name not in vocab:
            raise InputError(f"--perturb {item!r}: unknown perturbation {name!r}"
                             f"{' for ' + where if where else ''}: allowed {', '.join(vocab)}")
        spec = vocab[name]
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


def parse_budget(text: str) -> float:
    """``90s``, ``10m``, ``1h`` or plain seconds → seconds (> 0)."""
    units = {"s": 1.0, "m": 60.0, "h": 3600.0}
    t = text.strip().lower()
    mult = units.get(t[-1:])
    num = t[:-1] if mult is not None else t
    try:
        value = float(num) * (mult or 1.0)
    except ValueError:
        value = math.nan
    if not (value > 0 and math.isfinite(value)):
        raise InputError(f"--budget {text!r}: allowed a positive duration such as 90s, 10m, 1h")
    return value


# --- cases and their evaluation ----------------------------------------------------------------


@dataclass(frozen=True)
class Case:
    """One perturbed scenario: which aircraft fly and the perturbation values (JSON-able)."""

    set_name: str
    scenario: int
    aircraft: tuple[int, ...]
    values: dict = field(default_factory=dict)  # name -> float, or tuple per flying aircraft
    noise_seed: int = 0

    def to_json(self) -> dict:
        d = asdict(self)
        d["aircraft"] = list(self.aircraft)
        d["values"] = {k: list(v) if isinstance(v, tuple) else v for k, v in self.values.items()}
        return d

    @staticmethod
    def from_json(d: dict) -> Case:
        """A case from its JSON object; one InputError naming the field otherwise."""
        values = values_from_json(d["values"], PERTURBATIONS, "fuzz case")
        try:
            scenario, seed = int(d["scenario"]), int(d.get("noise_seed", 0))
            aircraft = tuple(int(i) for i in d["aircraft"])
        except (TypeError, ValueError, OverflowError):
            raise InputError("fuzz case: scenario, aircraft and noise_seed must be integers "
                             "(an id, a list of aircraft indices, a seed)") from None
        if not 0 <= seed < 2**32:
            raise InputError(f"fuzz case noise_seed {seed}: allowed 0 … 2**32 − 1")
        return Case(d["set_name"], scenario, aircraft, values, seed)

    def value(self, name: str):
        spec = PERTURBATIONS[name]
        v = self.values.get(name)
        if v is None:
            return (spec.zero,) * len(self.aircraft) if spec.per_aircraft else spec.zero
        return v


@dataclass(frozen=True)
class Outcome:
    """A case flown and measured: the margins of every property (negative = violated)."""

    margins: dict[str, float]
    hmd_m: float
    hmd_time_s: float
    timeout: bool
    excursion: bool
    max_radius_m: float
    n_arrived: int
    #: per property (``hmd``, ``nmac``), the pairs that were already within its threshold at
    #: the first instant both were present (a recovery set's intruder appearing on a regular):
    #: ``(aircraft, other, separation then m, closest while not yet separated m)``; their
    #: separation counts from their first separation beyond the threshold (docs/sim.md)
    appeared_in_conflict: dict[str, tuple[tuple[int, int, float, float], ...]] = field(
        default_factory=dict)

    def violated(self, prop: str) -> bool:
        return self.margins[prop] < 0.0


def wind_vector(speed_mps: float, from_deg: float) -> tuple[float, float]:
    """The wind (m/s East, North) of a speed blowing from a direction (clockwise from
    North); ``(0, 0)`` for no speed."""
    ws, wf = float(speed_mps), math.radians(float(from_deg))
    return (-ws * math.sin(wf), -ws * math.cos(wf)) if ws > 0 else (0.0, 0.0)


def values_from_json(raw: object, vocabulary: Mapping[str, PerturbationSpec],
                     what: str) -> dict[str, Any]:
    """A case's ``values`` read from JSON: a finite number for each perturbation of
    ``vocabulary``, a list of them for a per-aircraft one (a tuple here); one InputError
    naming the field and what is allowed otherwise."""
    if not isinstance(raw, dict):
        raise InputError(f"{what} values {raw!r}: allowed an object of perturbations "
                         f"({', '.join(vocabulary)})")
    out: dict[str, Any] = {}
    for name, v in raw.items():
        spec = vocabulary.get(str(name))
        if spec is None:
            raise InputError(f"{what}: unknown perturbation {name!r}: allowed "
                             f"{', '.join(vocabulary)}")
        shape = "a list of numbers, one per aircraft" if spec.per_aircraft else "a number"
        try:
            if spec.per_aircraft:
                if not isinstance(v, (list, tuple)):
                    raise TypeError
                value: Any = tuple(float(x) for x in v)
                ok = all(math.isfinite(x) for x in value)
            else:
                if isinstance(v, (list, tuple, dict, str)):
                    raise TypeError
                value = float(v)
                ok = math.isfinite(value)
        except (TypeError, ValueError, OverflowError):
            ok = False
        if not ok:
            raise InputError(f"{what} value {name}={v!r}: allowed {shape} (finite, "
                             f"{spec.unit}; documented range {spec.lo:g} … {spec.hi:g})")
        out[str(name)] = value
    return out


def perturbation_of(case: Case) -> Perturbation:
    """The simulator's :class:`Perturbation` of a case (degrees to radians, wind from
    speed and direction)."""
    wind = wind_vector(case.value("wind_speed_mps"), case.value("wind_from_deg"))
    n = len(case.aircraft)
    return Perturbation(
        delay_s=tuple(float(v) for v in case.value("delay_s")),
        speed_error_mps=tuple(float(v) for v in case.value("speed_error_mps")),
        heading_error_rad=tuple(math.radians(float(v)) for v in case.value("heading_error_deg")),
        position_noise_m=(float(case.value("position_noise_m")),) * n,
        velocity_noise_mps=(float(case.value("velocity_noise_mps")),) * n,
        wind_mps=wind, noise_seed=case.noise_seed)


@functools.lru_cache(maxsize=16)
def _setup(model: Model, set_name: str, decision_period_s: float,
           mutant: str | None) -> CampaignSetup:
    from aamverify.campaign import daa_setup

    setup = daa_setup(model, set_name)
    if decision_period_s != setup.flight.decision_period_s:
        fp = replace(setup.flight, decision_period_s=decision_period_s,
                     capture_radius_m=setup.flight.speed_mps * decision_period_s)
        setup = replace(setup, flight=fp)
    if mutant == "no-resolutions":
        from aamverify.daa.params import P_DTHR

        assert setup.daa_params is not None  # a DAA set's setup has them
        p = setup.daa_params.copy()
        p[P_DTHR] = 1e-3  # a well-clear of 1 mm: never an alert, so never a resolution
        setup = replace(setup, daa_params=p)
    elif mutant is not None:
        raise InputError(f"mutant {mutant!r}: allowed no-resolutions")
    return setup


def fly_case(model: Model, case: Case, mutant: str | None = None
             ) -> tuple[CampaignSetup, Trajectory, ScenarioMetrics]:
    """``(setup, trajectory, metrics)`` of a case."""
    setup = _setup(model, case.set_name, float(case.value("decision_period_s")), mutant)
    scenario = setup.family.unrank(case.scenario)
    c = setup.family.lattice.centroids
    o = c[[scenario.origins[i] for i in case.aircraft]]
    d = c[[scenario.destinations[i] for i in case.aircraft]]
    try:
        traj = simulate(o, d, setup.flight, setup.guidance, setup.daa_params,
                        perturbation_of(case))
    except ValueError as exc:  # the perturbation's own checks (lengths, ranges)
        raise InputError(f"fuzz case: {exc}: allowed one value per flying aircraft, delays in "
                         "[0, timeout), a positive airspeed") from None
    return setup, traj, measure(traj, setup.metrics)


def daa_margins(traj: Trajectory, m: ScenarioMetrics, timeout_s: float,
                mp: MetricParams) -> dict[str, float]:
    """The margins of ``hmd``, ``nmac``, ``timeout`` and ``excursion`` of a flight (negative
    exactly when violated; module docstring)."""
    if traj.arrived.all():
        t_margin = timeout_s - float(traj.end_time_s.max())
    else:
        last = traj.state[traj.end_step, np.arange(traj.n_aircraft), :2]
        togo = np.hypot(*(last - traj.destinations).T) / traj.speed
        t_margin = -float(togo[~traj.arrived].max())
    hmd = m.hmd_m if math.isfinite(m.hmd_m) else 1e9
    return {"hmd": hmd - mp.hmd_violation_m, "nmac": hmd - mp.nmac_m, "timeout": t_margin,
            "excursion": mp.excursion_radius_m - m.max_radius_m}


def evaluate(model: Model, case: Case, mutant: str | None = None) -> Outcome:
    """Fly and measure a case; every property's margin."""
    setup, traj, m = fly_case(model, case, mutant)
    return outcome_of(setup, traj, m)


def outcome_of(setup, traj, m) -> Outcome:
    """The outcome of one DAA flight (uniform or recovery set): every property's margin."""
    margins = daa_margins(traj, m, setup.flight.timeout_s, setup.metrics)
    return Outcome(margins, m.hmd_m, m.hmd_time_s, m.timeout, m.excursion, m.max_radius_m,
                   int(m.arrived.sum()))


def perturbation_values(spec: PerturbationSpec, lo: float, hi: float):
    """A Hypothesis strategy of one perturbation in [lo, hi], drawn as an offset from its zero
    point so that it shrinks toward the paper's value (or the range's nearest end)."""
    from hypothesis import strategies as st

    if lo == hi:
        return st.just(lo)
    return st.floats(lo - spec.zero, hi - spec.zero, allow_nan=False).map(
        functools.partial(operator.add, spec.zero))


# --- the Hypothesis strategy -----------------------------------------------------------------


def case_strategy(set_name: str, n_scenarios: int, n_aircraft: int,
                  ranges: dict[str, tuple[float, float]],
                  scenarios: tuple[int, ...] | None = None):
    """Cases of a set: a scenario id (shrinks toward 0; or one of ``scenarios``, shrinking
    toward the first), at least two of its aircraft (shrinks toward fewer), then each
    perturbation within ``ranges`` as an offset from its zero point (shrinks toward the paper's
    value, or the range's nearest end)."""
    from hypothesis import strategies as st

    ids = st.integers(0, n_scenarios - 1) if not scenarios else st.sampled_from(scenarios)

    def value(name: str):
        return perturbation_values(PERTURBATIONS[name], *ranges[name])

    @st.composite
    def draw_case(draw) -> Case:
        sid = draw(ids)
        ac = tuple(sorted(draw(st.lists(st.integers(0, n_aircraft - 1), min_size=2,
                                        max_size=n_aircraft, unique=True))))
        values: dict[str, Any] = {}
        for name, spec in PERTURBATIONS.items():
            if spec.per_aircraft:
                values[name] = tuple(draw(value(name)) for _ in ac)
            else:
                values[name] = draw(value(name))
        noisy = values["position_noise_m"] > 0 or values["velocity_noise_mps"] > 0
        seed = draw(st.integers(0, 2**32 - 1)) if noisy else 0
        return Case(set_name, sid, ac, values, seed)

    return draw_case()


# --- the sets a search can run over ---------------------------------------------------------


@dataclass(frozen=True)
class FuzzSet:
    """What a search needs of one set: its kind (``daa``: a ``daa_u*`` set; ``rec``: a
    ``daa_rec*`` set; ``cell``: a Strategic or Collaborative set), its perturbation vocabulary,
    its properties, its size and which of its aircraft a case flies."""

    name: str
    kind: str
    perturbations: Mapping[str, PerturbationSpec]
    properties: tuple[str, ...]
    count: int
    n_aircraft: int
    flies: str  # which aircraft a case flies, in words

    @property
    def mutants(self) -> tuple[str, ...]:
        """The seeded faults a search of this set can fly (the DAA sets')."""
        return () if self.kind == "cell" else ("no-resolutions",)


def fuzz_set(model: Model, set_name: str) -> FuzzSet:
    """The :class:`FuzzSet` of a set of the model; InputError naming the sets otherwise."""
    from aamverify.scenarios import RecoveryFamily, UniformFamily, family_of

    spec = model.set(set_name)
    family = family_of(model, set_name)
    if spec.method == "daa" and isinstance(family, UniformFamily):
        return FuzzSet(set_name, "daa", PERTURBATIONS, PROPERTIES, family.count,
                       family.n_aircraft, "2 or more of its aircraft")
    if spec.method == "daa" and isinstance(family, RecoveryFamily):
        from aamverify.fuzz_rec import REC_PERTURBATIONS, REC_PROPERTIES, rec_family

        fam = rec_family(model, set_name)
        return FuzzSet(set_name, "rec", REC_PERTURBATIONS, REC_PROPERTIES, fam.count,
                       fam.n_aircraft, "the intruder and 1 or more of its regulars")
    from aamverify.fuzz_cells import CELL_PROPERTIES, CELL_SETS, cell_perturbations, n_aircraft

    if set_name not in CELL_SETS:
        raise InputError(f"set {set_name!r} ({spec.method} {spec.family}): allowed the DAA "
                         f"sets and the cell sets {', '.join(CELL_SETS)}")
    return FuzzSet(set_name, "cell", cell_perturbations(set_name), CELL_PROPERTIES, family.count,
                   n_aircraft(model, set_name), "all its aircraft")


def check_property(fs: FuzzSet, prop: str) -> str:
    """``prop`` if ``fs`` has it, else one InputError naming the set's properties."""
    if prop not in fs.properties:
        raise InputError(f"--property {prop!r}: set {fs.name} ({fs.kind} set) allowed "
                         f"{', '.join(fs.properties)}")
    return prop


def case_strategy_of(fs: FuzzSet, ranges: dict[str, tuple[float, float]],
                     scenarios: tuple[int, ...] | None = None):
    """The Hypothesis strategy of a set's cases (the kind's own)."""
    if fs.kind == "daa":
        return case_strategy(fs.name, fs.count, fs.n_aircraft, ranges, scenarios)
    if fs.kind == "rec":
        from aamverify.fuzz_rec import rec_case_strategy

        return rec_case_strategy(fs.name, fs.count, fs.n_aircraft - 1, ranges, scenarios)
    from aamverify.fuzz_cells import cell_case_strategy

    return cell_case_strategy(fs.name, fs.count, fs.n_aircraft, ranges, scenarios)


def zero_case(fs: FuzzSet, scenario: int = 0) -> Any:
    """The paper's own scenario as a case of the set (every aircraft, no perturbation)."""
    if fs.kind == "daa":
        return Case(fs.name, scenario, tuple(range(fs.n_aircraft)))
    if fs.kind == "rec":
        from aamverify.fuzz_rec import RecCase

        return RecCase(fs.name, scenario, tuple(range(fs.n_aircraft - 1)))
    from aamverify.fuzz_cells import CellCase

    return CellCase(fs.name, scenario)


def evaluate_case(model: Model, case: Any, mutant: str | None = None) -> Outcome:
    """:func:`evaluate` of a case of any kind (a :class:`Case`, a
    :class:`~aamverify.fuzz_rec.RecCase` or a :class:`~aamverify.fuzz_cells.CellCase`)."""
    from aamverify.fuzz_cells import CellCase, evaluate_cell
    from aamverify.fuzz_rec import RecCase, evaluate_rec

    if isinstance(case, RecCase):
        return evaluate_rec(model, case, mutant)
    if isinstance(case, CellCase):
        if mutant is not None:
            raise InputError(f"mutant {mutant!r}: the cell sets fly none")
        return evaluate_cell(model, case)
    return evaluate(model, case, mutant)


def source_kind(case: Any) -> str:
    """The :mod:`aamverify.replay` source kind of a case."""
    from aamverify.fuzz_cells import CellCase
    from aamverify.fuzz_rec import RecCase

    if isinstance(case, RecCase):
        return "rec-case"
    return "cell-case" if isinstance(case, CellCase) else "fuzz-case"


# --- the search ------------------------------------------------------------------------------


@dataclass(frozen=True)
class Found:
    """A case and what it did."""

    case: Any  # Case | RecCase | CellCase
    outcome: Outcome

    def to_json(self, prop: str) -> dict[str, Any]:
        o = self.outcome
        return {"case": self.case.to_json(), "property": prop, "margin": o.margins[prop],
                "margins": o.margins, "hmd_m": o.hmd_m, "hmd_time_s": o.hmd_time_s,
                "timeout": o.timeout, "excursion": o.excursion, "max_radius_m": o.max_radius_m,
                "n_arrived": o.n_arrived,
                "appeared_in_conflict": [
                    {"aircraft": a, "other": b, "separation_on_appearance_m": d0,
                     "closest_before_separating_m": dmin}
                    for a, b, d0, dmin in o.appeared_in_conflict.get(prop, ())]}

    def aircraft(self) -> str:
        """The aircraft the case flies, in words."""
        ac = getattr(self.case, "aircraft", None)
        if ac is None:
            return "all aircraft"
        return "aircraft " + ", ".join("intruder" if i < 0 else f"V{i}" for i in ac)


@dataclass(frozen=True)
class RoundResult:
    """One round: the examples it tried (generated or replayed, up to and including its first
    violation), the shrinker's calls after that violation (its final replay of the shrunk case
    included), the lowest margin seen and the minimal counterexample, if one was found."""

    examples: int
    best: Found | None  # lowest margin seen
    shrunk: Found | None  # the minimal counterexample, if one was found
    shrink_steps: int = 0


@dataclass
class SearchResult:
    """What a search did and found."""

    set_name: str
    prop: str
    ranges: dict[str, tuple[float, float]]
    seed: int
    scenarios: tuple[int, ...] | None = None
    examples: int = 0
    shrink_steps: int = 0
    rounds: int = 0
    wall_s: float = 0.0
    best: Found | None = None
    counterexamples: list[Found] = field(default_factory=list)
    flies: str = "2 or more of its aircraft"
    perturbations: Mapping[str, PerturbationSpec] = field(default_factory=lambda: PERTURBATIONS)

    def statement(self) -> str:
        """What was searched, in one sentence."""
        vocab = self.perturbations
        active = [f"{n} in [{lo:g}, {hi:g}] {vocab[n].unit}"
                  for n, (lo, hi) in self.ranges.items()
                  if (lo, hi) != (vocab[n].zero,) * 2]
        ids = ("scenario ids" if not self.scenarios else
               f"scenarios {', '.join(map(str, self.scenarios))}")
        shrunk = f" and {self.shrink_steps} shrink steps" if self.shrink_steps else ""
        return (f"{self.examples} examples of {self.set_name} ({ids}, {self.flies}; "
                f"perturbations {'; '.join(active) or 'none'}) in {self.rounds} "
                f"rounds{shrunk}, {self.wall_s:.1f} s, seed {self.seed}, property {self.prop}")


class _Violation(AssertionError):
    """The property failed for the example (Hypothesis shrinks it)."""


_WORKER: dict[str, Any] = {}


def _init(model: Model, set_name: str, prop: str, ranges: dict[str, tuple[float, float]],
          seed: int, db_root: str | None, deadline: float | None, round_size: int,
          mutant: str | None, scenarios: tuple[int, ...] | None) -> None:
    _WORKER.update(model=model, fs=fuzz_set(model, set_name), prop=prop, ranges=ranges,
                   seed=seed, deadline=deadline, round_size=round_size, mutant=mutant,
                   scenarios=scenarios,
                   db=None if db_root is None else str(Path(db_root) / f"worker-{os.getpid()}"))


def _run_round(index: int) -> RoundResult:
    """One round of Hypothesis: ``round_size`` examples from its own seed."""
    from hypothesis import HealthCheck, given, settings, target
    from hypothesis import seed as hseed
    from hypothesis.database import DirectoryBasedExampleDatabase

    w = _WORKER
    if w["deadline"] is not None and time.time() >= w["deadline"]:
        return RoundResult(0, None, None)
    prop, model, mutant, fs = w["prop"], w["model"], w["mutant"], w["fs"]
    # "n": examples tried until the first violation (inclusive); "shrink": calls after it,
    # which are Hypothesis's shrinker (report_multiple_bugs=False stops generation there)
    state: dict[str, Any] = {"n": 0, "shrink": 0, "best": None, "last_fail": None}

    def body(case: Any) -> None:
        out = evaluate_case(model, case, mutant)
        state["shrink" if state["last_fail"] is not None else "n"] += 1
        f = Found(case, out)
        if state["best"] is None or out.margins[prop] < state["best"].outcome.margins[prop]:
            state["best"] = f
        target(-out.margins[prop], label=f"{prop} margin")
        if out.violated(prop):
            state["last_fail"] = f
            raise _Violation(f"{prop} margin {out.margins[prop]:.3f}")

    db = None if w["db"] is None else DirectoryBasedExampleDatabase(w["db"])
    strategy = case_strategy_of(fs, w["ranges"], w["scenarios"])
    # one database key per set, property, ranges and mutant (Hypothesis hashes the body)
    body._hypothesis_internal_add_digest = json.dumps(  # type: ignore[attr-defined]
        [fs.name, prop, sorted(w["ranges"].items()), mutant, w["scenarios"]]).encode()
    # the seed first: @seed drops the database of the settings it finds, these come after
    test = hseed(_round_seed(w["seed"], index))(given(strategy)(body))
    test = settings(max_examples=w["round_size"], database=db, deadline=None,
                    suppress_health_check=list(HealthCheck), report_multiple_bugs=False,
                    print_blob=False)(test)
    try:
        test()
    except _Violation:
        return RoundResult(state["n"], state["best"], state["last_fail"], state["shrink"])
    return RoundResult(state["n"], state["best"], None, state["shrink"])


def _round_seed(seed: int, index: int) -> int:
    return (seed * 1_000_003 + index * 7919) % (2**32)


def search(model: Model, set_name: str, prop: str, ranges: dict[str, tuple[float, float]],
           *, examples: int | None = None, budget_s: float | None = None, seed: int = 0,
           workers: int = 1, db_dir: str | os.PathLike[str] | None = None, round_size: int = 200,
           stop_at_first: bool = True, mutant: str | None = None,
           scenarios: tuple[int, ...] | None = None,
           progress: Callable[[SearchResult], object] | None = None) -> SearchResult:
    """Search a set of any kind (:func:`fuzz_set`) for a violation of ``prop``: ``examples``
    in all, or rounds until ``budget_s`` seconds have passed (a round under way then runs to
    its end); ``ranges`` are over the set's perturbation vocabulary; ``scenarios`` restricts the
    scenario ids (e.g. a campaign's worst). Each worker keeps its own database under ``db_dir``
    (merged into ``db_dir/merged`` at the end)."""
    fs = fuzz_set(model, set_name)
    check_property(fs, prop)
    unknown = sorted(set(ranges) - set(fs.perturbations))
    if unknown:
        raise InputError(f"perturbation {unknown[0]!r} for {set_name}: allowed "
                         f"{', '.join(fs.perturbations)}")
    if mutant is not None and mutant not in fs.mutants:
        raise InputError(f"mutant {mutant!r} for {set_name}: allowed "
                         f"{', '.join(fs.mutants) or 'none'}")
    from aamverify.scenarios import family_of

    fam = family_of(model, set_name)
    for sid in scenarios or ():
        fam.check_id(sid)
    if (examples is None) == (budget_s is None):
        raise InputError("give exactly one of examples or budget")
    res = SearchResult(set_name, prop, dict(ranges), seed, scenarios or None, flies=fs.flies,
                       perturbations=fs.perturbations)
    start = time.time()
    deadline = None if budget_s is None else start + budget_s
    if examples is not None:
        n_rounds = max(1, math.ceil(examples / round_size))
        sizes = [min(round_size, examples - k * round_size) for k in range(n_rounds)]
        round_size = sizes[0]
        items: Iterator[int] = iter(range(n_rounds))
    else:
        items = iter(range(10**9))
    db_root = None if db_dir is None else str(db_dir)
    # compile the kernels before forking
    evaluate_case(model, zero_case(fs, scenarios[0] if scenarios else 0), mutant)
    init_args = (model, set_name, prop, dict(ranges), seed, db_root, deadline, round_size,
                 mutant, tuple(scenarios) if scenarios else None)
    with closing(_pool(workers, items, init_args)) as out:
        for r in out:
            res.rounds += r.examples > 0
            res.examples += r.examples
            res.shrink_steps += r.shrink_steps
            res.wall_s = time.time() - start
            if r.best is not None and (res.best is None or r.best.outcome.margins[prop]
                                       < res.best.outcome.margins[prop]):
                res.best = r.best
            if r.shrunk is not None:
                res.counterexamples.append(r.shrunk)
            if progress is not None:
                progress(res)
            if (res.counterexamples and stop_at_first) or (
                    deadline is not None and time.time() >= deadline):
                break
    res.wall_s = time.time() - start
    if db_root is not None:
        merge_databases(db_root, Path(db_root) / "merged")
    return res


def _pool(workers: int, items: Iterator[int], init_args: tuple[Any, ...]
          ) -> Generator[RoundResult, None, None]:
    from aamverify.parallel import pool_map

    return pool_map(_run_round, items, workers, _init, init_args, chunksize=1, ordered=False)


def merge_databases(root: str | os.PathLike[str], target: str | os.PathLike[str]) -> int:
    """Merge the worker databases under ``root`` (``worker-*``) into ``target``: a
    :class:`~hypothesis.database.DirectoryBasedExampleDatabase` is content-addressed (a folder
    per key, a file per value), so the union of the files is the merged database. Returns the
    number of entries in ``target``."""
    root_p, target_p = Path(root), Path(target)
    target_p.mkdir(parents=True, exist_ok=True)
    for wdir in sorted(root_p.glob("worker-*")):
        for f in wdir.rglob("*"):
            if f.is_file():
                dest = target_p / f.relative_to(wdir)
                dest.parent.mkdir(parents=True, exist_ok=True)
                if not dest.exists():
                    shutil.copy2(f, dest)
        shutil.rmtree(wdir)
    return sum(1 for f in target_p.rglob("*") if f.is_file())


#: The trajectory formats of a counterexample's folder: a DAA case's, a cell case's (DAIDALUS's
#: traffic file is a DAA encounter; the cell flights get their cells as GeoJSON polygons).
DAA_CASE_FORMATS = ("csv", "kml", "daa")
CELL_CASE_FORMATS = ("csv", "kml", "geojson")


def write_counterexample(model: Model, found: Found, prop: str, out_dir: str | os.PathLike[str],
                         stem: str, mutant: str | None = None) -> list[Path]:
    """A counterexample as ``stem.json`` (the case, replayable by :func:`evaluate_case` and by
    ``aamverify export``, and what it did) plus its trajectory in :data:`DAA_CASE_FORMATS` (a
    DAA case) or :data:`CELL_CASE_FORMATS` (a cell case), flown by :mod:`aamverify.replay`."""
    from aamverify.export import write
    from aamverify.replay import Source, fly_source

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    kind = source_kind(found.case)
    flown = fly_source(model, Source(kind, {"case": found.case.to_json(), "mutant": mutant}))
    paths = [out / f"{stem}.json"]
    data = found.to_json(prop) | {"mutant": mutant}
    paths[0].write_text(json.dumps(data, indent=2) + "\n", encoding="utf-8")
    formats = CELL_CASE_FORMATS if kind == "cell-case" else DAA_CASE_FORMATS
    for fmt in formats:
        p = out / f"{stem}.{fmt}"
        write(flown.trajectory, fmt, str(p), flown.names, model.airspace.anchor,
              title=f"{found.case.set_name} {prop} counterexample", lattice=flown.lattice,
              held=flown.held)
        paths.append(p)
    return paths
