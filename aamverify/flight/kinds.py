"""Which kind of flight a set is, said once: one :class:`FlightKind` per kind of set, one
:class:`Case` (a scenario, the aircraft that fly, the perturbations) and one :class:`Flight`
(a case flown and measured) for all of them.

The kinds (:data:`KINDS`), chosen from the model file's set entry by :func:`kind_of`:

- ``daa`` — the ``daa_u`` sets: every aircraft from its origin centroid with the paper's Fig. 4
  DAA loop (:mod:`aamverify.flight.daa_loop`);
- ``daa-recovery`` — the ``daa_rec`` sets: the regulars on their proved strategic plans with
  DAA, the intruder from its appearance time (:mod:`aamverify.flight.recovery`);
- ``cells`` — the Strategic and Collaborative sets flown cell to cell: the proved plan, or the
  protocol's play at the paper's timing, tracked continuously (:mod:`aamverify.flight.cells`).

Each entry holds everything that differs between kinds: how its set-up is made, its
perturbation vocabulary and properties, its extra campaign columns, how a case is flown, how a
case is written as JSON (whose keys older files use), and the seeded faults it can fly. Adding a
kind of set is one entry here; a campaign, a search, an export and a replay read the entry.

A case with no values flies exactly the campaign's flight of its scenario (every aircraft,
unperturbed).
"""

from __future__ import annotations

import functools
import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

from aamverify.collaborative.protocol import Protocol, load_protocol
from aamverify.coordination.abstraction import Abstraction, abstraction_of
from aamverify.coordination.mapping import Event
from aamverify.daa.kernels import params_array
from aamverify.daa.params import P_DTHR
from aamverify.errors import InputError
from aamverify.flight import schedules as cell_guidance
from aamverify.flight.cells import (
    CellFlight,
    CellSchedule,
    cell_time_s,
    contract_excess,
    fly_schedules,
    measure_flight,
)
from aamverify.flight.chains import classify_chain
from aamverify.flight.coordination import FlightMap, decode_events, map_flight
from aamverify.flight.daa_loop import simulate_logged
from aamverify.flight.kinematics import FlightParams, Guidance, Trajectory, flight_params
from aamverify.flight.metrics import MetricParams, ScenarioMetrics, measure, metric_params
from aamverify.flight.perturbations import (
    CELLS,
    CELLS_WITH_INTRUDER,
    DAA,
    RECOVERY,
    Vocabulary,
    check_lengths,
    to_perturbation,
    values_from_json,
)
from aamverify.flight.recovery import (
    MODE_PLAN,
    RecoveryFlight,
    RecoveryRules,
    fly_recovery,
    measure_recovery,
)
from aamverify.model import Model, ScenarioSet, default_models_dir
from aamverify.scenarios import RecoveryFamily, Scenario, UniformFamily, family_of

__all__ = [
    "COORDINATION_COLUMNS",
    "DEFAULT_PROTOCOL",
    "KINDS",
    "Case",
    "Flight",
    "FlightKind",
    "FlightSetup",
    "case_from_json",
    "case_setup",
    "cell_schedules",
    "columns_of",
    "fly",
    "fly_case",
    "fly_cell_schedules",
    "fly_scenario",
    "kind_of",
    "metrics_row",
    "row_of",
    "scenario_row",
    "sets_of",
    "setup_of",
    "zero_case",
]

#: The Collaborative protocol file the cell sets fly unless ``--protocol`` names another.
DEFAULT_PROTOCOL = "collaborative-safe.toml"
#: The seeded fault of the DAA kinds: a well-clear of 1 mm, so never an alert, so never a
#: resolution (the falsifier must find what that costs).
NO_RESOLUTIONS = "no-resolutions"
_DAA_PROPERTIES = ("hmd", "nmac", "timeout", "excursion")
#: The row's columns of a coordinated flight (docs/coordination.md): whether it is a run of the
#: abstraction (1/0) and the first assumption it breaks, its holds, the leader's forced
#: manoeuvres, the priority changes (the seeded fault's).
COORDINATION_COLUMNS = ("coord_mapped", "coord_violation", "coord_holds", "coord_forced",
                        "coord_reorders")


