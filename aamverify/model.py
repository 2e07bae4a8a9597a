"""The declarative model: a model file (TOML) loaded and validated into frozen dataclasses.

A model file holds every parameter of one study; the paper's is ``models/paper.toml`` and a user
studies a variant by copying it and editing the copy. The rules a value must obey (type, range,
choices, unit) live in each dataclass field's ``metadata`` and one generic validator walks
``dataclasses.fields``, so the schema is stated once and every bad input gets one message naming
the file, the ``[table] key``, the value and what is allowed. Units in files are the ones named in
their keys (nmi, ft, deg); the properties here convert to SI (m, s, rad).
"""

from __future__ import annotations

import dataclasses
import json
import math
import os
import re
import tomllib
import types
import typing
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, TypeVar

from aamverify.errors import InputError

__all__ = [
    "DEFAULT_ANCHOR",
    "DEFAULT_MODEL",
    "FT_M",
    "MODELS_ENV",
    "NMI_M",
    "Aircraft",
    "Airspace",
    "Coordination",
    "Daa",
    "Intruder",
    "Model",
    "ScenarioSet",
    "Simulation",
    "default_models_dir",
    "load_model",
    "parse_model",
]

NMI_M = 1852.0
"""Metres in one nautical mile (exact)."""
FT_M = 0.3048
"""Metres in one foot (exact)."""
MODELS_ENV = "AAMVERIFY_MODELS"
"""Environment variable naming the models folder, overriding the packaged one."""
DEFAULT_MODEL = "paper.toml"
"""The model file loaded when none is named."""
DEFAULT_ANCHOR = (47.6, -122.3)
"""Latitude and longitude (deg, WGS 84) of the centre cell when a model file names none: an
arbitrary point (the paper gives none), documented."""

_T = TypeVar("_T")


def _rule(
    unit: str = "",
    *,
    gt: float | None = None,
    ge: float | None = None,
    lt: float | None = None,
    le: float | None = None,
    choices: tuple[str, ...] | None = None,
    length: int | None = None,
    min_length: int | None = None,
    distinct: bool = False,
    optional: bool = False,
    default: float | None = None,
) -> Any:
    """A dataclass field whose metadata states what the validator allows for it; ``optional``
    fields default to None, or to ``default`` when one is given (a key a model file may
    omit)."""
    md: dict[str, Any] = {"unit": unit}
    if gt is not None or ge is not None:
        md["min"] = gt if gt is not None else ge
        md["min_exclusive"] = gt is not None
    if lt is not None or le is not None:
        md["max"] = lt if lt is not None else le
        md["max_exclusive"] = lt is not None
    if choices is not None:
        md["choices"] = choices
    if length is not None:
        md["length"] = length
    if min_length is not None:
        md["min_length"] = min_length
    if distinct:
        md["distinct"] = True
    if default is not None:
        return field(default=default, metadata=md)
    if optional:
        return field(default=None, metadata=md)
    return field(metadata=md)


# --------------------------------------------------------------------------------------------
# The schema: one frozen dataclass per table.


@dataclass(frozen=True)
class Airspace:
    """The hexagonal-cell lattice and the disc beyond which an aircraft has left the airspace."""

    radius: int = _rule("rings", ge=1, le=6)
    cell_spacing_m: float = _rule("m", gt=0)
    excursion_factor: float = _rule("cell spacings", gt=0, le=10)
    min_mission_distance: int = _rule("cells of hex distance", ge=1)
    anchor_lat_deg: float = _rule("deg", ge=-89, le=89, default=DEFAULT_ANCHOR[0])
    anchor_lon_deg: float = _rule("deg", ge=-180, le=180, default=DEFAULT_ANCHOR[1])

    @property
    def excursion_radius_m(self) -> float:
        """Radius of the excursion disc about the centre (2.6 x 4000 m = 10,400 m in the paper)."""
        return self.excursion_factor * self.cell_spacing_m

    @property
    def anchor(self) -> tuple[float, float]:
        """``(latitude, longitude)`` in degrees of the centre cell's centroid: the geodetic
        anchor every export maps the plane about (:mod:`aamverify.exchange.formats`)."""
        return (self.anchor_lat_deg, self.anchor_lon_deg)


