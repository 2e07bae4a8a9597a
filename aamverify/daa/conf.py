"""DAIDALUS configuration files (``key = value [unit]``) and the named presets.

:func:`read_conf` parses a ``.conf`` file into a :class:`DaaConf` (SI units inside), keeping
what the alerting and bands of this DAA depend on and refusing, with one
:class:`~aamverify.errors.InputError`, what it does not model where DAIDALUS's answer would
depend on it (sensor uncertainty mitigation, detectors other than WCV_TAUMOD, spreads, DTA
logic). Keys that only shape guidance this DAA does not compute (speed, vertical-speed and
altitude bands, SUM z-scores under a no-SUM detector, ...) are read and ignored.

The four DAIDALUS configurations of the conformance data ship as presets
(:data:`PRESETS`, ``aamverify/daa/configs/``): ``DO_365A_no_SUM`` and ``DO_365B_no_SUM`` as
DAIDALUS ships them, ``paper-1.00nmi`` and ``paper-0.66nmi`` the model's own DAA.
:func:`conf_from_model` builds the same structure from ``models/paper.toml``.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from aamverify.daa import params as P
from aamverify.errors import InputError
from aamverify.model import FT_M, NMI_M

__all__ = [
    "PRESETS",
    "REGIONS",
    "DaaConf",
    "Level",
    "conf_from_model",
    "conf_from_text",
    "load_conf",
    "params_from_conf",
    "parse_conf",
    "preset_path",
    "read_conf",
    "to_units",
    "units_factor",
]

CONFIG_DIR = Path(__file__).parent / "configs"
PRESETS = ("DO_365A_no_SUM", "DO_365B_no_SUM", "paper-0.66nmi", "paper-1.00nmi")
"""Named configurations shipped with the package (``--config NAME``)."""
REGIONS = ("NONE", "FAR", "MID", "NEAR")
"""DAIDALUS's conflict regions, in order (NONE 0 ... NEAR 3)."""

_G = 9.80665
_UNITS: dict[str, float] = {
    "m": 1.0, "meter": 1.0, "meters": 1.0, "km": 1000.0, "ft": 0.3048, "nmi": 1852.0,
    "NM": 1852.0, "nm": 1852.0, "mi": 1609.344,
    "s": 1.0, "sec": 1.0, "min": 60.0, "h": 3600.0, "hr": 3600.0, "ms": 1e-3,
    "deg": math.pi / 180.0, "rad": 1.0,
    "knot": 1852.0 / 3600.0, "kn": 1852.0 / 3600.0, "kts": 1852.0 / 3600.0,
    "m/s": 1.0, "fpm": 0.3048 / 60.0, "ft/min": 0.3048 / 60.0, "kph": 1000.0 / 3600.0,
    "mph": 1609.344 / 3600.0, "ft/s": 0.3048,
    "deg/s": math.pi / 180.0, "rad/s": 1.0,
    "m/s^2": 1.0, "G": _G, "ft/s^2": 0.3048,
    "unitless": 1.0, "none": 1.0, "unspecified": 1.0,
}


def units_factor(unit: str, what: str) -> float:
    """SI factor of a DAIDALUS unit name (``nmi``, ``ft``, ``knot``, ``fpm``, ...)."""
    try:
        return _UNITS[unit]
    except KeyError:
        raise InputError(f"{what}: unit [{unit}] is not known: allowed "
                         f"{', '.join(sorted(_UNITS))}") from None


def to_units(value: float, unit: str) -> float:
    """An SI value expressed in ``unit``."""
    return value / _UNITS[unit]


@dataclass(frozen=True)
class Level:
    """One alert level of the (first) alerter: region, alerting times, WCV_TAUMOD thresholds
    (SI: s, m)."""
    region: str
    alerting_time_s: float
    early_alerting_time_s: float
    dthr_m: float
    zthr_m: float
    tthr_s: float
    tcoa_s: float


