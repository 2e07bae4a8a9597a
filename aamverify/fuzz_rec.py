"""Falsification of the DAA recovery sets (``daa_rec0.66nmi``, ``daa_rec1.00nmi``): perturbed
recovery flights of :mod:`aamverify.sim_rec` and their margins.

A *recovery case* is a scenario of a ``daa_rec*`` set, the regulars of it that fly (at least
one; the intruder always flies, it is what the set is about; the shrinker drops the regulars it
can) and the perturbations of :data:`REC_PERTURBATIONS`, each within a documented range whose
zero point is the paper's scenario: the intruder's appearance time (paper: 30 s) and the
decision period (1 s). With no value given, a perturbation takes the model file's own value
(``[intruder] appear_time_s``, ``[simulation] decision_period_s``), so a case without values is
the campaign's flight of that scenario, bit for bit. Margins are those of
:mod:`aamverify.fuzz` (negative exactly when violated).

The regulars fly their proved strategic plans from t = 0 and the recovery kernel has no
perturbation inputs of its own (departure delays, speed and heading errors, wind, sensor noise
are the ``daa_u`` and cell sets' vocabulary): a plan flown late is the cell sets' question.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass, field, replace
from typing import Any

from aamverify.errors import InputError
from aamverify.fuzz import Outcome, PerturbationSpec, outcome_of, perturbation_values
from aamverify.model import Model

__all__ = [
    "REC_PERTURBATIONS",
    "REC_PROPERTIES",
    "RecCase",
    "evaluate_rec",
    "fly_rec_case",
    "is_rec_case",
    "rec_case_strategy",
    "rec_family",
]

REC_PROPERTIES = ("hmd", "nmac", "timeout", "excursion")

REC_PERTURBATIONS: dict[str, PerturbationSpec] = {s.name: s for s in (
    PerturbationSpec("appear_time_s", "s", 0.0, 300.0, 30.0, False,
                     "the intruder's appearance time (rounded up to a decision instant); "
                     "to 300 s, while the regulars are still flying, leaving the intruder's "
                     "longest mission (4 cells, 360 s) ample time before the 1000 s timeout"),
    PerturbationSpec("decision_period_s", "s", 0.5, 2.0, 1.0, False,
                     "decision period Δt (capture radius v·Δt follows)"),
)}


@dataclass(frozen=True)
class RecCase:
    """One perturbed recovery scenario (JSON-able): the regulars that fly (indices among the
    scenario's regulars) and the perturbation values."""

    set_name: str
    scenario: int
    regulars: tuple[int, ...]
    values: dict[str, float] = field(default_factory=dict)

    def to_json(self) -> dict[str, Any]:
        return {"set_name": self.set_name, "scenario": self.scenario,
                "regulars": list(self.regulars), "values": dict(self.values)}

    @staticmethod
    def from_json(d: dict[str, Any]) -> RecCase:
        try:
            values = {str(k): float(v) for k, v in d.get("values", {}).items()}
        except (TypeError, ValueError):
            raise InputError(f"recovery case values {d.get('values')!r}: allowed numbers "
                             f"for {', '.join(REC_PERTURBATIONS)}") from None
        unknown = sorted(set(values) - set(REC_PERTURBATIONS))
        if unknown:
            raise InputError(f"recovery case: unknown perturbation {unknown[0]!r}: allowed "
                             f"{', '.join(REC_PERTURBATIONS)}")
        return RecCase(str(d["set_name"]), int(d["scenario"]),
                       tuple(int(i) for i in d["regulars"]), values)

    @property
    def aircraft(self) -> tuple[int, ...]:
        """The flying aircraft's ids in the scenario (the regulars, then the intruder)."""
        return (*self.regulars, -1)


def rec_family(model: Model, set_name: str):
    """The family of a ``daa_rec*`` set; InputError naming the recovery sets otherwise."""
    return _setup(model, set_name, None, None).family


@functools.lru_cache(maxsize=16)
def _setup(model: Model, set_name: str, decision_period_s: float | None, mutant: str | None):
    from aamverify.campaign import daa_rec_setup

    setup = daa_rec_setup(model, set_name)
    if decision_period_s is not None and decision_period_s != setup.flight.decision_period_s:
        fp = replace(setup.flight, decision_period_s=decision_period_s,
                     capture_radius_m=setup.flight.speed_mps * decision_period_s)
        setup = replace(setup, flight=fp)
    if mutant == "no-resolutions":
        from aamverify.daa.params import P_DTHR

        assert setup.daa_params is not None
        p = setup.daa_params.copy()
        p[P_DTHR] = 1e-3  # a well-clear of 1 mm: never an alert, so never a resolution
        setup = replace(setup, daa_params=p)
    elif mutant is not None:
        raise InputError(f"mutant {mutant!r}: allowed no-resolutions")
    return setup


@functools.lru_cache(maxsize=4096)
def _schedules(model: Model, set_name: str, scenario: int):
    from aamverify.cell_guidance import recovery_schedules

    setup = _setup(model, set_name, None, None)
    fam = setup.family
    fam.check_id(scenario)
    cell_time = fam.lattice.spacing / setup.flight.speed_mps  # as the campaign's
    return fam.unrank(scenario), recovery_schedules(fam, scenario, cell_time)


def fly_rec_case(model: Model, case: RecCase, mutant: str | None = None):
    """``(setup, scenario, flight, metrics)`` of a recovery case."""
    from aamverify.sim_rec import RecoveryRules, fly_recovery, measure_recovery

    dt = case.values.get("decision_period_s")
    setup = _setup(model, case.set_name, dt, mutant)
    scenario, schedules = _schedules(model, case.set_name, case.scenario)
    n_reg = len(schedules)
    if not case.regulars or any(not 0 <= i < n_reg for i in case.regulars) or (
            len(set(case.regulars)) != len(case.regulars)):
        raise InputError(f"recovery case regulars {list(case.regulars)}: allowed distinct "
                         f"indices 0..{n_reg - 1}, at least one")
    assert setup.rules is not None and setup.daa_params is not None
    rules = setup.rules
    if "appear_time_s" in case.values:
        rules = RecoveryRules(float(case.values["appear_time_s"]), rules.obey,
                              rules.central_failure_s)
    c = setup.family.lattice.centroids
    intruder = scenario.missions[-1]
    flight = fly_recovery(setup.family.lattice, tuple(schedules[i] for i in case.regulars),
                          (c[intruder.origin], c[intruder.destination]), setup.flight,
                          setup.daa_params, rules)
    return setup, scenario, flight, measure_recovery(flight, setup.metrics)


def evaluate_rec(model: Model, case: RecCase, mutant: str | None = None) -> Outcome:
    """Fly and measure a recovery case; every property's margin (negative = violated)."""
    setup, _, flight, m = fly_rec_case(model, case, mutant)
    return outcome_of(setup, flight.trajectory, m)


def rec_case_strategy(set_name: str, n_scenarios: int, n_regulars: int,
                      ranges: dict[str, tuple[float, float]],
                      scenarios: tuple[int, ...] | None = None):
    """Recovery cases of a set: a scenario id (shrinks toward 0, or the first of
    ``scenarios``), at least one of its regulars (shrinks toward fewer), then each perturbation
    within ``ranges`` as an offset from its zero point (shrinks toward the paper's value, or the
    range's nearest end)."""
    from hypothesis import strategies as st

    ids = st.integers(0, n_scenarios - 1) if not scenarios else st.sampled_from(scenarios)

    def value(name: str):
        spec = REC_PERTURBATIONS[name]
        return perturbation_values(spec, *ranges.get(name, (spec.zero, spec.zero)))

    @st.composite
    def draw_case(draw) -> RecCase:
        sid = draw(ids)
        regs = tuple(sorted(draw(st.lists(st.integers(0, n_regulars - 1), min_size=1,
                                          max_size=n_regulars, unique=True))))
        values = {name: float(draw(value(name))) for name in REC_PERTURBATIONS}
        return RecCase(set_name, sid, regs, values)

    return draw_case()


def is_rec_case(d: object) -> bool:
    """A JSON case object of a recovery case (it names its regulars)."""
    return isinstance(d, dict) and "regulars" in d