@dataclass(frozen=True)
class Aircraft:
    """The aircraft of every scenario: how many, how fast, how sharply they turn."""

    count: int = _rule("aircraft", ge=1, le=8)
    ground_speed_mps: float = _rule("m/s", gt=0, le=200)
    turn_rate_deg_s: float = _rule("deg/s", gt=0, le=90)

    @property
    def turn_rate_rad_s(self) -> float:
        """Turn rate limit in rad/s."""
        return math.radians(self.turn_rate_deg_s)

    @property
    def turn_radius_m(self) -> float:
        """Radius of a turn at the rate limit (about 391 m in the paper)."""
        return self.ground_speed_mps / self.turn_rate_rad_s


@dataclass(frozen=True)
class Simulation:
    """Clocks of the continuous simulator."""

    sample_period_s: float = _rule("s", gt=0)
    decision_period_s: float = _rule("s", gt=0)
    timeout_s: float = _rule("s", gt=0)


@dataclass(frozen=True)
class Daa:
    """DAIDALUS-compatible DAA parameters (DO-365B Phase I, horizontal plane); see docs/daa.md."""

    dthr_nmi: tuple[float, ...] = _rule("nmi", gt=0, le=5, min_length=1, distinct=True)
    tthr_s: float = _rule("s", ge=0, le=300)
    lookahead_s: float = _rule("s", gt=0, le=3600)
    alert_time_level2_s: float = _rule("s", gt=0, le=3600)
    alert_time_level3_s: float = _rule("s", gt=0, le=3600)
    early_alert_time_level2_s: float = _rule("s", gt=0, le=3600)
    early_alert_time_level3_s: float = _rule("s", gt=0, le=3600)
    step_deg: float = _rule("deg", gt=0, le=30)
    recovery_stability_s: float = _rule("s", ge=0, le=60)
    nmac_ft: float = _rule("ft", gt=0, le=10000)
    hmd_violation_nmi: float = _rule("nmi", gt=0, le=5)
    astm_ft: float = _rule("ft", gt=0, le=10000)
    m_of_n: tuple[int, int] = _rule("counts", ge=1, le=20)
    persistence_s: float = _rule("s", ge=0, le=60)
    hysteresis_reset_s: float = _rule("s", ge=0, le=60)
    recovery_shrink_factor: float = _rule("fraction per round", gt=0, lt=1)
    bands_hysteresis: bool = _rule()
    bands_persistence: bool = _rule()
    preferred_direction_persistence_deg: float = _rule("deg", ge=0, le=180)

    @property
    def dthr_m(self) -> tuple[float, ...]:
        """The DTHR variants in metres (1222.32 m and 1852 m in the paper)."""
        return tuple(d * NMI_M for d in self.dthr_nmi)

    def dthr_or_default(self, dthr_nmi: float | None, what: str = "DTHR") -> float:
        """``check_dthr(dthr_nmi)``, or the model's first variant (0.66 nmi in the paper) when
        ``dthr_nmi`` is None."""
        return self.dthr_nmi[0] if dthr_nmi is None else self.check_dthr(dthr_nmi, what)

    def check_dthr(self, dthr_nmi: float, what: str = "DTHR") -> float:
        """``dthr_nmi`` if it is one of this model's DTHR variants, else one InputError naming
        ``what`` (e.g. ``"--dthr-nmi"``) and the variants. The one DTHR rule: every reader of a
        DTHR (the CLI flags, the DAA parameters, the campaigns) calls this."""
        if dthr_nmi in self.dthr_nmi:
            return float(dthr_nmi)
        allowed = ", ".join(f"{d:g}" for d in self.dthr_nmi)
        why = "is not allowed" if 0 < dthr_nmi <= 5 else "is out of range"
        raise InputError(f"{what} {dthr_nmi:g} {why}: allowed one of the model's [daa] "
                         f"dthr_nmi: {allowed} (nmi)")

    @property
    def nmac_m(self) -> float:
        """NMAC distance in metres."""
        return self.nmac_ft * FT_M

    @property
    def astm_m(self) -> float:
        """ASTM F3442 well-clear distance in metres."""
        return self.astm_ft * FT_M

    @property
    def hmd_violation_m(self) -> float:
        """HMD violation threshold in metres."""
        return self.hmd_violation_nmi * NMI_M


