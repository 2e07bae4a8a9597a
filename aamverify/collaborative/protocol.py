"""The Collaborative protocol as a declarative model file (``models/collaborative*.toml``).

A protocol file names the model file it builds on (airspace, aircraft, intruder, scenario sets)
and fixes every choice the paper leaves open; ``docs/protocols/collaborative.md`` states what
each key means. Loading validates every key the same way the model loader does: one error line
naming the file, the key, the value and what is allowed.
"""

from __future__ import annotations

import dataclasses
import tomllib
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from aamverify.collaborative.vocabulary import TimingView
from aamverify.errors import InputError
from aamverify.model import (
    Model,
    _build,
    _check_cross_fields,
    _rule,
    default_models_dir,
    load_model,
)

DEFAULT_PROTOCOL = "collaborative.toml"
PRIORITY_RULES = ("by-id", "order")
CANDIDATE_RULES = ("neighbours", "within-2")
RELEASE_RULES = ("on-exit", "early")
OFFSET_FAMILIES = ("synchronous", "weak-orders")
INTRUDER_PHASES = ("interleaved", "aligned")
#: The sizes a Collaborative protocol is judged on: lattice radius (rings) and aircraft per
#: scenario, inclusive ranges (the model file's ``[airspace] radius`` and ``[aircraft] count``,
#: or the ``--radius`` / ``--aircraft`` overrides).
RADII = (2, 4)
AIRCRAFT = (2, 8)
GUARD_RULES = ("off", "leader", "higher")


@dataclass(frozen=True)
class Rules:
    """The ``[protocol]`` table: how aircraft negotiate their next cell."""

    name: str = _rule("name")
    priority: str = _rule("rule", choices=PRIORITY_RULES)
    preemption: bool = _rule("flag")
    notify_preempted: bool = _rule("flag")
    edge_reservations: bool = _rule("flag")
    release: str = _rule("rule", choices=RELEASE_RULES)
    candidates: str = _rule("rule", choices=CANDIDATE_RULES)
    may_leave_lattice: bool = _rule("flag")
    may_hover: bool = _rule("flag")
    intruder_waits: bool = _rule("flag")
    rescue: bool = _rule("flag")
    horizon_cells: int = _rule("cell times", ge=1, le=200)
    order: tuple[int, ...] | None = _rule("aircraft ids, highest priority first", ge=0, le=7,
                                    distinct=True, optional=True)
    #: R10, the progress variant's leader guard (``docs/protocols/collaborative.md``): "off"
    #: (the default; the faithful and safe files), "leader" or "higher".
    leader_guard: str = field(default="off", metadata={"unit": "rule", "choices": GUARD_RULES})
    #: R11, the progress variant's push with backtracking: off (false) by default.
    leader_push: bool = field(default=False, metadata={"unit": "flag"})


@dataclass(frozen=True)
class Timing:
    """The ``[timing]`` table: the departure-offset family every proof covers."""

    ticks_per_cell: int = _rule("ticks", ge=1, le=64)
    uniform_offsets: str = _rule("family", choices=OFFSET_FAMILIES)
    intruder_phases: tuple[str, ...] = _rule("phases", choices=INTRUDER_PHASES, min_length=1,
                                       distinct=True)

    def q_for(self, n: int) -> int:
        """Ticks per cell time for ``n`` aircraft: the file's ``ticks_per_cell``, raised to
        ``n`` under the weak-orders family, whose representatives play the ranks 0..n-1 as
        ticks and are sound only while every rank stays below one cell time (``timing.py``)."""
        if self.uniform_offsets == "weak-orders":
            return max(self.ticks_per_cell, n)
        return self.ticks_per_cell


@dataclass(frozen=True)
class Protocol:
    """A loaded protocol file with the model it builds on."""

    rules: Rules
    timing: Timing
    model: Model
    source: str
    description: str = ""
    #: the tick view of time (Q, H, E), derived once from ``rules`` and ``timing``
    ticks: TimingView = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "ticks", TimingView(self.timing.q_for(self.model.aircraft.count),
                                                     self.rules.horizon_cells,
                                                     self.rules.release == "early"))

    @property
    def name(self) -> str:
        return self.rules.name

    def priority_ranks(self, n: int) -> np.ndarray:
        """Rank of each aircraft id (0 = highest priority) under the file's rule."""
        if self.rules.priority == "by-id":
            return np.arange(n, dtype=np.int64)
        order: tuple[int, ...] | list[int] = self.rules.order or []
        ranks = np.empty(n, dtype=np.int64)
        for rank, aircraft in enumerate(order):
            ranks[aircraft] = rank
        return ranks

    def to_json(self) -> dict:
        rules = dict(self.rules.__dict__)
        if rules["leader_guard"] == "off" and not rules["leader_push"]:
            del rules["leader_guard"]  # the files without R10, R11 print as before they existed
            del rules["leader_push"]
        return {"name": self.name, "source": self.source,
                "rules": rules, "timing": self.timing.__dict__}


