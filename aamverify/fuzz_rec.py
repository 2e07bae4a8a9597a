"""Falsification of the DAA recovery sets (``daa_rec0.66nmi``, ``daa_rec1.00nmi``): perturbed
recovery flights of :mod:`aamverify.sim_rec` and their margins.

A *recovery case* is a scenario of a ``daa_rec*`` set, the regulars of it that fly (at least
one; the intruder always flies, it is what the set is about; the shrinker drops the regulars it
can) and the perturbations of :data:`REC_PERTURBATIONS`, each within a documented range whose
zero point is the paper's scenario: the intruder's appearance time (paper: 30 s), the decision
period (1 s), and those of the ``daa_u`` sets (:data:`aamverify.fuzz.PERTURBATIONS`, the same
ranges): a departure delay per regular (its whole plan flown late; the intruder's departure is
its appearance time), an airspeed error and an initial heading error per flying aircraft (the
regulars, then the intruder), sensor noise on what the DAA sees (seeded) and a constant wind.
With no value given, a perturbation takes its zero point (the appearance time and decision
period the model file's own), so a case without values is the campaign's flight of that
scenario, bit for bit.

Margins are those of :mod:`aamverify.fuzz` (negative exactly when violated), except that a pair
already within the ``hmd`` (or ``nmac``) threshold at the first instant both are present — an
intruder appearing on a regular, or a late regular on anyone — counts its separation only from
its first separation beyond that threshold: the case is reported as *appeared in conflict*
(``Outcome.appeared_in_conflict``), not as a violation of the loop (docs/sim.md, "An intruder
appearing on a regular").
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from aamverify.errors import InputError
from aamverify.fuzz import (
    PERTURBATIONS,
    Outcome,
    PerturbationSpec,
    outcome_of,
    perturbation_values,
    values_from_json,
    wind_vector,
)
from aamverify.model import Model
from aamverify.sim import Perturbation

__all__ = [
    "PER_REGULAR",
    "REC_PERTURBATIONS",
    "REC_PROPERTIES",
    "RecCase",
    "appeared_in_conflict",
    "evaluate_rec",
    "fly_rec_case",
    "is_rec_case",
    "rec_case_strategy",
    "rec_family",
]

REC_PROPERTIES = ("hmd", "nmac", "timeout", "excursion")

#: The per-aircraft perturbations that only the regulars have (one value per flying regular;
#: the others have one per flying aircraft, the intruder last).
PER_REGULAR = frozenset({"delay_s"})

REC_PERTURBATIONS: dict[str, PerturbationSpec] = {s.name: s for s in (
    PerturbationSpec("appear_time_s", "s", 0.0, 300.0, 30.0, False,
                     "the intruder's appearance time (rounded up to a decision instant); "
                     "to 300 s, while the regulars are still flying, leaving the intruder's "
                     "longest mission (4 cells, 360 s) ample time before the 1000 s timeout"),
    PerturbationSpec("decision_period_s", "s", 0.5, 2.0, 1.0, False,
                     "decision period Δt (capture radius v·Δt follows)"),
    replace(PERTURBATIONS["delay_s"],
            doc="departure delay of a regular: it flies its whole plan this much later "
                "(rounded up to a decision instant; absent before)"),
    replace(PERTURBATIONS["speed_error_mps"],
            doc="airspeed error (±10 % of 44.4 m/s), per aircraft: a regular on plan runs "
                "ahead of or behind its schedule"),
    PERTURBATIONS["heading_error_deg"],
    PERTURBATIONS["position_noise_m"],
    PERTURBATIONS["velocity_noise_mps"],
    PERTURBATIONS["wind_speed_mps"],
    PERTURBATIONS["wind_from_deg"],
)}


@dataclass(frozen=True)
class RecCase:
    """One perturbed recovery scenario (JSON-able): the regulars that fly (indices among the
    scenario's regulars), the perturbation values (a tuple per flying regular for
    :data:`PER_REGULAR`, per flying aircraft — regulars, then the intruder — for the other
    per-aircraft ones) and the sensor noise's seed."""

    set_name: str
    scenario: int
    regulars: tuple[int, ...]
    values: dict[str, Any] = field(default_factory=dict)
    noise_seed: int = 0

    def to_json(self) -> dict[str, Any]:
        d: dict[str, Any] = {"set_name": self.set_name, "scenario": self.scenario,
                             "regulars": list(self.regulars),
                             "values": {k: list(v) if isinstance(v, tuple) else v
                                        for k, v in self.values.items()}}
        if self.noise_seed:
            d["noise_seed"] = self.noise_seed
        return d

    @staticmethod
    def from_json(d: dict[str, Any]) -> RecCase:
        values = values_from_json(d.get("values", {}), REC_PERTURBATIONS, "recovery case")
        try:
            seed = int(d.get("noise_seed", 0))
        except (TypeError, ValueError):
            seed = -1
        if not 0 <= seed < 2**32:
            raise InputError(f"recovery case noise_seed {d.get('noise_seed')!r}: allowed an "
                             "integer 0 … 2**32 − 1")
        return RecCase(str(d["set_name"]), int(d["scenario"]),
                       tuple(int(i) for i in d["regulars"]), values, seed)

    @property
    def aircraft(self) -> tuple[int, ...]:
        """The flying aircraft's ids in the scenario (the regulars, then the intruder)."""
        return (*self.regulars, -1)

    def value(self, name: str) -> Any:
        """A perturbation's value (its zero point when not given)."""
        spec = REC_PERTURBATIONS[name]
        v = self.values.get(name)
        if v is not None:
            return v
        if not spec.per_aircraft:
            return spec.zero
        return (spec.zero,) * (len(self.regulars) + (name not in PER_REGULAR))