@dataclass(frozen=True)
class DaaConf:
    """What this DAA takes from a DAIDALUS configuration (SI units: m, s, rad)."""
    name: str
    lookahead_s: float
    levels: tuple[Level, ...]
    """Alert levels 1..L of alerter 1, the only alerter a traffic file without an ``alerter``
    column uses."""
    max_alert_levels: int
    """Largest number of levels over all alerters (the width of DaidalusAlerting's CSV)."""
    alerters: tuple[str, ...]
    corrective_region: str
    hysteresis_time_s: float
    persistence_time_s: float
    alerting_m: int
    alerting_n: int
    turn_rate_rad_s: float
    step_hdir_rad: float
    min_horizontal_recovery_m: float
    min_vertical_recovery_m: float
    horizontal_nmac_m: float
    vertical_nmac_m: float
    recovery_stability_time_s: float
    ca_factor: float
    bands_persistence: bool
    persistence_preferred_hdir_rad: float
    left_hdir_rad: float
    right_hdir_rad: float
    units: tuple[tuple[str, str], ...]
    """Output units of the CSV: (``hor``, ``ver``, ``hs``, ``vs``) -> DAIDALUS unit name."""
    def unit(self, key: str) -> str:
        """The output unit named ``key`` (``hor``, ``ver``, ``hs`` or ``vs``)."""
        return dict(self.units)[key]

    @property
    def corrective_level(self) -> int:
        """The first level whose region is at least the corrective region (DAIDALUS
        correctiveAlertLevel), 0 when none."""
        want = REGIONS.index(self.corrective_region)
        for i, lev in enumerate(self.levels, start=1):
            if lev.region in REGIONS and REGIONS.index(lev.region) >= want:
                return i
        return 0


_LINE = re.compile(r"^\s*([A-Za-z0-9_.]+)\s*=\s*(.*?)\s*$")
_VALUE = re.compile(r"^(.*?)\s*(?:\[\s*([^\]]*?)\s*\])?$")
# Detectors this DAA models; a SUM detector or another class changes DAIDALUS's answers.
_DETECTORS = ("gov.nasa.larcfm.ACCoRD.WCV_TAUMOD", "WCV_TAUMOD")
_DEFAULT_UNITS = {"distance_filter": "nmi", "altitude_filter": "ft", "step_hs": "knot",
                  "step_vs": "fpm"}


def parse_conf(text: str, where: str) -> dict[str, tuple[str, str | None]]:
    """``key -> (value, unit)`` of a configuration text (``#`` comments, blank lines skipped);
    a line that is not ``key = value [unit]`` is one InputError naming it."""
    out: dict[str, tuple[str, str | None]] = {}
    for n, raw in enumerate(text.splitlines(), start=1):
        line = raw.split("#", 1)[0].strip()
        if not line:
            continue
        m = _LINE.match(line)
        if m is None:
            raise InputError(f"{where} line {n}: {raw.strip()!r} is not a configuration line: "
                             f"allowed 'key = value [unit]'")
        v = _VALUE.match(m.group(2))
        assert v is not None
        out[m.group(1)] = (v.group(1).strip(), v.group(2))
    return out


class _Keys:
    """Typed access to the parsed keys, each error naming the file and key."""
    def __init__(self, kv: dict[str, tuple[str, str | None]], where: str) -> None:
        self.kv = kv
        self.where = where

    def has(self, key: str) -> bool:
        return key in self.kv

    def raw(self, key: str) -> str:
        if key not in self.kv:
            raise InputError(f"{self.where}: key {key!r} is missing: allowed a DAIDALUS "
                             f"configuration that sets it")
        return self.kv[key][0]

    def num(self, key: str, default_unit: str, default: float | None = None) -> float:
        if key not in self.kv and default is not None:
            return default * _UNITS[default_unit]
        text = self.raw(key)
        unit = self.kv[key][1] or default_unit
        try:
            value = float(text)
        except ValueError:
            raise InputError(f"{self.where}: {key} = {text!r} is not a number: allowed a "
                             f"number with an optional [unit]") from None
        if not math.isfinite(value):
            raise InputError(f"{self.where}: {key} = {text!r} is out of range: allowed a "
                             f"finite number")
        return value * units_factor(unit, f"{self.where}: {key}")

    def boolean(self, key: str, default: bool) -> bool:
        if key not in self.kv:
            return default
        text = self.raw(key).lower()
        if text not in ("true", "false"):
            raise InputError(f"{self.where}: {key} = {text!r} is not a boolean: allowed true "
                             f"or false")
        return text == "true"

    def unit_of(self, key: str) -> str:
        if key in self.kv and self.kv[key][1]:
            unit = self.kv[key][1]
            assert unit is not None
            units_factor(unit, f"{self.where}: {key}")
            return unit
        return _DEFAULT_UNITS[key]