def default_protocol_path() -> Path:
    return default_models_dir() / DEFAULT_PROTOCOL


def resized(model: Model, radius: int | None = None, aircraft: int | None = None) -> Model:
    """``model`` on a lattice of ``radius`` rings with ``aircraft`` per scenario (None keeps
    the file's value); the excursion disc scales with the radius (its margin beyond the outer
    centroids stays the same fraction). One error naming the allowed range otherwise."""
    for flag, value, (lo, hi), what in (("--radius", radius, RADII, "rings"),
                                        ("--aircraft", aircraft, AIRCRAFT, "aircraft")):
        if value is not None and not lo <= value <= hi:
            raise InputError(f"{flag} {value}: allowed {lo}..{hi} ({what} of a Collaborative "
                             "proof)")
    a, c = model.airspace, model.aircraft
    if radius is not None and radius != a.radius:
        a = dataclasses.replace(a, radius=radius,
                                excursion_factor=a.excursion_factor * radius / a.radius)
    if aircraft is not None:
        c = dataclasses.replace(c, count=aircraft)
    out = dataclasses.replace(model, airspace=a, aircraft=c)
    _check_cross_fields(out, model.source)
    return out


def _check_size(model: Model, src: str) -> None:
    """The model's size must be one a Collaborative proof handles (``RADII``, ``AIRCRAFT``)."""
    for where, value, (lo, hi), what in (
            ("[airspace] radius", model.airspace.radius, RADII, "rings"),
            ("[aircraft] count", model.aircraft.count, AIRCRAFT, "aircraft")):
        if not lo <= value <= hi:
            raise InputError(f"{src}: model {model.source}: {where} = {value}: allowed "
                             f"{lo}..{hi} ({what} of a Collaborative proof)")


def load_protocol(path: str | Path | None = None, radius: int | None = None,
                  aircraft: int | None = None) -> Protocol:
    """Load and validate a protocol file (default ``models/collaborative.toml``), optionally on
    another lattice radius or fleet size than its model file's (``--radius``, ``--aircraft``)."""
    file = default_protocol_path() if path is None else Path(path)
    src = str(file)
    try:
        data = tomllib.loads(file.read_bytes().decode("utf-8-sig"))
    except FileNotFoundError:
        raise InputError(f"{src}: no such protocol file") from None
    except IsADirectoryError:
        raise InputError(f"{src}: is a folder, not a protocol file") from None
    except UnicodeDecodeError:
        raise InputError(f"{src}: not UTF-8 text; TOML files are UTF-8") from None
    except tomllib.TOMLDecodeError as exc:
        raise InputError(f"{src}: TOML syntax error: {exc}") from None
    except OSError as exc:
        raise InputError(f"{src}: cannot read the protocol file ({exc.strerror})") from None
    allowed = ("model", "description", "protocol", "timing")
    for key in data:
        if key not in allowed:
            raise InputError(f"{src}: unknown key {key!r} at the top level: allowed "
                             f"{', '.join(allowed)}")
    for key in ("model", "protocol", "timing"):
        if key not in data:
            raise InputError(f"{src}: missing {'key' if key == 'model' else 'table'} {key!r}")
    if not isinstance(data["model"], str):
        raise InputError(f"{src}: model = {data['model']!r} must be the path of a model file "
                         "(relative to this file)")
    base = load_model(file.parent / data["model"])
    model = resized(base, radius, aircraft)
    _check_size(model, src)
    rules = _build(Rules, data["protocol"], ("protocol",), src)
    timing = _build(Timing, data["timing"], ("timing",), src)
    n = model.aircraft.count
    if rules.priority == "order":
        if rules.order is None or sorted(rules.order) != list(range(n)):
            raise InputError(f"{src}: [protocol] order = {rules.order!r}: with priority = "
                             f"\"order\" allowed a permutation of the aircraft ids 0..{n - 1}")
    elif rules.order is not None:
        raise InputError(f"{src}: [protocol] order is set but priority = {rules.priority!r}: "
                         "allowed only with priority = \"order\"")
    fleet = base.aircraft.count
    if timing.uniform_offsets == "weak-orders" and timing.ticks_per_cell < fleet:
        # The weak orders play the ranks 0..n-1 as ticks: fewer ticks than the file's own fleet
        # would be played at n ticks a cell, not at the value written (--aircraft beyond the
        # file's fleet raises it as Timing.q_for documents).
        raise InputError(f"{src}: [timing] ticks_per_cell = {timing.ticks_per_cell} is below "
                         f"the {fleet} aircraft of its model under uniform_offsets = "
                         f"\"weak-orders\" (ranks 0..{fleet - 1} are played as ticks): allowed "
                         f">= {fleet}")
    if timing.ticks_per_cell < 2 and "interleaved" in timing.intruder_phases:
        raise InputError(f"{src}: [timing] ticks_per_cell = {timing.ticks_per_cell}: the "
                         "interleaved intruder phase needs >= 2 ticks per cell")
    return Protocol(rules, timing, model, src, str(data.get("description", "")))