@dataclass(frozen=True)
class FlightSetup:
    """Everything a worker needs to fly and measure the scenarios of one set."""

    model: Model
    set_name: str
    kind: str  # a key of KINDS
    dthr_nmi: float | None
    family: UniformFamily | RecoveryFamily
    flight: FlightParams
    metrics: MetricParams
    daa_params: np.ndarray | None
    guidance: Guidance
    method: str  # the model file's method of the set: daa, strategic, collaborative
    protocol: Protocol | None = None  # the Collaborative protocol file (collaborative sets)
    rules: RecoveryRules | None = None  # the recovery loop's choices (daa-recovery sets)
    abstraction: Abstraction | None = None  # its coordination's (DAA sets of such a model)

    @property
    def flight_kind(self) -> FlightKind:
        return KINDS[self.kind]

    @property
    def columns(self) -> tuple[str, ...]:
        """The campaign row's columns: the metrics, the kind's extra columns, the
        coordination's (when it flies), the chain."""
        cols = columns_of(self.family.n_aircraft, self.flight_kind)
        if self.abstraction is None:
            return cols
        return cols[:-1] + COORDINATION_COLUMNS + cols[-1:]

    @property
    def cell_time_s(self) -> float:
        return cell_time_s(self.family.lattice, self.flight)

    @property
    def vocabulary(self) -> Vocabulary:
        return self.flight_kind.vocabulary(self.family)


@dataclass(frozen=True)
class Case:
    """One scenario of a set as flown: which aircraft fly (``None``: every one; a ``daa``
    case names them, a ``daa-recovery`` case names its flying *regulars*, the intruder always
    flies), the perturbation values (name → a number, or a tuple per flying aircraft) and the
    sensor noise's seed. ``kind`` says which :data:`KINDS` entry reads it."""

    kind: str
    set_name: str
    scenario: int
    aircraft: tuple[int, ...] | None = None
    values: Mapping[str, Any] = field(default_factory=dict)
    noise_seed: int = 0

    @property
    def is_zero(self) -> bool:
        """Every aircraft, no perturbation: the campaign's flight of the scenario."""
        return self.aircraft is None and not self.values and not self.noise_seed

    def to_json(self) -> dict[str, Any]:
        """The case as its kind writes it (the keys fuzz counterexamples have always had)."""
        k = KINDS[self.kind]
        d: dict[str, Any] = {"set_name": self.set_name, "scenario": self.scenario}
        if k.aircraft_key is not None:
            d[k.aircraft_key] = list(self.aircraft if self.aircraft is not None else ())
        d["values"] = {n: list(v) if isinstance(v, tuple) else v for n, v in self.values.items()}
        if k.noise_seed_json == "always" or (k.noise_seed_json == "nonzero" and self.noise_seed):
            d["noise_seed"] = self.noise_seed
        return d


@dataclass(frozen=True)
class Flight:
    """A case flown and measured: what the campaign's row, a search's margins, an export and a
    replay read. ``scenario`` holds the flown aircraft's missions (a case's subset, the
    intruder last), ``names`` their ids (``V<i>`` of the full scenario); ``cells`` and
    ``recovery`` are the cell and recovery flights' own records, ``status`` the
    Collaborative play's (``ok`` or the violation), ``contract_excess`` per aircraft (m)."""

    setup: FlightSetup
    case: Case
    scenario: Scenario
    trajectory: Trajectory
    metrics: ScenarioMetrics
    names: tuple[str, ...]
    status: str = "ok"
    cells: CellFlight | None = None
    recovery: RecoveryFlight | None = None
    contract_excess: np.ndarray | None = None
    events: tuple[Event, ...] | None = None  # the coordination log (coordinated flights)
    mapping: FlightMap | None = None  # the log and distances mapped onto the abstraction

    @property
    def schedules(self) -> tuple[CellSchedule, ...] | None:
        """The planned cell schedules (cell flights only)."""
        return None if self.cells is None else self.cells.schedules

    @property
    def present(self) -> np.ndarray:
        """Which aircraft ever fly (a Collaborative intruder that got no cell does not)."""
        if self.cells is None:
            return np.ones(self.trajectory.n_aircraft, dtype=bool)
        return np.array([s.appears for s in self.cells.schedules])

    def held(self) -> tuple[tuple[str, int, float, float], ...]:
        """The cells held by plan: ``(aircraft, cell, from s, until s)`` (cell flights)."""
        if self.cells is None:
            return ()
        half = self.setup.cell_time_s / 2
        out = []
        for name, s in zip(self.names, self.cells.schedules, strict=True):
            for k, (c, t) in enumerate(zip(s.cells, s.times, strict=True)):
                if np.isfinite(t):
                    out.append((name, int(c), float(t if k == 0 else t - half),
                                float(t + half)))
        return tuple(out)