def perturbation_of(case: RecCase) -> Perturbation:
    """The recovery kernel's :class:`Perturbation` of a case (degrees to radians, the wind
    from its speed and direction; the intruder's delay 0); InputError when a per-aircraft
    value has the wrong length."""
    nr = len(case.regulars)
    for name, spec in REC_PERTURBATIONS.items():
        if spec.per_aircraft:
            want = nr + (name not in PER_REGULAR)
            got = len(case.value(name))
            if got != want:
                who = "flying regular" if name in PER_REGULAR else "flying aircraft"
                raise InputError(f"recovery case {name}: {got} values: allowed one per "
                                 f"{who} ({want})")
    n = nr + 1
    return Perturbation(
        delay_s=(*(float(v) for v in case.value("delay_s")), 0.0),
        speed_error_mps=tuple(float(v) for v in case.value("speed_error_mps")),
        heading_error_rad=tuple(math.radians(float(v)) for v in case.value("heading_error_deg")),
        position_noise_m=(float(case.value("position_noise_m")),) * n,
        velocity_noise_mps=(float(case.value("velocity_noise_mps")),) * n,
        wind_mps=wind_vector(case.value("wind_speed_mps"), case.value("wind_from_deg")),
        noise_seed=case.noise_seed)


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
                          setup.daa_params, rules, perturbation_of(case))
    return setup, scenario, flight, measure_recovery(flight, setup.metrics)