def _alerter_levels(k: _Keys, alerter: str) -> list[Level]:
    levels: list[Level] = []
    i = 1
    while k.has(f"{alerter}_alert_{i}_region"):
        pre = f"{alerter}_alert_{i}_"
        region = k.raw(pre + "region").upper()
        if region not in REGIONS:
            raise InputError(f"{k.where}: {pre}region = {region!r} is not modelled: allowed "
                             f"{', '.join(REGIONS)}")
        for spread in ("spread_hdir", "spread_hs", "spread_vs", "spread_alt"):
            if k.has(pre + spread) and k.num(pre + spread, "deg" if spread == "spread_hdir"
                                             else "m") != 0.0:
                raise InputError(f"{k.where}: {pre}{spread} = {k.raw(pre + spread)} is not "
                                 f"modelled (alerting with ownship manoeuvres): allowed 0")
        det = k.raw(pre + "detector")
        cls_key = f"{alerter}_load_core_detection_{det}"
        cls = k.raw(cls_key)
        if cls not in _DETECTORS:
            why = ("sensor uncertainty mitigation (SUM) is not modelled"
                   if cls.endswith("_SUM") else "this detector is not modelled")
            raise InputError(f"{k.where}: {cls_key} = {cls}: {why}: allowed "
                             f"gov.nasa.larcfm.ACCoRD.WCV_TAUMOD (a no-SUM configuration)")
        dpre = f"{alerter}_{det}_WCV_"
        lev = Level(region=region,
                    alerting_time_s=k.num(pre + "alerting_time", "s"),
                    early_alerting_time_s=k.num(pre + "early_alerting_time", "s"),
                    dthr_m=k.num(dpre + "DTHR", "nmi"), zthr_m=k.num(dpre + "ZTHR", "ft"),
                    tthr_s=k.num(dpre + "TTHR", "s"), tcoa_s=k.num(dpre + "TCOA", "s"))
        if min(lev.dthr_m, lev.zthr_m, lev.tthr_s, lev.tcoa_s) < 0:
            raise InputError(f"{k.where}: {dpre}* thresholds are out of range: allowed >= 0")
        if lev.alerting_time_s <= 0 or lev.early_alerting_time_s < lev.alerting_time_s:
            raise InputError(f"{k.where}: {pre}alerting_time {lev.alerting_time_s:g} s, "
                             f"early {lev.early_alerting_time_s:g} s: allowed 0 < alerting "
                             f"time <= early alerting time")
        levels.append(lev)
        i += 1
    return levels


def read_conf(path: str | Path) -> DaaConf:
    """Read a DAIDALUS ``.conf`` file; one InputError naming the file and key on what this DAA
    cannot answer as DAIDALUS would."""
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8")
    except OSError as e:
        raise InputError(f"--conf {path}: cannot be read ({e.strerror}): allowed a readable "
                         f"DAIDALUS configuration file") from None
    except UnicodeDecodeError:
        raise InputError(f"--conf {path}: is not text: allowed a DAIDALUS configuration "
                         f"file (key = value [unit])") from None
    name = p.name[:-5] if p.name.endswith(".conf") else p.name
    return conf_from_text(text, name, str(path))