@dataclass(frozen=True)
class FlightKind:
    """One kind of set: see the module docstring."""

    name: str
    doc: str
    matches: Callable[[ScenarioSet, Any], bool]
    make_setup: Callable[..., FlightSetup]
    vocabulary: Callable[[Any], Vocabulary]  # of the set's family
    fly: Callable[[FlightSetup, Case], Flight]
    extra_columns: tuple[str, ...]
    extra_row: Callable[[Flight], tuple]
    describe: Callable[[FlightSetup], str]
    properties: tuple[str, ...] = _DAA_PROPERTIES
    mutants: tuple[str, ...] = ()
    source_kind: str = ""  # its cases' kind in replay files
    what: str = "case"  # a case of it, in error messages
    aircraft_key: str | None = None  # the JSON key of a case's flying aircraft
    noise_seed_json: str = "never"  # when a case's JSON holds its seed: always|nonzero|never
    min_flying: int = 1  # the fewest aircraft a searched case flies (of those it may choose)
    fixed_intruder: bool = False  # the last aircraft always flies and is not chosen
    flies: str = "all its aircraft"  # which aircraft a searched case flies, in words
    daa_file: bool = True  # its flights are DAA encounters (DAIDALUS's .daa traffic file)
    late_appearance: bool = False  # an aircraft appears mid-flight (may appear in conflict)

    def choosable(self, n_aircraft: int) -> int:
        """How many of a scenario's aircraft a case chooses among."""
        return n_aircraft - (1 if self.fixed_intruder else 0)


# --- set-ups ---------------------------------------------------------------------------------


def _dthr_of(model: Model, set_dthr: float | None, override: float | None,
             set_name: str) -> float:
    """The DTHR a DAA set flies: ``override`` (``--dthr-nmi``) or the set's own, checked
    against the model's variants."""
    if override is not None:
        return model.daa.check_dthr(override, "--dthr-nmi")
    if set_dthr is None:
        raise InputError(f"set {set_name!r} has no dthr_nmi: allowed a DAA set of the model "
                         "(its [sets.*] table names dthr_nmi)")
    return model.daa.check_dthr(set_dthr, "DTHR")


def _daa_params(model: Model, dthr: float) -> np.ndarray:
    return params_array(model.daa, dthr, model.aircraft.ground_speed_mps,
                        model.aircraft.turn_rate_deg_s)


def _daa_setup(model: Model, set_name: str, family: Any, dthr_nmi: float | None = None,
               protocol_file: str | None = None, guidance: Guidance = Guidance.DAA,
               **_: Any) -> FlightSetup:
    """A ``daa_u`` set; ``Guidance.DIRECT`` flies the same scenarios without DAA (for tests of
    the plumbing)."""
    spec = model.set(set_name)
    dthr = _dthr_of(model, spec.dthr_nmi, dthr_nmi, set_name)
    daa_p = _daa_params(model, dthr) if guidance == Guidance.DAA else None
    return FlightSetup(model, set_name, "daa", float(dthr), family, flight_params(model),
                       metric_params(model, family.lattice), daa_p, guidance, "daa",
                       abstraction=_abstraction(model, guidance))


def _abstraction(model: Model, guidance: Guidance = Guidance.DAA) -> Abstraction | None:
    """The coordination abstraction a DAA set's flights are mapped onto (None: the paper's
    DAA); one InputError when the coordination cannot fly."""
    if not model.coordination.enabled:
        return None
    if guidance != Guidance.DAA or not model.daa.bands_hysteresis:
        raise InputError(f"{model.source}: [coordination] reads DAIDALUS's stateful bands: "
                         "allowed with DAA guidance and [daa] bands_hysteresis = true")
    return abstraction_of(model)


def _recovery_setup(model: Model, set_name: str, family: Any, dthr_nmi: float | None = None,
                    protocol_file: str | None = None, rules: RecoveryRules | None = None,
                    **_: Any) -> FlightSetup:
    """A ``daa_rec`` set; ``rules`` the recovery loop's choices (default: the paper's, with the
    intruder's appearance from ``[intruder] appear_time_s``)."""
    if family.rule != "opposite":
        raise InputError(f"set {set_name!r}: recovery rule {family.rule!r}: the DAA recovery "
                         "sets fly the 'opposite' rule only (their regulars' triples)")
    dthr = _dthr_of(model, model.set(set_name).dthr_nmi, dthr_nmi, set_name)
    fp = flight_params(model)
    rules = rules or RecoveryRules(appear_time_s=model.intruder.appear_time_s)
    rules.check(fp)
    return FlightSetup(model, set_name, "daa-recovery", float(dthr), family, fp,
                       metric_params(model, family.lattice), _daa_params(model, dthr),
                       Guidance.DAA, "daa", rules=rules, abstraction=_abstraction(model))


