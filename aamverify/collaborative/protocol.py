"""The Collaborative protocol as a declarative model file (``models/collaborative*.toml``).

A protocol file names the model file it builds on (airspace, aircraft, intruder, scenario sets)
and fixes every choice the paper leaves open; ``docs/protocols/collaborative.md`` states what
each key means. Loading validates every key the same way the model loader does: one error line
naming the file, the key, the value and what is allowed.
"""

from __future__ import annotations

import tomllib
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from aamverify.collaborative.vocabulary import TimingView
from aamverify.errors import InputError
from aamverify.model import Model, _build, _rule, default_models_dir, load_model

DEFAULT_PROTOCOL = "collaborative.toml"
PRIORITY_RULES = ("by-id", "order")
CANDIDATE_RULES = ("neighbours", "within-2")
RELEASE_RULES = ("on-exit", "early")
OFFSET_FAMILIES = ("synchronous", "weak-orders")
INTRUDER_PHASES = ("interleaved", "aligned")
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
        object.__setattr__(self, "ticks", TimingView(self.timing.ticks_per_cell,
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


def load_protocol(path: str | Path | None = None) -> Protocol:
    """Load and validate a protocol file (default ``models/collaborative.toml``)."""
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
    model = load_model(file.parent / data["model"])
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
    if timing.uniform_offsets == "weak-orders" and timing.ticks_per_cell < n:
        raise InputError(f"{src}: [timing] ticks_per_cell = {timing.ticks_per_cell}: the "
                         f"weak-orders family of {n} aircraft needs >= {n} ticks per cell")
    if timing.ticks_per_cell < 2 and "interleaved" in timing.intruder_phases:
        raise InputError(f"{src}: [timing] ticks_per_cell = {timing.ticks_per_cell}: the "
                         "interleaved intruder phase needs >= 2 ticks per cell")
    return Protocol(rules, timing, model, src, str(data.get("description", "")))