def conf_from_text(text: str, name: str, where: str) -> DaaConf:
    """A :class:`DaaConf` from configuration text (see :func:`read_conf`)."""
    k = _Keys(parse_conf(text, where), where)
    alerters = tuple(a.strip() for a in k.raw("alerters").split(",") if a.strip())
    if not alerters:
        raise InputError(f"{where}: alerters is empty: allowed at least one alerter")
    if k.has("dta_logic") and int(float(k.raw("dta_logic"))) != 0:
        raise InputError(f"{where}: dta_logic = {k.raw('dta_logic')}: the DTA logic is not "
                         f"modelled: allowed 0")
    first = _alerter_levels(k, alerters[0])
    if not first:
        raise InputError(f"{where}: alerter {alerters[0]} has no levels: allowed "
                         f"{alerters[0]}_alert_1_region ...")
    widths = [len(first)]
    for other in alerters[1:]:
        # Other alerters are only used by traffic that names them (daafile refuses that);
        # their levels still set the CSV's width. Their detectors need not be modelled.
        n = 1
        while k.has(f"{other}_alert_{n}_region"):
            n += 1
        widths.append(n - 1)
    m_, n_ = int(k.num("alerting_m", "unitless", 0)), int(k.num("alerting_n", "unitless", 0))
    if m_ < 0 or n_ < 0 or (m_ > 0 and n_ < m_) or n_ > 20:
        raise InputError(f"{where}: alerting_m = {m_}, alerting_n = {n_}: allowed "
                         f"0 <= M <= N <= 20")
    corrective = k.raw("corrective_region").upper() if k.has("corrective_region") else "MID"
    if corrective not in REGIONS[1:]:
        raise InputError(f"{where}: corrective_region = {corrective!r}: allowed FAR, MID or "
                         f"NEAR")
    conf = DaaConf(
        name=name, lookahead_s=k.num("lookahead_time", "s"), levels=tuple(first),
        max_alert_levels=max(widths), alerters=alerters, corrective_region=corrective,
        hysteresis_time_s=k.num("hysteresis_time", "s", 0.0),
        persistence_time_s=k.num("persistence_time", "s", 0.0),
        alerting_m=m_, alerting_n=n_,
        turn_rate_rad_s=k.num("turn_rate", "deg/s"), step_hdir_rad=k.num("step_hdir", "deg"),
        min_horizontal_recovery_m=k.num("min_horizontal_recovery", "nmi"),
        min_vertical_recovery_m=k.num("min_vertical_recovery", "ft"),
        horizontal_nmac_m=k.num("horizontal_nmac", "ft"),
        vertical_nmac_m=k.num("vertical_nmac", "ft"),
        recovery_stability_time_s=k.num("recovery_stability_time", "s"),
        ca_factor=k.num("ca_factor", "unitless"),
        bands_persistence=k.boolean("bands_persistence", False),
        persistence_preferred_hdir_rad=k.num("persistence_preferred_hdir", "deg", 0.0),
        left_hdir_rad=k.num("left_hdir", "deg", 180.0),
        right_hdir_rad=k.num("right_hdir", "deg", 180.0),
        units=(("hor", k.unit_of("distance_filter")), ("ver", k.unit_of("altitude_filter")),
               ("hs", k.unit_of("step_hs")), ("vs", k.unit_of("step_vs"))),
    )
    if not conf.lookahead_s > 0:
        raise InputError(f"{where}: lookahead_time {conf.lookahead_s:g} s: allowed > 0")
    return conf


def preset_path(name: str) -> Path:
    """The shipped file of preset ``name``; one InputError naming the presets otherwise."""
    if name not in PRESETS:
        raise InputError(f"--config {name!r} is not a preset: allowed {', '.join(PRESETS)} "
                         f"(or --conf FILE.conf)")
    return CONFIG_DIR / f"{name}.conf"


def load_conf(conf: str | None, config: str | None) -> DaaConf:
    """``--conf FILE`` or ``--config NAME`` (default ``DO_365B_no_SUM``)."""
    if conf is not None:
        return read_conf(conf)
    return read_conf(preset_path(config or "DO_365B_no_SUM"))