def _cells_setup(model: Model, set_name: str, family: Any, dthr_nmi: float | None = None,
                 protocol_file: str | None = None, **_: Any) -> FlightSetup:
    """A Strategic set (its proved plans) or a Collaborative set (the protocol file's plays)."""
    spec = model.set(set_name)
    if dthr_nmi is not None:
        raise InputError(f"--dthr-nmi: set {set_name!r} flies no DAA: allowed only with the "
                         "DAA sets")
    fp, mp = flight_params(model), metric_params(model, family.lattice)
    if spec.method == "strategic":
        if not isinstance(family, UniformFamily):
            raise InputError(f"set {set_name!r}: strategic campaigns fly uniform sets only")
        return FlightSetup(model, set_name, "cells", None, family, fp, mp, None,
                           Guidance.DIRECT, "strategic")
    path = protocol_file or str(default_models_dir() / DEFAULT_PROTOCOL)
    protocol = load_protocol(path)
    if (protocol.model.source and model.source
            and Path(protocol.model.source).resolve() != Path(model.source).resolve()):
        raise InputError(f"--protocol {path}: builds on {protocol.model.source}, not on the "
                         f"model file {model.source}: allowed a protocol file of this model")
    return FlightSetup(model, set_name, "cells", None, family, fp, mp, None, Guidance.DIRECT,
                       "collaborative", protocol)


def kind_of(model: Model, set_name: str) -> FlightKind:
    """The kind of flight of one of the model file's sets; InputError naming the sets of
    every kind when it is none."""
    spec = model.set(set_name)
    family = family_of(model, set_name)
    for kind in KINDS.values():
        if kind.matches(spec, family):
            return kind
    raise InputError(f"set {set_name!r} ({spec.method} {spec.family}): no kind of flight flies "
                     f"it: allowed {', '.join(sets_of(model, tuple(KINDS)))}")


def sets_of(model: Model, kinds: tuple[str, ...]) -> list[str]:
    """The model file's sets of the given kinds of flight, in the file's order."""
    out = []
    for name, spec in model.sets.items():
        try:
            family = family_of(model, name)
        except InputError:
            continue
        if any(KINDS[k].matches(spec, family) for k in kinds):
            out.append(name)
    return out


def setup_of(model: Model, set_name: str, dthr_nmi: float | None = None,
             protocol_file: str | None = None, *, kinds: tuple[str, ...] | None = None,
             **options: Any) -> FlightSetup:
    """The set-up of any set of the model file (``kinds``: only of these kinds, else one
    InputError naming the sets that are); ``dthr_nmi`` overrides a DAA set's DTHR,
    ``protocol_file`` a Collaborative set's protocol; ``options`` go to the kind
    (``guidance`` of ``daa``, ``rules`` of ``daa-recovery``)."""
    spec = model.set(set_name)
    kind = kind_of(model, set_name)
    if kinds is not None and kind.name not in kinds:
        words = " or ".join(KINDS[k].doc for k in kinds)
        raise InputError(f"set {set_name!r} is a {spec.method} {spec.family} set: allowed "
                         f"{words} ({', '.join(sets_of(model, kinds))})")
    if protocol_file is not None and spec.method != "collaborative":
        raise InputError(f"--protocol: set {set_name!r} flies no Collaborative protocol "
                         f"(method {spec.method}): allowed only with the collaborative sets")
    return kind.make_setup(model, set_name, family_of(model, set_name), dthr_nmi=dthr_nmi,
                           protocol_file=protocol_file, **options)


def _base_setup(model: Model, set_name: str, protocol_file: str | None = None) -> FlightSetup:
    """The set-up of a set, made once per model file, set and protocol file (models equal
    in every value but read from two files are two keys: a flight records its model file)."""
    return _cached_setup(model, model.source, set_name, protocol_file)


@functools.lru_cache(maxsize=64)
def _cached_setup(model: Model, source: str | None, set_name: str,
                  protocol_file: str | None) -> FlightSetup:
    return setup_of(model, set_name, protocol_file=protocol_file)


