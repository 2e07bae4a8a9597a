"""What aamverify can fly again: a *source* — a scenario of any set, a fuzz counterexample, a
strategic plan, a collaborative trace, or a replay file's source — flown into one
:class:`~aamverify.flight.kinds.Flight`.

:func:`scenario_source` is a scenario of any set, unperturbed (the campaign's flight);
:func:`load_source` reads a file: a counterexample of ``aamverify fuzz`` (a case of any kind of
flight: its JSON keys say which), a plan of ``plan strategic --json``, a trace of ``simulate
collaborative --out``, or a replay file (:mod:`aamverify.exchange.replay`). Anything else is one
InputError. The writers are :mod:`aamverify.exchange.export`.
"""

from __future__ import annotations

import json
import os
import tempfile
from dataclasses import dataclass
from pathlib import Path

from aamverify.collaborative.explicit import semantics as sem
from aamverify.collaborative.explicit.trace import FORMAT as TRACE_FORMAT
from aamverify.collaborative.explicit.trace import load_trace, recorded_differences
from aamverify.errors import InputError
from aamverify.flight.kinds import (
    KINDS,
    Flight,
    case_from_json,
    fly_case,
    fly_cell_schedules,
    setup_of,
    zero_case,
)
from aamverify.flight.schedules import schedules_of_play, strategic_schedules
from aamverify.model import Model
from aamverify.scenarios import Mission, Scenario, family_of
from aamverify.strategic.plan import Plan, check_plan

__all__ = [
    "ALLOWED_FILES",
    "KINDS_OF_SOURCE",
    "REPLAY_FORMAT",
    "Source",
    "fly_source",
    "load_source",
    "read_json",
    "scenario_source",
    "title_of",
]

#: What a replay file's ``format`` says (its reader is :mod:`aamverify.exchange.replay`).
REPLAY_FORMAT = "aamverify-replay/1"
#: The cases' source kinds, by kind of flight.
_CASE_SOURCES = {k.source_kind: k for k in KINDS.values()}
KINDS_OF_SOURCE = ("scenario", *_CASE_SOURCES, "strategic-plan", "collaborative-trace")
ALLOWED_FILES = ("a replay file (export --format json), a counterexample of aamverify fuzz, a "
                 "plan of plan strategic --json, a trace of simulate collaborative --out")


@dataclass(frozen=True)
class Source:
    """What to fly: ``kind`` (one of :data:`KINDS_OF_SOURCE`) and its JSON-able ``spec``."""

    kind: str
    spec: dict
    origin: str = ""

    @property
    def is_daa(self) -> bool:
        """A DAA encounter (DAIDALUS's ``.daa`` traffic file can hold it)."""
        if self.kind == "scenario":
            return bool(self.spec.get("daa"))
        k = _CASE_SOURCES.get(self.kind)
        return k is not None and k.daa_file


def scenario_source(model: Model, set_name: str, scenario_id: int) -> Source:
    """A scenario of any set of the model, unperturbed (the campaign's flight)."""
    spec = model.set(set_name)
    family_of(model, set_name).check_id(scenario_id)
    return Source("scenario", {"set": set_name, "scenario": int(scenario_id),
                               "daa": spec.method == "daa"}, f"{set_name} scenario {scenario_id}")


def _case_source_kind(case: dict) -> str:
    """A case object's source kind, by the key that names its flying aircraft."""
    for k in KINDS.values():
        if k.aircraft_key is not None and k.aircraft_key in case:
            return k.source_kind
    return next(k.source_kind for k in KINDS.values() if k.aircraft_key is None)