def conf_from_model(model, dthr_nmi: float) -> DaaConf:
    """The model's DAA (``models/paper.toml``, one DTHR variant) as the configuration that
    DAIDALUS would run: DO-365B no SUM with the model's thresholds, times and turn rate."""
    d = model.daa
    d.check_dthr(dthr_nmi)
    dthr = dthr_nmi * NMI_M
    zthr = 450.0 * FT_M
    deg = math.pi / 180.0
    lev1 = Level("NONE", d.alert_time_level2_s, d.early_alert_time_level2_s, dthr, 700.0 * FT_M,
                 d.tthr_s, 0.0)
    lev2 = Level("MID", d.alert_time_level2_s, d.early_alert_time_level2_s, dthr, zthr,
                 d.tthr_s, 0.0)
    lev3 = Level("NEAR", d.alert_time_level3_s, d.early_alert_time_level3_s, dthr, zthr,
                 d.tthr_s, 0.0)
    m_, n_ = d.m_of_n
    return DaaConf(
        name=f"model-{dthr_nmi:.2f}nmi", lookahead_s=d.lookahead_s, levels=(lev1, lev2, lev3),
        max_alert_levels=3, alerters=("DWC_Phase_I",), corrective_region="MID",
        hysteresis_time_s=d.hysteresis_reset_s, persistence_time_s=d.persistence_s,
        alerting_m=m_, alerting_n=n_, turn_rate_rad_s=model.aircraft.turn_rate_deg_s * deg,
        step_hdir_rad=d.step_deg * deg, min_horizontal_recovery_m=dthr,
        min_vertical_recovery_m=450.0 * FT_M, horizontal_nmac_m=d.nmac_m,
        vertical_nmac_m=100.0 * FT_M, recovery_stability_time_s=d.recovery_stability_s,
        ca_factor=d.recovery_shrink_factor, bands_persistence=d.bands_persistence,
        persistence_preferred_hdir_rad=d.preferred_direction_persistence_deg * deg,
        left_hdir_rad=math.pi, right_hdir_rad=math.pi,
        units=(("hor", "nmi"), ("ver", "ft"), ("hs", "knot"), ("vs", "fpm")),
    )


def params_from_conf(conf: DaaConf, speed_mps: float = 0.0) -> np.ndarray:
    """The bands kernels' parameter vector (:mod:`aamverify.daa.params`) for ``conf``.

    The bands of this DAA are horizontal with levels 2 (MID) and 3 (NEAR) sharing one DTHR and
    TTHR, as in every DO-365 configuration; anything else is one InputError."""
    if len(conf.levels) != 3 or [lv.region for lv in conf.levels] != ["NONE", "MID", "NEAR"]:
        raise InputError(f"{conf.name}: bands need alert levels NONE, MID, NEAR (DO-365): "
                         f"allowed a DO-365 alerter")
    l2, l3 = conf.levels[1], conf.levels[2]
    if l2.dthr_m != l3.dthr_m or l2.tthr_s != l3.tthr_s:
        raise InputError(f"{conf.name}: bands need levels 2 and 3 with one DTHR and TTHR: "
                         f"allowed equal thresholds")
    if conf.alerting_n > 20:
        raise InputError(f"{conf.name}: alerting_n = {conf.alerting_n}: allowed <= 20")
    p = np.zeros(P.NP, dtype=np.float64)
    p[P.P_DTHR] = l2.dthr_m
    p[P.P_TTHR] = l2.tthr_s
    p[P.P_LOOKAHEAD] = conf.lookahead_s
    p[P.P_ALERT2] = l2.alerting_time_s
    p[P.P_ALERT3] = l3.alerting_time_s
    p[P.P_EARLY2] = l2.early_alerting_time_s
    p[P.P_EARLY3] = l3.early_alerting_time_s
    p[P.P_STEP] = conf.step_hdir_rad
    p[P.P_TURN_RATE] = conf.turn_rate_rad_s
    p[P.P_SPEED] = speed_mps
    p[P.P_REC_STABILITY] = conf.recovery_stability_time_s
    p[P.P_NMAC] = conf.horizontal_nmac_m
    p[P.P_MIN_H_RECOVERY] = conf.min_horizontal_recovery_m
    p[P.P_CA_FACTOR] = conf.ca_factor
    p[P.P_M] = conf.alerting_m
    p[P.P_N] = conf.alerting_n
    p[P.P_PERSISTENCE] = conf.persistence_time_s
    p[P.P_HYST_TIME] = conf.hysteresis_time_s
    p[P.P_MAX_LEFT] = conf.left_hdir_rad
    p[P.P_MAX_RIGHT] = conf.right_hdir_rad
    p[P.P_REC_RESOLUTION] = 0.5
    p[P.P_MIN_V_RECOVERY] = conf.min_vertical_recovery_m
    p[P.P_NMAC_V] = conf.vertical_nmac_m
    p[P.P_BANDS_PERSISTENCE] = 1.0 if conf.bands_persistence else 0.0
    p[P.P_PREF_DELTA] = conf.persistence_preferred_hdir_rad
    p[P.P_BANDS_HYSTERESIS] = 1.0
    return p