def case_setup(setup: FlightSetup, case: Case, mutant: str | None = None) -> FlightSetup:
    """The set-up a case flies: its decision period (the capture radius follows), the seeded
    fault ``mutant`` (one of the kind's)."""
    kind = setup.flight_kind
    dt = case.values.get("decision_period_s")
    if dt is not None and float(dt) != setup.flight.decision_period_s:
        fp = replace(setup.flight, decision_period_s=float(dt),
                     capture_radius_m=setup.flight.speed_mps * float(dt))
        setup = replace(setup, flight=fp)
    if mutant is None:
        return setup
    if mutant not in kind.mutants:
        raise InputError(f"mutant {mutant!r} for {setup.set_name}: allowed "
                         f"{', '.join(kind.mutants) or 'none'}")
    assert setup.daa_params is not None  # the DAA kinds' only mutant
    p = setup.daa_params.copy()
    p[P_DTHR] = 1e-3
    return replace(setup, daa_params=p)


def zero_case(setup: FlightSetup, scenario: int) -> Case:
    """The campaign's flight of a scenario as a case: every aircraft, unperturbed."""
    return Case(setup.kind, setup.set_name, int(scenario))


def case_from_json(model: Model, d: object) -> Case:
    """A case read from its JSON object (a fuzz counterexample's ``case``); one InputError
    naming the field and what is allowed otherwise."""
    if not isinstance(d, dict) or not isinstance(d.get("set_name"), str):
        raise InputError(f"case {d!r}: allowed an object with set_name, scenario and values")
    kind = kind_of(model, d["set_name"])
    family = family_of(model, d["set_name"])
    values = values_from_json(d.get("values", {}), kind.vocabulary(family), kind.what)
    try:
        scenario = int(d["scenario"])
        seed = int(d.get("noise_seed", 0))
        aircraft = (None if kind.aircraft_key is None
                    else tuple(int(i) for i in d[kind.aircraft_key]))
    except (KeyError, TypeError, ValueError, OverflowError):
        key = f", {kind.aircraft_key} (a list of indices)" if kind.aircraft_key else ""
        raise InputError(f"{kind.what} of {d['set_name']}: allowed scenario (an id){key} and "
                         "noise_seed (an integer)") from None
    if not 0 <= seed < 2**32:
        raise InputError(f"{kind.what} noise_seed {seed}: allowed 0 … 2**32 − 1")
    return Case(kind.name, d["set_name"], scenario, aircraft, values, seed)


# --- flying ----------------------------------------------------------------------------------


def _check(setup: FlightSetup, case: Case, n_flying: int, n_regulars: int) -> None:
    """One InputError for a case the flight cannot take: a name outside the vocabulary, a
    per-aircraft value not one per flying aircraft, a delay outside [0, timeout), a speed
    error leaving no airspeed, a decision period or appearance time outside the flight."""
    kind, vocab, fp = setup.flight_kind, setup.vocabulary, setup.flight
    what = f"{kind.what} of {setup.set_name}"
    unknown = sorted(set(case.values) - set(vocab))
    if unknown:
        raise InputError(f"{what}: perturbation {unknown[0]!r}: allowed {', '.join(vocab)}")
    check_lengths(case.values, vocab, n_flying, n_regulars, what)
    timeout = fp.timeout_s
    delays = case.values.get("delay_s", ())
    if not all(0 <= d < timeout for d in delays):
        raise InputError(f"{what} delay_s {list(delays)}: allowed 0 <= delay < the timeout "
                         f"({timeout:g} s)")
    errors = case.values.get("speed_error_mps", ())
    if not all(fp.speed_mps + e > 0 for e in errors):
        raise InputError(f"{what} speed_error_mps {list(errors)}: allowed > "
                         f"-{fp.speed_mps:g} m/s (a positive airspeed)")
    dt = case.values.get("decision_period_s")
    if dt is not None and not 0 < float(dt) <= timeout:
        raise InputError(f"{what} decision_period_s {dt!r}: allowed 0 < Δt <= the timeout "
                         f"({timeout:g} s)")
    appear = case.values.get("appear_time_s")
    if appear is not None and not 0 <= float(appear) < timeout:
        raise InputError(f"{what} appear_time_s {appear!r}: allowed 0 <= appearance < the "
                         f"timeout ({timeout:g} s)")


def _chosen(setup: FlightSetup, case: Case) -> tuple[int, ...]:
    """The case's chosen aircraft (all when it names none), checked."""
    kind = setup.flight_kind
    pool = kind.choosable(setup.family.n_aircraft)
    if case.aircraft is None:
        return tuple(range(pool))
    ac = case.aircraft
    who = "regulars" if kind.fixed_intruder else "aircraft"
    if not ac or len(set(ac)) != len(ac) or any(not 0 <= i < pool for i in ac):
        raise InputError(f"{kind.what} {who} {list(ac)}: allowed distinct indices "
                         f"0..{pool - 1}, at least one")
    return tuple(ac)