@dataclass(frozen=True)
class Intruder:
    """The 4th aircraft of the recovery sets, which disturbs the strategic plans."""

    appear_time_s: float = _rule("s", ge=0)
    retry_wait_s: float = _rule("s", ge=0)
    rule: str = _rule(choices=("opposite", "any-other-origin"))


@dataclass(frozen=True)
class ScenarioSet:
    """One scenario set of the paper (or a variant): its method, family and DAA variant."""

    name: str
    method: str = _rule(choices=("daa", "strategic", "collaborative"))
    family: str = _rule(choices=("uniform", "recovery"))
    description: str = _rule()
    dthr_nmi: float | None = _rule("nmi", gt=0, le=5, optional=True)
    paper_count: int | None = _rule("configurations", ge=0, optional=True)

    @property
    def dthr_m(self) -> float | None:
        """This set's DTHR in metres, or None when the set does not fly DAA."""
        return None if self.dthr_nmi is None else self.dthr_nmi * NMI_M


SEQUENCING = ("off", "priority")
RESOLUTIONS = ("daidalus", "priority", "yield")
SATURATED = ("hold", "free-band")
PRIORITY_KEYS = ("eta-at-departure", "id", "random-at-departure")
REORDER = ("on-arrival", "on-conflict")
ADMISSION = ("after-arrival", "on-reaching")
UNCLEARED_AT = ("outside", "anywhere")
RESOLUTION_SIDE = ("right", "toward-destination")
FREE_TRACK = ("hold", "toward-destination")


def _choice(choices: tuple[str, ...]) -> Any:
    """A ``[coordination]`` rule: one of ``choices``, the first by default (the paper's)."""
    return field(default=choices[0], metadata={"unit": "rule", "choices": choices})


@dataclass(frozen=True)
class Coordination:
    """The optional ``[coordination]`` table: coordination on top of DAA (docs/coordination.md).

    Every key is optional; the defaults are the paper's DAA, no coordination at all, so a model
    file without the table loads (and hashes) as before. ``reorder = "on-conflict"`` and
    ``admission = "on-reaching"`` are seeded faults (``models/mutants/coordination-*.toml``).
    """

    sequencing: str = _choice(SEQUENCING)
    resolutions: str = _choice(RESOLUTIONS)
    priority: str = _choice(PRIORITY_KEYS)
    reorder: str = _choice(REORDER)
    admission: str = _choice(ADMISSION)
    saturated: str = _choice(SATURATED)
    uncleared: str = _choice(UNCLEARED_AT)
    resolution_side: str = _choice(RESOLUTION_SIDE)
    free_track: str = _choice(FREE_TRACK)
    hold_radius_cells: float = _rule("cell spacings", gt=0, le=3, default=1.0)
    leader_stalls: int = _rule("forced manoeuvres", ge=0, le=20, default=2)
    reach_cells: int = _rule("cells", ge=1, le=20, default=6)
    last_resort_dthr: float = _rule("fraction of DTHR", gt=0, le=1, default=1.0)
    last_resort_alongside_deg: float = _rule("deg", gt=0, le=180, default=180.0)
    seed: int = _rule("seed", ge=0, default=0)

    @property
    def enabled(self) -> bool:
        """Whether any coordination flies (False: the paper's DAA)."""
        return self.sequencing != "off" or self.resolutions != "daidalus"


@dataclass(frozen=True)
class Model:
    """A whole validated model file. ``sets`` is an immutable name -> ScenarioSet mapping."""

    airspace: Airspace
    aircraft: Aircraft
    simulation: Simulation
    daa: Daa
    intruder: Intruder
    sets: Mapping[str, ScenarioSet]
    source: str = field(default="", compare=False)
    coordination: Coordination = field(default_factory=Coordination)
    base_source: str = field(default="", compare=False)  # the file it builds on, if any

    def __post_init__(self) -> None:
        object.__setattr__(self, "sets", types.MappingProxyType(dict(self.sets)))

    def __hash__(self) -> int:
        key: tuple[Any, ...] = (
            self.airspace,
            self.aircraft,
            self.simulation,
            self.daa,
            self.intruder,
            tuple(self.sets.items()),
        )
        if self.coordination != Coordination():  # no table hashes as before the table existed
            key += (self.coordination,)
        return hash(key)

    def __reduce__(self) -> tuple[Any, ...]:
        # A mappingproxy does not pickle; rebuild from a plain dict (for worker processes).
        return (
            Model,
            (
                self.airspace,
                self.aircraft,
                self.simulation,
                self.daa,
                self.intruder,
                dict(self.sets),
                self.source,
                self.coordination,
                self.base_source,
            ),
        )

    @property
    def cell_time_s(self) -> float:
        """Time to fly one cell spacing at ground speed, T = S / v (about 90.09 s in the paper)."""
        return self.airspace.cell_spacing_m / self.aircraft.ground_speed_mps

    def set(self, name: str) -> ScenarioSet:
        """The scenario set called ``name``; InputError listing the known names if none is."""
        try:
            return self.sets[name]
        except KeyError:
            known = ", ".join(self.sets)
            where = f"{self.source}: " if self.source else ""
            raise InputError(
                f"{where}unknown scenario set {_show(name)}: known sets are {known}"
            ) from None