def appeared_in_conflict(traj, pair_min: np.ndarray, threshold_m: float, substeps: int
                         ) -> tuple[np.ndarray, tuple[tuple[int, int, float, float], ...]]:
    """Each pair's separation as a property counts it (``(n, n)``, from ``pair_min``), and the
    pairs that *appeared in conflict*: within ``threshold_m`` at the first instant both were
    present. Such a pair's separation counts only once it has first separated beyond the
    threshold and then stopped opening: its closest re-approach after that (exact between the
    ``substeps`` points as the metrics' minimum is; +inf if it never separates, or separates
    and keeps opening until one of them leaves); each is reported as
    ``(i, j, separation on appearance, closest before separating)``."""
    n = traj.n_aircraft
    counted = pair_min.copy()
    start, end = traj.start_step, traj.end_step
    found = []
    xy = None
    m = substeps
    for i in range(n):
        for j in range(i + 1, n):
            k0 = int(max(start[i], start[j]))
            if k0 > min(end[i], end[j]):
                continue
            d0 = float(np.hypot(*(traj.state[k0, i, :2] - traj.state[k0, j, :2])))
            if not d0 < threshold_m:
                continue
            if xy is None:
                xy = traj.dense(m)[1]
            q1 = int(min(end[i], end[j], traj.turn.shape[0])) * m
            rel = xy[k0 * m: q1 + 1, i] - xy[k0 * m: q1 + 1, j]
            dist = np.hypot(rel[:, 0], rel[:, 1])
            seg = _segment_minima(rel)  # seg[q]: exact minimum between points q and q + 1
            out = np.flatnonzero(dist >= threshold_m)
            if out.size == 0:
                closest, after = float(min(dist.min(), seg.min(initial=math.inf))), math.inf
            else:
                q = int(out[0])  # the first separation beyond the threshold
                closest = float(min(dist[: q + 1].min(), seg[:q].min(initial=math.inf)))
                # then the closest re-approach: from where the separation stops growing on
                # (+inf if it grows until one of them leaves)
                closing = np.flatnonzero(np.diff(dist[q:]) < 0)
                after = math.inf
                if closing.size:
                    r = q + int(closing[0])
                    after = float(min(dist[r:].min(), seg[r:].min(initial=math.inf)))
            counted[i, j] = counted[j, i] = after
            found.append((i, j, d0, closest))
    return counted, tuple(found)


def _segment_minima(rel: np.ndarray) -> np.ndarray:
    """The minimum of ``|rel|`` on each piece between consecutive points of a relative
    position ``(m, 2)``, joined linearly (as :mod:`aamverify.metrics` joins them)."""
    a, b = rel[:-1], rel[1:]
    dv = b - a
    dd = (dv * dv).sum(axis=1)
    with np.errstate(invalid="ignore", divide="ignore"):
        s = np.where(dd > 0, np.clip(-(a * dv).sum(axis=1) / dd, 0.0, 1.0), 0.0)
    p = a + s[:, None] * dv
    return np.hypot(p[:, 0], p[:, 1])


def evaluate_rec(model: Model, case: RecCase, mutant: str | None = None) -> Outcome:
    """Fly and measure a recovery case; every property's margin (negative = violated), the
    separation margins counted past any pair's appearance in conflict (module docstring)."""
    setup, _, flight, m = fly_rec_case(model, case, mutant)
    out = outcome_of(setup, flight.trajectory, m)
    mp = setup.metrics
    margins = dict(out.margins)
    conflicts = {}
    for prop, thr in (("hmd", mp.hmd_violation_m), ("nmac", mp.nmac_m)):
        counted, found = appeared_in_conflict(flight.trajectory, m.pair_min_m, thr,
                                              mp.substeps)
        if found:
            iu = np.triu_indices(flight.trajectory.n_aircraft, 1)
            sep = float(counted[iu].min())
            margins[prop] = (sep if math.isfinite(sep) else 1e9) - thr
            conflicts[prop] = found
    if not conflicts:
        return out
    return replace(out, margins=margins, appeared_in_conflict=conflicts)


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
        values: dict[str, Any] = {}
        for name, spec in REC_PERTURBATIONS.items():
            if spec.per_aircraft:
                k = len(regs) + (name not in PER_REGULAR)
                values[name] = tuple(float(draw(value(name))) for _ in range(k))
            else:
                values[name] = float(draw(value(name)))
        noisy = values["position_noise_m"] > 0 or values["velocity_noise_mps"] > 0
        seed = draw(st.integers(0, 2**32 - 1)) if noisy else 0
        return RecCase(set_name, sid, regs, values, seed)

    return draw_case()


def is_rec_case(d: object) -> bool:
    """A JSON case object of a recovery case (it names its regulars)."""
    return isinstance(d, dict) and "regulars" in d