def _perturbation(setup: FlightSetup, case: Case, n: int):
    return None if case.is_zero else to_perturbation(case.values, setup.vocabulary, n,
                                                     case.noise_seed)


def _fly_daa(setup: FlightSetup, case: Case) -> Flight:
    fam = setup.family
    full = fam.unrank(fam.check_id(case.scenario))
    ac = _chosen(setup, case)
    _check(setup, case, len(ac), len(ac))
    c = fam.lattice.centroids
    spacing = setup.model.airspace.cell_spacing_m
    traj, log = simulate_logged(
        c[[full.origins[i] for i in ac]], c[[full.destinations[i] for i in ac]], setup.flight,
        setup.guidance, setup.daa_params, _perturbation(setup, case, len(ac)),
        setup.model.coordination, spacing, case.scenario)
    scenario = full if len(ac) == full.n_aircraft else Scenario(
        tuple(full.missions[i] for i in ac))
    events, mapping = _mapped(setup, traj, log, scenario)
    return Flight(setup, case, scenario, traj, measure(traj, setup.metrics),
                  tuple(f"V{i}" for i in ac), events=events, mapping=mapping)


def _mapped(setup: FlightSetup, traj: Trajectory, log: np.ndarray, scenario: Scenario,
            recovery: RecoveryFlight | None = None
            ) -> tuple[tuple[Event, ...] | None, FlightMap | None]:
    """A coordinated flight's log as events, and its mapping onto the abstraction (None, None
    without coordination); a recovery flight's regulars on plan are measured by their plans."""
    if setup.abstraction is None:
        return None, None
    spacing = setup.model.airspace.cell_spacing_m
    events = decode_events(log, scenario.destinations)
    on_plan = plan_eta = None
    if recovery is not None:
        on_plan = recovery.mode == MODE_PLAN
        plan_eta = np.append(recovery.plan_arrival_s, np.nan)  # the intruder has no plan
    return events, map_flight(setup.abstraction, traj, events, spacing,
                              setup.model.coordination.hold_radius_cells * spacing,
                              on_plan, plan_eta)


@functools.lru_cache(maxsize=4096)
def _recovery_schedules(family: RecoveryFamily, scenario: int, cell_time: float
                        ) -> tuple[CellSchedule, ...]:
    return cell_guidance.recovery_schedules(family, scenario, cell_time)


def _fly_recovery(setup: FlightSetup, case: Case) -> Flight:
    fam = setup.family
    assert isinstance(fam, RecoveryFamily) and setup.rules is not None
    full = fam.unrank(fam.check_id(case.scenario))
    regs = _chosen(setup, case)
    _check(setup, case, len(regs) + 1, len(regs))
    schedules = _recovery_schedules(fam, case.scenario, setup.cell_time_s)
    rules = setup.rules
    if "appear_time_s" in case.values:
        rules = RecoveryRules(float(case.values["appear_time_s"]), rules.obey,
                              rules.central_failure_s)
    c = fam.lattice.centroids
    intruder = full.missions[-1]
    assert setup.daa_params is not None
    flight = fly_recovery(fam.lattice, tuple(schedules[i] for i in regs),
                          (c[intruder.origin], c[intruder.destination]), setup.flight,
                          setup.daa_params, rules, _perturbation(setup, case, len(regs) + 1),
                          setup.model.coordination, case.scenario)
    n = full.n_aircraft
    scenario = full if len(regs) == n - 1 else Scenario(
        tuple(full.missions[i] for i in regs) + (intruder,), True)
    events, mapping = _mapped(setup, flight.trajectory, flight.events, scenario, flight)
    return Flight(setup, case, scenario, flight.trajectory,
                  measure_recovery(flight, setup.metrics),
                  tuple(f"V{i}" for i in regs) + (f"V{n - 1}",), recovery=flight,
                  events=events, mapping=mapping)


def cell_schedules(setup: FlightSetup, scenario: int, appear_s: float | None = None
                   ) -> tuple[str, tuple[CellSchedule, ...]]:
    """The method's schedules of a cell scenario and the play's status (``ok`` for a plan);
    ``appear_s``: a Collaborative intruder's appearance time other than the model file's."""
    fam = setup.family
    if setup.method == "strategic":
        assert isinstance(fam, UniformFamily)
        plan = cell_guidance.strategic_plan(fam, scenario)
        return "ok", cell_guidance.strategic_schedules(plan, setup.cell_time_s)
    assert setup.protocol is not None
    play = cell_guidance.collaborative_play(setup.protocol, fam, scenario, appear_s)
    return play.status, play.schedules