_TABLES: dict[str, type] = {
    "airspace": Airspace,
    "aircraft": Aircraft,
    "simulation": Simulation,
    "daa": Daa,
    "intruder": Intruder,
}
#: Top-level keys of a file that builds on another (``model = "paper.toml"``): it takes every
#: table of that file and adds its own ``[coordination]``.
_DERIVED_KEYS = ("model", "coordination")
_SET_NAME = re.compile(r"[A-Za-z0-9][A-Za-z0-9_.\-]*")
_BARE_KEY = re.compile(r"[A-Za-z0-9_\-]+")


# --------------------------------------------------------------------------------------------
# Public API.


def default_models_dir() -> Path:
    """The models folder: $AAMVERIFY_MODELS, else the packaged ``aamverify/_models``, else the
    source checkout's ``models/``. InputError when none exists (or the variable names no folder).
    """
    env = os.environ.get(MODELS_ENV)
    if env:
        path = Path(env).expanduser()
        if not path.is_dir():
            raise InputError(f"{MODELS_ENV}={env}: no such models folder")
        return path
    package = Path(__file__).parent
    candidates = (package / "_models", package.parent / "models")
    for path in candidates:
        if path.is_dir():
            return path
    tried = ", ".join(str(p) for p in candidates)
    raise InputError(f"no models folder found: set {MODELS_ENV} (tried {tried})")


def load_model(path: str | Path | None = None) -> Model:
    """Load and validate a model file; None loads ``paper.toml`` from the models folder.

    Every problem (missing or unreadable file, TOML syntax, an unknown, missing, mistyped or
    out-of-range key, a broken cross-field rule) raises one InputError naming file, key and rule.
    """
    file = default_models_dir() / DEFAULT_MODEL if path is None else Path(path)
    return parse_model(_read_text(file), str(file))


def _read_text(file: Path) -> str:
    """A model file's text; one InputError naming the file for every way reading fails."""
    source = str(file)
    try:
        raw = file.read_bytes()
    except FileNotFoundError:
        raise InputError(f"{source}: no such model file") from None
    except IsADirectoryError:
        raise InputError(f"{source}: is a folder, not a model file") from None
    except OSError as exc:
        raise InputError(f"{source}: cannot read the model file ({exc.strerror})") from None
    try:
        return raw.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        raise InputError(
            f"{source}: not UTF-8 text (bad byte at offset {exc.start}); TOML files are UTF-8"
        ) from None


def parse_model(text: str, source: str = "<string>") -> Model:
    """Validate model-file text (TOML); ``source`` names it in error messages."""
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise InputError(f"{source}: TOML syntax error: {exc}") from None
    return _model_from_data(data, source)


# --------------------------------------------------------------------------------------------
# The generic validator.


