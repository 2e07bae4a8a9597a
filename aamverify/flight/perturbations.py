"""The perturbation vocabulary: every way a case may depart from the paper's scenario, with its
documented range and zero point (the paper's value), per kind of flight.

A vocabulary is a mapping from a name to its :class:`PerturbationSpec`; each kind of flight
(:mod:`aamverify.flight.kinds`) names its own: :data:`DAA` (the ``daa_u`` sets),
:data:`RECOVERY` (``daa_rec``: the intruder's appearance and a delay per *regular*),
:data:`CELLS` and :data:`CELLS_WITH_INTRUDER` (the cell methods flown, the latter with the
intruder's appearance time, which changes the Collaborative play). Values are read from JSON
once, here (:func:`values_from_json`), and turned into the simulator's
:class:`~aamverify.flight.kinematics.Perturbation` once, here (:func:`to_perturbation`).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, replace
from typing import Any

from aamverify.errors import InputError
from aamverify.flight.kinematics import Perturbation

__all__ = [
    "CELLS",
    "CELLS_WITH_INTRUDER",
    "DAA",
    "RECOVERY",
    "PerturbationSpec",
    "Vocabulary",
    "check_lengths",
    "to_perturbation",
    "values_from_json",
    "wind_vector",
]


@dataclass(frozen=True)
class PerturbationSpec:
    """One perturbation: its documented range, the paper's value, whether it is per aircraft
    (``per_regular``: one value per flying regular, the intruder's fixed at zero)."""

    name: str
    unit: str
    lo: float
    hi: float
    zero: float
    per_aircraft: bool
    doc: str
    per_regular: bool = False


Vocabulary = Mapping[str, PerturbationSpec]


def _vocab(*specs: PerturbationSpec) -> dict[str, PerturbationSpec]:
    return {s.name: s for s in specs}


DAA: dict[str, PerturbationSpec] = _vocab(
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
)
"""The ``daa_u`` sets' vocabulary."""

_APPEAR = PerturbationSpec(
    "appear_time_s", "s", 0.0, 300.0, 30.0, False,
    "the intruder's appearance time (rounded up to a decision instant); to 300 s, while the "
    "regulars are still flying, leaving the intruder's longest mission (4 cells, 360 s) ample "
    "time before the 1000 s timeout")

RECOVERY: dict[str, PerturbationSpec] = _vocab(
    _APPEAR,
    DAA["decision_period_s"],
    replace(DAA["delay_s"], per_regular=True,
            doc="departure delay of a regular: it flies its whole plan this much later "
                "(rounded up to a decision instant; absent before)"),
    replace(DAA["speed_error_mps"],
            doc="airspeed error (±10 % of 44.4 m/s), per aircraft: a regular on plan runs "
                "ahead of or behind its schedule"),
    DAA["heading_error_deg"],
    DAA["position_noise_m"],
    DAA["velocity_noise_mps"],
    DAA["wind_speed_mps"],
    DAA["wind_from_deg"],
)
"""The ``daa_rec`` sets' vocabulary: the intruder's appearance time and decision period, then
the ``daa_u`` ones (a delay per regular: the intruder's departure is its appearance)."""

CELLS: dict[str, PerturbationSpec] = _vocab(
    replace(DAA["delay_s"],
            doc="departure delay: the aircraft flies its whole schedule this much later"),
    replace(DAA["speed_error_mps"],
            doc="airspeed error (±10 % of 44.4 m/s): ahead of or behind its schedule"),
    DAA["heading_error_deg"],
    DAA["wind_speed_mps"],
    DAA["wind_from_deg"],
    replace(DAA["decision_period_s"],
            doc="decision period Δt of the tracker (capture radius v·Δt follows); the "
                "schedule is the method's, unchanged"),
)
"""The cell methods' vocabulary (their flights have no DAA, so no sensor noise)."""

CELLS_WITH_INTRUDER: dict[str, PerturbationSpec] = {
    "appear_time_s": replace(
        _APPEAR,
        doc="the intruder's appearance time (its retries every 40 s after it, as the protocol "
            "file says): the play negotiates its cells from then on; an attempt exactly on a "
            "cell boundary (t = 0 …) is played with the regulars' moves, any other between "
            "them"),
    **CELLS}
"""A Collaborative set with an intruder (``collab_rec``): the cell perturbations and the
intruder's appearance time, which changes the play itself."""


def wind_vector(speed_mps: float, from_deg: float) -> tuple[float, float]:
    """The wind (m/s East, North) of a speed blowing from a direction (clockwise from
    North); ``(0, 0)`` for no speed."""
    ws, wf = float(speed_mps), math.radians(float(from_deg))
    return (-ws * math.sin(wf), -ws * math.cos(wf)) if ws > 0 else (0.0, 0.0)


def values_from_json(raw: object, vocabulary: Vocabulary, what: str) -> dict[str, Any]:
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


def check_lengths(values: Mapping[str, Any], vocabulary: Vocabulary, n_flying: int,
                  n_regulars: int, what: str) -> None:
    """One InputError for a per-aircraft value that is not one per flying aircraft (one per
    flying regular for a ``per_regular`` one)."""
    for name, spec in vocabulary.items():
        v = values.get(name)
        if v is None or not spec.per_aircraft:
            continue
        want = n_regulars if spec.per_regular else n_flying
        if len(v) != want:
            who = "flying regular" if spec.per_regular else "flying aircraft"
            raise InputError(f"{what} {name}: {len(v)} values: allowed one per {who} ({want})")


def to_perturbation(values: Mapping[str, Any], vocabulary: Vocabulary, n: int,
                    noise_seed: int) -> Perturbation:
    """The simulator's :class:`Perturbation` of a case's values over ``n`` flying aircraft
    (degrees to radians, the wind from its speed and direction, a ``per_regular`` value
    padded with the intruder's zero); a name the vocabulary has not stays the simulator's
    default."""

    def value(name: str) -> Any:
        spec = vocabulary[name]
        v = values.get(name)
        if v is not None:
            return v
        return (spec.zero,) * n if spec.per_aircraft else spec.zero

    def per(name: str, convert=float) -> tuple[float, ...]:
        v = tuple(convert(float(x)) for x in value(name))
        return v + (0.0,) * (n - len(v)) if vocabulary[name].per_regular else v

    fields: dict[str, Any] = {
        "delay_s": per("delay_s"),
        "speed_error_mps": per("speed_error_mps"),
        "heading_error_rad": per("heading_error_deg", math.radians),
        "wind_mps": wind_vector(value("wind_speed_mps"), value("wind_from_deg")),
    }
    if "position_noise_m" in vocabulary:
        fields["position_noise_m"] = (float(value("position_noise_m")),) * n
        fields["velocity_noise_mps"] = (float(value("velocity_noise_mps")),) * n
        fields["noise_seed"] = noise_seed
    return Perturbation(**fields)