@functools.lru_cache(maxsize=4096)
def _cached_schedules(model: Model, set_name: str, protocol_file: str | None, scenario: int,
                      appear_s: float | None) -> tuple[str, tuple[CellSchedule, ...]]:
    return cell_schedules(_base_setup(model, set_name, protocol_file), scenario, appear_s)


def _fly_cells(setup: FlightSetup, case: Case) -> Flight:
    fam = setup.family
    fam.check_id(case.scenario)
    n = fam.n_aircraft
    _check(setup, case, n, n)
    appear = case.values.get("appear_time_s")
    appear_s = None if appear is None else float(appear)
    if case.is_zero:  # the campaign's flight: each scenario flown once
        status, schedules = cell_schedules(setup, case.scenario, None)
    else:  # a search flies the same scenarios again and again
        proto = None if setup.protocol is None else setup.protocol.source
        status, schedules = _cached_schedules(setup.model, setup.set_name, proto,
                                              case.scenario, appear_s)
    return fly_cell_schedules(setup, case, schedules, status)


def fly_cell_schedules(setup: FlightSetup, case: Case, schedules: tuple[CellSchedule, ...],
                       status: str = "ok", scenario: Scenario | None = None) -> Flight:
    """Fly given cell schedules (a case's, or a plan's or a trace's: ``scenario`` its
    missions, default the case's scenario) and measure them."""
    lat = setup.family.lattice
    n = len(schedules)
    cells = fly_schedules(lat, schedules, setup.flight, _perturbation(setup, case, n))
    m = measure_flight(cells, setup.metrics)
    excess = contract_excess(lat, cells, setup.metrics.substeps)
    scenario = scenario or setup.family.unrank(case.scenario)
    return Flight(setup, case, scenario, cells.trajectory, m,
                  tuple(f"V{i}" for i in range(n)), status, cells=cells,
                  contract_excess=excess)


def fly(setup: FlightSetup, case: Case, mutant: str | None = None) -> Flight:
    """Fly and measure a case of the set of ``setup`` (its decision period and ``mutant``
    applied)."""
    if case.kind != setup.kind or case.set_name != setup.set_name:
        raise InputError(f"a {KINDS[case.kind].what} of {case.set_name}: allowed a "
                         f"{setup.flight_kind.what} of {setup.set_name} (one of the "
                         f"{setup.flight_kind.doc})")
    s = case_setup(setup, case, mutant)
    return s.flight_kind.fly(s, case)


def fly_case(model: Model, case: Case, mutant: str | None = None) -> Flight:
    """:func:`fly` with the set-up of the case's set in ``model`` (made once per set)."""
    return fly(_base_setup(model, case.set_name), case, mutant)


def fly_scenario(setup: FlightSetup, scenario_id: int) -> Flight:
    """The campaign's flight of one scenario."""
    return setup.flight_kind.fly(setup, zero_case(setup, scenario_id))


# --- campaign rows ---------------------------------------------------------------------------


def _columns(n: int) -> tuple[str, ...]:
    head = ("scenario", "hmd_m", "hmd_time_s", "hmd_sampled_m", "hmd_violation",
            "hmd_violation_sampled", "pairs_under_2000ft", "pairs_under_500ft", "max_radius_m",
            "excursion", "timeout", "n_arrived", "last_end_s", "extra_mean_m", "extra_std_m")
    per = ("origin", "destination", "arrived", "flight_time_s", "extra_m", "cpa_m", "cpa_time_s",
           "cpa_other")
    return head + tuple(f"v{i}_{p}" for i in range(n) for p in per)


def columns_of(n_aircraft: int, kind: FlightKind) -> tuple[str, ...]:
    """A campaign row's columns: the metrics (per aircraft ``v0_…``), the kind's, the timeout
    chain's kind (:mod:`aamverify.flight.chains`)."""
    return _columns(n_aircraft) + kind.extra_columns + ("chain",)


def metrics_row(scenario_id: int, scenario: Scenario, m: ScenarioMetrics) -> tuple:
    """The metrics part of a row (in :func:`columns_of` order)."""
    row: list = [scenario_id, m.hmd_m, m.hmd_time_s, m.hmd_sampled_m, int(m.hmd_violation),
                 int(m.hmd_violation_sampled), m.pairs_under_astm, m.pairs_under_nmac,
                 m.max_radius_m, int(m.excursion), int(m.timeout), int(m.arrived.sum()),
                 float(m.flight_time_s.max()), m.extra_mean_m, m.extra_std_m]
    for i, mission in enumerate(scenario.missions):
        c = m.cpa[i]
        row += [mission.origin, mission.destination, int(m.arrived[i]),
                float(m.flight_time_s[i]), float(m.extra_m[i]), c.distance_m, c.time_s, c.other]
    return tuple(row)