def _model_from_data(data: dict[str, Any], src: str, derived: bool = True) -> Model:
    """Build a Model from parsed TOML: each table through _build, then the cross-field rules.
    A file with a top-level ``model`` key builds on that (complete) file, ``derived``."""
    if "model" in data and derived:
        return _derived_model(data, src)
    coordination = _build(Coordination, data.get("coordination", {}), ("coordination",), src)
    allowed = [*_TABLES, "sets"]
    for key, value in data.items():
        if key not in allowed and key != "coordination":
            what = f"table [{_key(key)}]" if isinstance(value, dict) else f"key {_key(key)}"
            names = ", ".join(f"[{t}]" for t in allowed)
            _fail(src, f"unknown {what} at the top level: allowed tables are {names} "
                       "(and the optional [coordination])")
    for key in allowed:
        if key not in data:
            hint = ": define at least one [sets.NAME] table" if key == "sets" else ""
            _fail(src, f"missing table [{key}]{hint}")
    tables: dict[str, Any] = {key: _build(cls, data[key], (key,), src)
                              for key, cls in _TABLES.items()}

    raw_sets = data["sets"]
    if not isinstance(raw_sets, dict):
        _fail(src, f"[sets] must be a table of [sets.NAME] tables, got {_kind(raw_sets)}")
    if not raw_sets:
        _fail(src, "[sets] is empty: define at least one [sets.NAME] table")
    sets: dict[str, ScenarioSet] = {}
    for name, raw in raw_sets.items():
        if not _SET_NAME.fullmatch(name):
            _fail(
                src,
                f"[sets] set name {_show(name)} is not allowed: use letters, digits, "
                f"'_', '.' and '-', starting with a letter or digit",
            )
        if not isinstance(raw, dict):
            _fail(
                src,
                f"[sets] {_key(name)} = {_show(raw)} must be a table "
                f"[sets.{_key(name)}], got {_kind(raw)}",
            )
        sets[name] = _build(ScenarioSet, raw, ("sets", name), src, name=name)

    model = Model(sets=sets, source=src, coordination=coordination, **tables)
    _check_cross_fields(model, src)
    _check_coordination(model, src)
    return model


def _derived_model(data: dict[str, Any], src: str) -> Model:
    """A file that builds on a complete model file: that file's tables and its own
    ``[coordination]``; the base must not build on another file."""
    for key in data:
        if key not in _DERIVED_KEYS:
            _fail(src, f"unknown key {_key(key)} at the top level of a file that builds on a "
                       f"model (model = ...): allowed keys are {', '.join(_DERIVED_KEYS)}")
    base = data["model"]
    if not isinstance(base, str):
        _fail(src, f"model = {_show(base)} has the wrong type: expected the path of a model "
                   f"file relative to this file, got {_kind(base)}")
    file = (Path(src).parent if src != "<string>" else Path()) / base
    try:
        base_data = tomllib.loads(_read_text(file))
    except tomllib.TOMLDecodeError as exc:
        raise InputError(f"{file}: TOML syntax error: {exc}") from None
    if "model" in base_data:
        _fail(src, f"model = {_show(base)} builds on another file itself: allowed a complete "
                   f"model file (one level of building on)")
    if "coordination" in base_data:
        _fail(src, f"model = {_show(base)} has a [coordination] table itself: allowed a model "
                   f"file without one")
    base_model = _model_from_data(base_data, str(file), derived=False)
    coordination = _build(Coordination, data.get("coordination", {}), ("coordination",), src)
    model = dataclasses.replace(base_model, source=src, coordination=coordination,
                                base_source=str(file))
    _check_coordination(model, src)
    return model


def _build(cls: type[_T], data: Any, path: tuple[str, ...], src: str, **given: Any) -> _T:
    """Check one table against ``cls``'s fields and their metadata; return the instance."""
    where = _where(path)
    if not isinstance(data, dict):
        _fail(src, f"{where} must be a table, got {_show(data)} ({_kind(data)})")
    hints = _hints(cls)
    fields = [f for f in dataclasses.fields(cls) if f.name not in given]  # type: ignore[arg-type]
    names = [f.name for f in fields]
    for key in data:
        if key not in names:
            _fail(src, f"{where} unknown key {_key(key)}: allowed keys are {', '.join(names)}")
    values = dict(given)
    for f in fields:
        if f.name in data:
            values[f.name] = _value(f, hints[f.name], data[f.name], where, src)
        elif f.default is not dataclasses.MISSING:
            values[f.name] = f.default
        else:
            expected = _expected(hints[f.name], f.metadata)
            _fail(src, f"{where} missing key {f.name}: expected {expected}")
    return cls(**values)