def read_json(path: str) -> object:
    """A source file's JSON; one InputError naming the files export reads otherwise."""
    try:
        return json.loads(Path(path).read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise InputError(f"{path}: no such file: allowed {ALLOWED_FILES}") from None
    except (OSError, ValueError) as exc:  # also UnicodeDecodeError
        raise InputError(f"{path}: not a source aamverify export reads "
                         f"({type(exc).__name__}): allowed {ALLOWED_FILES}") from None


def load_source(path: str) -> Source:
    """The source a file describes; one InputError for a file that is none of
    :data:`ALLOWED_FILES`."""
    data = read_json(path)
    if isinstance(data, dict) and data.get("format") == REPLAY_FORMAT:
        src = data.get("source")
        if not (isinstance(src, dict) and src.get("kind") in KINDS_OF_SOURCE
                and isinstance(src.get("spec"), dict)):
            raise InputError(f"{path}: a replay file without a readable source: allowed "
                             f"source.kind one of {', '.join(KINDS_OF_SOURCE)} and a "
                             "source.spec object")
        return Source(src["kind"], src["spec"], path)
    if isinstance(data, dict) and data.get("format") == TRACE_FORMAT:
        return Source("collaborative-trace", {"trace": data}, path)
    if isinstance(data, dict) and isinstance(data.get("case"), dict):
        case = data["case"]
        return Source(_case_source_kind(case), {"case": case, "mutant": data.get("mutant")},
                      path)
    if (isinstance(data, dict) and {"set", "scenario", "verdict", "aircraft"} <= set(data)
            and isinstance(data["aircraft"], list)
            and all(isinstance(a, dict) and isinstance(a.get("path"), list)
                    for a in data["aircraft"])):
        try:
            paths = [[int(p["cell"]) for p in a["path"]] for a in data["aircraft"]]
        except (KeyError, TypeError, ValueError):
            raise InputError(f"{path}: a plan whose paths are not lists of {{cell: id}}: "
                             "allowed a plan as plan strategic --json writes it") from None
        if not all(paths):
            raise InputError(f"{path}: a plan without paths (verdict {data['verdict']}): "
                             "allowed a plan with a path for every aircraft")
        return Source("strategic-plan", {"set": str(data["set"]),
                                         "scenario": data["scenario"], "paths": paths}, path)
    raise InputError(f"{path}: not a source aamverify export reads: allowed {ALLOWED_FILES}")


# --- flying a source ---------------------------------------------------------------------------


def fly_source(model: Model, source: Source) -> Flight:
    """Fly a source (the collaborative trace with its own protocol file's model)."""
    k, sp = source.kind, source.spec
    try:
        if k == "scenario":
            setup = setup_of(model, str(sp["set"]))
            return fly_case(model, zero_case(setup, setup.family.check_id(int(sp["scenario"]))))
        if k in _CASE_SOURCES:
            return fly_case(model, case_from_json(model, sp["case"]), sp.get("mutant"))
        if k == "strategic-plan":
            return _fly_plan(model, sp, source.origin)
        if k == "collaborative-trace":
            return _fly_trace(sp, source.origin)
    except (KeyError, TypeError) as exc:
        raise InputError(f"{source.origin or k}: a {k} source missing or mistyping {exc}: "
                         "allowed files as aamverify writes them") from None
    raise InputError(f"source kind {k!r}: allowed {', '.join(KINDS_OF_SOURCE)}")


def title_of(source: Source, flight: Flight) -> str:
    """The flight's title in the exports' headers and pictures."""
    where = f"{flight.setup.set_name} scenario {flight.case.scenario}"
    if source.kind == "scenario":
        return f"{where} (aamverify)"
    if source.kind == "strategic-plan":
        return f"{where}: strategic plan flown (aamverify)"
    if source.kind == "collaborative-trace":
        name = flight.setup.protocol.name if flight.setup.protocol else "?"
        return f"{where}: collaborative trace ({name}) flown (aamverify)"
    if KINDS[flight.case.kind].daa_file:
        return f"{where} counterexample (aamverify)"
    return f"{where}, perturbed (aamverify)"


def _fly_plan(model: Model, sp: dict, origin: str) -> Flight:
    set_name, sid = str(sp["set"]), int(sp["scenario"])
    if model.set(set_name).method != "strategic":
        raise InputError(f"{origin}: set {set_name!r} is not a strategic set: allowed a plan "
                         "of a strategic set")
    setup = setup_of(model, set_name)
    setup.family.check_id(sid)
    scenario = setup.family.unrank(sid)
    plan = Plan(tuple(tuple(int(c) for c in p) for p in sp["paths"]))
    bad = check_plan(setup.family.lattice, scenario, plan)
    if bad:
        raise InputError(f"{origin}: the plan fails the checker for {set_name} scenario {sid}: "
                         f"{bad[0].detail}")
    return fly_cell_schedules(setup, zero_case(setup, sid),
                              strategic_schedules(plan, model.cell_time_s))


def _fly_trace(sp: dict, origin: str) -> Flight:
    fd, tmp = tempfile.mkstemp(suffix=".json")  # load_trace reads a file
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as fh:
            json.dump(sp["trace"], fh)
        trace, data = load_trace(tmp)
    finally:
        os.unlink(tmp)
    differ = recorded_differences(trace, data)
    if differ:
        raise InputError(f"{origin}: the trace's recorded {' and '.join(differ)} differ from "
                         "its replay: allowed a trace file as written")
    protocol = trace.protocol
    model = protocol.model
    inst = trace.instance
    scenario = Scenario(tuple(Mission(int(o), int(d)) for o, d in
                              zip(inst.origin, inst.dest, strict=True)),
                        bool(inst.is_intruder.any()))
    schedules = schedules_of_play(trace.events, inst, scenario, model.cell_time_s,
                                  protocol.timing.ticks_per_cell, model.intruder.appear_time_s,
                                  model.intruder.retry_wait_s, trace.status != sem.OK)
    setup = setup_of(model, trace.set_name, protocol_file=protocol.source)
    sid = trace.scenario_id if trace.scenario_id is not None else 0
    return fly_cell_schedules(setup, zero_case(setup, sid), schedules,
                              scenario=scenario)