def row_of(flight: Flight) -> tuple:
    """A flight's campaign row (in ``flight.setup.columns`` order)."""
    mp = flight.setup.metrics
    return (metrics_row(flight.case.scenario, flight.scenario, flight.metrics)
            + flight.setup.flight_kind.extra_row(flight) + _coordination_row(flight)
            + (classify_chain(flight.trajectory, mp.excursion_radius_m, mp.centre),))


def _coordination_row(f: Flight) -> tuple:
    if f.mapping is None or f.events is None:
        return ()
    kinds = [e.kind for e in f.events]
    return (int(f.mapping.ok), f.mapping.violation or "", kinds.count("hold"),
            kinds.count("forced"), kinds.count("reorder"))


def scenario_row(setup: FlightSetup, scenario_id: int) -> tuple:
    """The campaign row of one scenario of any set."""
    return row_of(fly_scenario(setup, scenario_id))


def _recovery_row(f: Flight) -> tuple:
    assert f.recovery is not None
    res = f.recovery.resumes.sum(axis=0)
    return (int(f.recovery.deviated.sum()), int(res[0]), int(res[1]), int(res[2]),
            f.recovery.track_error_m)


def _cells_row(f: Flight) -> tuple:
    assert f.cells is not None and f.contract_excess is not None
    return (f.status, f.cells.track_error_m, float(f.contract_excess.max()))


def _describe_daa(s: FlightSetup) -> str:
    return "daa" if s.guidance == Guidance.DAA else "direct (no DAA)"


def _describe_recovery(s: FlightSetup) -> str:
    r = s.rules
    assert r is not None
    fail = ("" if math.isinf(r.central_failure_s)
            else f", central failure at {r.central_failure_s:g} s")
    return (f"daa recovery: strategic plans with DAA, intruder at {r.appear_time_s:g} s, alerts "
            f"obeyed {r.obey}{fail}")


def _describe_cells(s: FlightSetup) -> str:
    if s.method == "strategic":
        return "strategic plans flown cell to cell"
    name = s.protocol.name if s.protocol else "?"
    return f"collaborative ({name} protocol) flown cell to cell"


KINDS: dict[str, FlightKind] = {k.name: k for k in (
    FlightKind(
        "daa", "DAA uniform sets",
        matches=lambda spec, fam: spec.method == "daa" and isinstance(fam, UniformFamily),
        make_setup=_daa_setup, vocabulary=lambda fam: DAA, fly=_fly_daa,
        extra_columns=(), extra_row=lambda f: (), describe=_describe_daa,
        mutants=(NO_RESOLUTIONS,), source_kind="fuzz-case", what="fuzz case",
        aircraft_key="aircraft", noise_seed_json="always", min_flying=2,
        flies="2 or more of its aircraft"),
    FlightKind(
        "daa-recovery", "DAA recovery sets",
        matches=lambda spec, fam: spec.method == "daa" and isinstance(fam, RecoveryFamily),
        make_setup=_recovery_setup, vocabulary=lambda fam: RECOVERY, fly=_fly_recovery,
        extra_columns=("regulars_deviated", "resumes_criterion1", "resumes_criterion2",
                       "resumes_criterion3", "track_error_m"),
        extra_row=_recovery_row, describe=_describe_recovery, mutants=(NO_RESOLUTIONS,),
        source_kind="rec-case", what="recovery case", aircraft_key="regulars",
        noise_seed_json="nonzero", fixed_intruder=True,
        flies="the intruder and 1 or more of its regulars", late_appearance=True),
    FlightKind(
        "cells", "cell sets",
        matches=lambda spec, fam: spec.method in ("strategic", "collaborative"),
        make_setup=_cells_setup,
        vocabulary=lambda fam: CELLS_WITH_INTRUDER if isinstance(fam, RecoveryFamily)
        else CELLS,
        fly=_fly_cells, extra_columns=("status", "track_error_m", "contract_excess_m"),
        extra_row=_cells_row, describe=_describe_cells,
        properties=(*_DAA_PROPERTIES, "cell"), source_kind="cell-case", what="cell case",
        daa_file=False),
)}
"""Every kind of set, by name."""