def _value(f: dataclasses.Field[Any], tp: Any, raw: Any, where: str, src: str) -> Any:
    """Check and convert one value (a scalar or a list of scalars)."""
    md = f.metadata
    tp = _unwrap_optional(tp)
    if typing.get_origin(tp) is not tuple:
        return _scalar(tp, raw, md, f.name, where, src)
    args = typing.get_args(tp)
    elem = args[0]
    fixed = None if args[-1] is Ellipsis else len(args)
    if not isinstance(raw, list):
        _fail(
            src,
            f"{where} {f.name} = {_show(raw)} has the wrong type: expected "
            f"{_expected(tp, md)}, got {_kind(raw)}",
        )
    length = md.get("length", fixed)
    if length is not None and len(raw) != length:
        _fail(
            src,
            f"{where} {f.name} = {_show(raw)} has the wrong length: expected "
            f"{_expected(tp, md)}, got {len(raw)} value(s)",
        )
    min_length = md.get("min_length")
    if min_length is not None and len(raw) < min_length:
        _fail(
            src,
            f"{where} {f.name} = {_show(raw)} has too few values: expected "
            f"{_expected(tp, md)}, got {len(raw)}",
        )
    items = tuple(_scalar(elem, x, md, f"{f.name}[{i}]", where, src) for i, x in enumerate(raw))
    if md.get("distinct") and len(set(items)) < len(items):
        _fail(src, f"{where} {f.name} = {_show(raw)} repeats a value: allowed distinct values")
    return items


def _scalar(tp: Any, raw: Any, md: Mapping[str, Any], key: str, where: str, src: str) -> Any:
    """Check one scalar's type, choices and range; ints are accepted where floats are."""
    head = f"{where} {key} = {_show(raw)}"
    if tp is bool:
        ok_type = isinstance(raw, bool)
    else:
        ok_type = not isinstance(raw, bool) and (
            isinstance(raw, int | float) if tp is float else isinstance(raw, tp)
        )
    if not ok_type:
        _fail(src, f"{head} has the wrong type: expected {_expected(tp, md)}, got {_kind(raw)}")
    value = raw
    if tp is float:
        try:
            value = float(raw)
        except OverflowError:
            _fail(src, f"{head} is out of range: allowed {_allowed(md)}")
        if not math.isfinite(value):
            _fail(src, f"{head} is not a finite number: allowed {_allowed(md)}")
    choices = md.get("choices")
    if choices is not None and value not in choices:
        _fail(src, f"{head} is not one of the allowed choices: allowed {_allowed(md)}")
    if not _in_range(value, md):
        _fail(src, f"{head} is out of range: allowed {_allowed(md)}")
    return value


def _in_range(value: Any, md: Mapping[str, Any]) -> bool:
    """Whether a number obeys the metadata's bounds (written so that NaN never passes)."""
    if not isinstance(value, int | float):
        return True
    lo, hi = md.get("min"), md.get("max")
    if lo is not None and not (value > lo if md["min_exclusive"] else value >= lo):
        return False
    return hi is None or bool(value < hi if md["max_exclusive"] else value <= hi)


def _check_cross_fields(m: Model, src: str) -> None:
    """Rules between fields, each reported like a range error of the key that breaks it."""
    a, c, s, d, i = m.airspace, m.aircraft, m.simulation, m.daa, m.intruder

    def need(ok: bool, where: str, key: str, value: Any, allowed: str) -> None:
        if not ok:
            _fail(src, f"{where} {key} = {_show(value)} is out of range: allowed {allowed}")

    need(
        a.min_mission_distance <= 2 * a.radius,
        "[airspace]",
        "min_mission_distance",
        a.min_mission_distance,
        f">= 1 and <= 2 * radius = {2 * a.radius} (cells of hex distance; no two cells are "
        f"farther apart)",
    )
    need(
        a.excursion_factor > a.radius,
        "[airspace]",
        "excursion_factor",
        a.excursion_factor,
        f"> radius = {a.radius} and <= 10 (cell spacings; the disc must cover every centroid)",
    )
    need(
        c.count <= 6 * a.radius,
        "[aircraft]",
        "count",
        c.count,
        f">= 1 and <= 6 * radius = {6 * a.radius} (aircraft; origins are distinct outer cells)",
    )
    for key in ("sample_period_s", "decision_period_s"):
        need(
            getattr(s, key) <= s.timeout_s,
            "[simulation]",
            key,
            getattr(s, key),
            f"> 0 and <= timeout_s = {_show(s.timeout_s)} (s)",
        )

    need(
        d.alert_time_level2_s <= d.lookahead_s,
        "[daa]",
        "alert_time_level2_s",
        d.alert_time_level2_s,
        f"> 0 and <= lookahead_s = {_show(d.lookahead_s)} (s)",
    )
    need(
        d.alert_time_level3_s <= d.alert_time_level2_s,
        "[daa]",
        "alert_time_level3_s",
        d.alert_time_level3_s,
        f"> 0 and <= alert_time_level2_s = {_show(d.alert_time_level2_s)} (s)",
    )
    for level in (2, 3):
        key = f"early_alert_time_level{level}_s"
        alert = getattr(d, f"alert_time_level{level}_s")
        need(
            alert <= getattr(d, key) <= d.lookahead_s,
            "[daa]",
            key,
            getattr(d, key),
            f">= alert_time_level{level}_s = {_show(alert)} and <= lookahead_s = "
            f"{_show(d.lookahead_s)} (s)",
        )
    need(
        d.m_of_n[0] <= d.m_of_n[1],
        "[daa]",
        "m_of_n",
        list(d.m_of_n),
        "[M, N] with 1 <= M <= N <= 20 (counts)",
    )

    need(
        i.appear_time_s < s.timeout_s,
        "[intruder]",
        "appear_time_s",
        i.appear_time_s,
        f">= 0 and < [simulation] timeout_s = {_show(s.timeout_s)} (s)",
    )

    for name, st in m.sets.items():
        where = _where(("sets", name))
        if st.method == "daa" and st.dthr_nmi is None:
            _fail(
                src,
                f'{where} missing key dthr_nmi: required when method = "daa"; '
                f"expected one of [daa] dthr_nmi = {_show(list(d.dthr_nmi))} (nmi)",
            )
        if st.method != "daa" and st.dthr_nmi is not None:
            _fail(
                src,
                f"{where} dthr_nmi = {_show(st.dthr_nmi)} is not allowed: only sets "
                f'with method = "daa" take a dthr_nmi (this one has method = '
                f"{_show(st.method)})",
            )
        if st.dthr_nmi is not None and st.dthr_nmi not in d.dthr_nmi:
            _fail(
                src,
                f"{where} dthr_nmi = {_show(st.dthr_nmi)} is not one of the allowed "
                f"choices: allowed one of [daa] dthr_nmi = {_show(list(d.dthr_nmi))} "
                f"(nmi)",
            )
        need(
            st.family != "recovery" or c.count >= 2,
            "[aircraft]",
            "count",
            c.count,
            f'>= 2 (aircraft) because set {_show(name)} has family = "recovery" '
            f"(regular aircraft plus the intruder)",
        )


def _check_coordination(m: Model, src: str) -> None:
    """The ``[coordination]`` rules between keys: ``saturated = "free-band"`` reads the
    stateful bands of a priority or yield rule; ``last_resort_dthr`` is the yield rule's;
    ``uncleared = "anywhere"`` is about holders, which only sequencing has."""
    c = m.coordination
    if c.uncleared != "outside" and c.sequencing == "off":
        _fail(src, f"[coordination] uncleared = {_show(c.uncleared)} is not allowed here: "
                   'allowed only with sequencing = "priority" (without it no aircraft holds; '
                   'this file has sequencing = "off")')
    for key, paper in (("saturated", "hold"), ("free_track", "hold")):
        value = getattr(c, key)
        if value != paper and (c.resolutions not in ("priority", "yield")
                               or not m.daa.bands_hysteresis):
            _fail(src, f"[coordination] {key} = {_show(value)} is not allowed here: allowed "
                       'only with resolutions = "priority" or "yield" and [daa] '
                       f"bands_hysteresis = true (this file has resolutions = "
                       f"{_show(c.resolutions)}, bands_hysteresis = "
                       f"{_show(m.daa.bands_hysteresis)})")
    if c.last_resort_dthr != 1.0 and c.resolutions != "yield":
        _fail(src, f"[coordination] last_resort_dthr = {_show(c.last_resort_dthr)} is not "
                   'allowed here: allowed only with resolutions = "yield" (this file has '
                   f"resolutions = {_show(c.resolutions)})")
    if c.resolution_side != "right" and c.resolutions not in ("priority", "yield"):
        _fail(src, f"[coordination] resolution_side = {_show(c.resolution_side)} is not allowed "
                   'here: allowed only with resolutions = "priority" or "yield" (this file has '
                   f"resolutions = {_show(c.resolutions)})")
    if c.last_resort_alongside_deg != 180.0 and c.last_resort_dthr == 1.0:
        _fail(src, "[coordination] last_resort_alongside_deg = "
                   f"{_show(c.last_resort_alongside_deg)} is not allowed here: allowed only with "
                   "last_resort_dthr < 1 (it says which aircraft the nearer last resort is for)")


# --------------------------------------------------------------------------------------------
# Message helpers.


def _fail(src: str, message: str) -> typing.NoReturn:
    raise InputError(f"{src}: {message}")


def _hints(cls: type) -> dict[str, Any]:
    return typing.get_type_hints(cls)


def _unwrap_optional(tp: Any) -> Any:
    """``X | None`` -> ``X``; other types unchanged."""
    if typing.get_origin(tp) in (typing.Union, types.UnionType):
        args = [t for t in typing.get_args(tp) if t is not type(None)]
        if len(args) == 1:
            return args[0]
    return tp


def _allowed(md: Mapping[str, Any]) -> str:
    """What the metadata allows, e.g. ``> 0 and <= 200 (m/s)`` or ``one of "a", "b"``."""
    parts: list[str] = []
    if "choices" in md:
        parts.append("one of " + ", ".join(_show(c) for c in md["choices"]))
    if "min" in md:
        parts.append(f"{'>' if md['min_exclusive'] else '>='} {md['min']}")
    if "max" in md:
        parts.append(f"{'<' if md['max_exclusive'] else '<='} {md['max']}")
    text = " and ".join(parts)
    unit = f"({md['unit']})" if md.get("unit") else ""
    return " ".join(t for t in (text, unit) if t) or "any value"


def _expected(tp: Any, md: Mapping[str, Any]) -> str:
    """The expected type and rule, e.g. ``a number, > 0 and <= 200 (m/s)``."""
    tp = _unwrap_optional(tp)
    if typing.get_origin(tp) is tuple:
        args = typing.get_args(tp)
        length = md.get("length", None if args[-1] is Ellipsis else len(args))
        if length is not None:
            count = f"{length} "
        elif md.get("min_length") == 1:
            count = "one or more "
        elif md.get("min_length"):
            count = f"at least {md['min_length']} "
        else:
            count = ""
        return f"a list of {count}{_TYPE_NAMES[args[0]][1]}, each {_allowed(md)}"
    kind = _TYPE_NAMES[tp][0]
    allowed = _allowed(md)
    return kind if allowed == "any value" else f"{kind}, {allowed}"


_TYPE_NAMES: dict[type, tuple[str, str]] = {
    int: ("an integer", "integers"),
    float: ("a number", "numbers"),
    str: ("a string", "strings"),
    bool: ("true or false", "booleans"),
}


def _kind(value: Any) -> str:
    """The TOML kind of a parsed value, as a noun phrase."""
    if isinstance(value, bool):
        return "a boolean"
    if isinstance(value, int):
        return "an integer"
    if isinstance(value, float):
        return "a float"
    if isinstance(value, str):
        return "a string"
    if isinstance(value, list):
        return "a list"
    if isinstance(value, dict):
        return "a table"
    return "a date/time"


def _show(value: Any, limit: int = 60) -> str:
    """A value as TOML would write it, on one line, shortened past ``limit`` characters."""
    if isinstance(value, bool):
        text = "true" if value else "false"
    elif isinstance(value, str):
        text = json.dumps(value, ensure_ascii=False)
    elif isinstance(value, list | tuple):
        text = "[" + ", ".join(_show(v, limit) for v in value) + "]"
    elif isinstance(value, dict):
        text = "{" + ", ".join(f"{_key(k)} = {_show(v, limit)}" for k, v in value.items()) + "}"
    elif hasattr(value, "isoformat"):
        text = value.isoformat()
    else:
        text = repr(value)
    return text if len(text) <= limit else text[: limit - 3] + "..."


def _key(key: str) -> str:
    """A key as TOML would write it: bare when it can be, quoted otherwise."""
    return key if _BARE_KEY.fullmatch(key) else json.dumps(key, ensure_ascii=False)


def _where(path: tuple[str, ...]) -> str:
    """A table's header, e.g. ``[aircraft]`` or ``[sets."daa_u0.66nmi"]``."""
    return "[" + ".".join(_key(p) for p in path) + "]"
