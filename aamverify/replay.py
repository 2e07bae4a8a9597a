"""What aamverify can export and replay: a *source* (a campaign scenario, a fuzz counterexample,
a strategic plan, a collaborative trace), flown in the continuous simulator, written in any of
:data:`EXPORT_FORMATS`.

- **Sources.** :func:`scenario_source` (a scenario of any set, unperturbed: the campaign's
  flight); :func:`load_source` reads a file: a counterexample of ``aamverify fuzz`` (a DAA case,
  or a cell case of :mod:`aamverify.fuzz_cells`), a plan of ``plan strategic --json``, a trace
  of ``simulate collaborative --out``, or a replay file (below). The cell sources are flown
  continuously by :mod:`aamverify.sim_cells`. Anything else is one InputError.
- **Replay files** (``json``): the source (set, scenario, aircraft, perturbations, noise seed;
  for a plan or a trace the plan or the trace itself), the model file's path and sha256, the
  code version, and the sha256 of the trajectory arrays. :func:`replay` flies the source again
  and compares the digest: the same bits, or an InputError naming what differs; a model file
  whose hash no longer matches is refused before anything is flown.
- **Formats**: ``json`` (the replay file), the text formats of :mod:`aamverify.export`
  (``csv``, ``kml``, ``daa``, ``geojson``, ``scn``), ``png`` (the paper's Fig. 5 picture) and
  ``gif`` (the same flight animated, :func:`aamverify.report.animate_trajectories`).
  ``daa`` (DAIDALUS's traffic file, for ``DaidalusAlerting``) is for the DAA sources only.
"""

from __future__ import annotations

import hashlib
import json
import os
import tempfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from aamverify.airspace import HexLattice
from aamverify.errors import InputError
from aamverify.metrics import ScenarioMetrics
from aamverify.model import Model, load_model
from aamverify.scenarios import Scenario
from aamverify.sim import Trajectory

__all__ = [
    "EXPORT_FORMATS",
    "FORMAT",
    "KINDS",
    "Flown",
    "Source",
    "export_source",
    "fly_source",
    "formats_of",
    "load_source",
    "replay",
    "replay_record",
    "scenario_source",
    "trajectory_digest",
]

FORMAT = "aamverify-replay/1"
EXPORT_FORMATS = ("json", "csv", "kml", "daa", "geojson", "scn", "png", "gif")
KINDS = ("scenario", "fuzz-case", "rec-case", "cell-case", "strategic-plan",
         "collaborative-trace")
_DAA_KINDS = ("fuzz-case", "rec-case")
ALLOWED_FILES = ("a replay file (export --format json), a counterexample of aamverify fuzz, a "
                 "plan of plan strategic --json, a trace of simulate collaborative --out")


@dataclass(frozen=True)
class Source:
    """What to fly: ``kind`` (one of :data:`KINDS`) and its JSON-able ``spec``."""

    kind: str
    spec: dict
    origin: str = ""

    @property
    def is_daa(self) -> bool:
        return self.kind in _DAA_KINDS or (self.kind == "scenario"
                                           and bool(self.spec.get("daa")))


@dataclass(frozen=True)
class Flown:
    """A source flown: the trajectory and what the writers need beside it."""

    trajectory: Trajectory
    names: tuple[str, ...]
    lattice: HexLattice
    scenario: Scenario
    metrics: ScenarioMetrics
    cell_paths: tuple[tuple[int, ...], ...] | None  # the cell methods' schedules
    held: tuple[tuple[str, int, float, float], ...]  # (aircraft, cell, from_s, until_s)
    title: str
    model: Model


def scenario_source(model: Model, set_name: str, scenario_id: int) -> Source:
    """A scenario of any set of the model, unperturbed (the campaign's flight)."""
    from aamverify.scenarios import family_of

    spec = model.set(set_name)
    family_of(model, set_name).check_id(scenario_id)
    return Source("scenario", {"set": set_name, "scenario": int(scenario_id),
                               "daa": spec.method == "daa"}, f"{set_name} scenario {scenario_id}")


def formats_of(source: Source) -> tuple[str, ...]:
    """The formats a source can give."""
    return EXPORT_FORMATS if source.is_daa else tuple(f for f in EXPORT_FORMATS if f != "daa")


def _read_json(path: str) -> object:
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
    from aamverify.collaborative.explicit.trace import FORMAT as TRACE_FORMAT
    from aamverify.fuzz_cells import CELL_SETS
    from aamverify.fuzz_rec import is_rec_case

    data = _read_json(path)
    if isinstance(data, dict) and data.get("format") == FORMAT:
        src = data.get("source")
        if not (isinstance(src, dict) and src.get("kind") in KINDS
                and isinstance(src.get("spec"), dict)):
            raise InputError(f"{path}: a replay file without a readable source: allowed "
                             f"source.kind one of {', '.join(KINDS)} and a source.spec object")
        return Source(src["kind"], src["spec"], path)
    if isinstance(data, dict) and data.get("format") == TRACE_FORMAT:
        return Source("collaborative-trace", {"trace": data}, path)
    if isinstance(data, dict) and isinstance(data.get("case"), dict):
        case = data["case"]
        kind = ("rec-case" if is_rec_case(case) else
                "cell-case" if case.get("set_name") in CELL_SETS else "fuzz-case")
        return Source(kind, {"case": case, "mutant": data.get("mutant")}, path)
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


def _cell_flown(model, setup, scenario, flight, m, title) -> Flown:
    held = []
    half = setup.family.lattice.spacing / setup.flight.speed_mps / 2
    for i, s in enumerate(flight.schedules):
        for k, (c, t) in enumerate(zip(s.cells, s.times, strict=True)):
            if np.isfinite(t):
                held.append((f"V{i}", int(c), float(t if k == 0 else t - half),
                             float(t + half)))
    return Flown(flight.trajectory, tuple(f"V{i}" for i in range(len(flight.schedules))),
                 setup.family.lattice, scenario, m,
                 tuple(tuple(s.cells) for s in flight.schedules), tuple(held), title, model)


def fly_source(model: Model, source: Source) -> Flown:
    """Fly a source (the collaborative trace with its own protocol file's model)."""
    k, sp = source.kind, source.spec
    try:
        if k == "scenario":
            return _fly_scenario(model, sp)
        if k == "fuzz-case":
            return _fly_fuzz(model, sp)
        if k == "rec-case":
            return _fly_rec(model, sp)
        if k == "cell-case":
            return _fly_cell_case(model, sp)
        if k == "strategic-plan":
            return _fly_plan(model, sp, source.origin)
        if k == "collaborative-trace":
            return _fly_trace(sp, source.origin)
    except (KeyError, TypeError) as exc:
        raise InputError(f"{source.origin or k}: a {k} source missing or mistyping {exc}: "
                         "allowed files as aamverify writes them") from None
    raise InputError(f"source kind {k!r}: allowed {', '.join(KINDS)}")


def _fly_scenario(model: Model, sp: dict) -> Flown:
    from aamverify.campaign import campaign_setup, simulate_scenario

    set_name, sid = str(sp["set"]), int(sp["scenario"])
    setup = campaign_setup(model, set_name)
    setup.family.check_id(sid)
    title = f"{set_name} scenario {sid} (aamverify)"
    if setup.recovery:
        from aamverify.fuzz_rec import RecCase

        n_reg = setup.family.n_aircraft - 1
        return _fly_rec(model, {"case": RecCase(set_name, sid, tuple(range(n_reg))).to_json()},
                        title)
    if setup.method == "daa":
        scenario, traj, m = simulate_scenario(setup, sid)
        return Flown(traj, tuple(f"V{i}" for i in range(traj.n_aircraft)),
                     setup.family.lattice, scenario, m, None, (), title, model)
    from aamverify.fuzz_cells import CellCase, fly_cell_case

    setup, _, flight, m, _ = fly_cell_case(model, CellCase(set_name, sid))
    return _cell_flown(model, setup, setup.family.unrank(sid), flight, m, title)


def _fly_fuzz(model: Model, sp: dict) -> Flown:
    from aamverify.campaign import daa_family
    from aamverify.fuzz import Case, fly_case

    case = Case.from_json(sp["case"])
    _, traj, m = fly_case(model, case, sp.get("mutant"))
    family = daa_family(model, case.set_name)
    full = family.unrank(case.scenario)
    scenario = Scenario(tuple(full.missions[i] for i in case.aircraft))
    return Flown(traj, tuple(f"V{i}" for i in case.aircraft), family.lattice, scenario,
                 m, None, (), f"{case.set_name} scenario {case.scenario} counterexample "
                 "(aamverify)", model)


def _fly_rec(model: Model, sp: dict, title: str | None = None) -> Flown:
    from aamverify.fuzz_rec import RecCase, fly_rec_case

    case = RecCase.from_json(sp["case"])
    setup, full, flight, m = fly_rec_case(model, case, sp.get("mutant"))
    n = full.n_aircraft
    scenario = Scenario(tuple(full.missions[i] for i in case.regulars) + (full.missions[-1],),
                        True)
    return Flown(flight.trajectory, tuple(f"V{i}" for i in case.regulars) + (f"V{n - 1}",),
                 setup.family.lattice, scenario, m, None, (),
                 title or f"{case.set_name} scenario {case.scenario} counterexample (aamverify)",
                 model)


def _fly_cell_case(model: Model, sp: dict) -> Flown:
    from aamverify.fuzz_cells import CellCase, fly_cell_case

    case = CellCase.from_json(sp["case"])
    setup, _, flight, m, _ = fly_cell_case(model, case)
    return _cell_flown(model, setup, setup.family.unrank(case.scenario), flight, m,
                       f"{case.set_name} scenario {case.scenario}, perturbed (aamverify)")


def _fly_plan(model: Model, sp: dict, origin: str) -> Flown:
    from aamverify.campaign import campaign_setup
    from aamverify.cell_guidance import strategic_schedules
    from aamverify.sim_cells import fly_schedules, measure_flight
    from aamverify.strategic.plan import Plan, check_plan

    set_name, sid = str(sp["set"]), int(sp["scenario"])
    if model.set(set_name).method != "strategic":
        raise InputError(f"{origin}: set {set_name!r} is not a strategic set: allowed a plan "
                         "of a strategic set")
    setup = campaign_setup(model, set_name)
    setup.family.check_id(sid)
    scenario = setup.family.unrank(sid)
    plan = Plan(tuple(tuple(int(c) for c in p) for p in sp["paths"]))
    bad = check_plan(setup.family.lattice, scenario, plan)
    if bad:
        raise InputError(f"{origin}: the plan fails the checker for {set_name} scenario {sid}: "
                         f"{bad[0].detail}")
    flight = fly_schedules(setup.family.lattice,
                           strategic_schedules(plan, model.cell_time_s), setup.flight)
    return _cell_flown(model, setup, scenario, flight, measure_flight(flight, setup.metrics),
                       f"{set_name} scenario {sid}: strategic plan flown (aamverify)")


def _fly_trace(sp: dict, origin: str) -> Flown:
    from aamverify.campaign import campaign_setup
    from aamverify.cell_guidance import schedules_of_play
    from aamverify.collaborative.explicit import semantics as sem
    from aamverify.collaborative.explicit.trace import load_trace, recorded_differences
    from aamverify.scenarios import Mission
    from aamverify.sim_cells import fly_schedules, measure_flight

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
    setup = campaign_setup(model, trace.set_name, protocol_file=protocol.source)
    flight = fly_schedules(setup.family.lattice, schedules, setup.flight)
    return _cell_flown(model, setup, scenario, flight, measure_flight(flight, setup.metrics),
                       f"{trace.set_name} scenario {trace.scenario_id}: collaborative trace "
                       f"({protocol.name}) flown (aamverify)")


# --- replay files ------------------------------------------------------------------------------


def trajectory_digest(traj: Trajectory) -> str:
    """sha256 of every array of a trajectory and its wind: equal exactly when bit for bit."""
    h = hashlib.sha256()
    for a in (traj.state, traj.turn, traj.turn_time, traj.end_step, traj.arrived, traj.alert,
              traj.speed, np.asarray(traj.wind, dtype=np.float64)):
        arr = np.ascontiguousarray(a)
        h.update(str((arr.dtype.str, arr.shape)).encode())
        h.update(arr.tobytes())
    return h.hexdigest()


def _file_sha256(path: str) -> str:
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def _code_version() -> str:
    from aamverify import __version__

    return f"aamverify {__version__}"


def replay_record(source: Source, flown: Flown) -> dict:
    """The replay file of a flown source."""
    model_file = flown.model.source
    m = flown.metrics
    return {"format": FORMAT, "code_version": _code_version(),
            "model": {"file": str(Path(model_file).resolve()),
                      "sha256": _file_sha256(model_file)},
            "source": {"kind": source.kind, "spec": source.spec},
            "title": flown.title,
            "trajectory_sha256": trajectory_digest(flown.trajectory),
            "result": {"hmd_m": float(m.hmd_m), "hmd_time_s": float(m.hmd_time_s),
                       "timeout": bool(m.timeout), "excursion": bool(m.excursion),
                       "n_arrived": int(m.arrived.sum())}}


def replay(path: str, model_file: str | None = None) -> tuple[dict, Flown]:
    """Fly a replay file's source again: InputError if the model file's hash no longer matches
    (checked first) or the trajectory's digest differs; the record and the flight otherwise."""
    data = _read_json(path)
    if not (isinstance(data, dict) and data.get("format") == FORMAT):
        raise InputError(f"{path}: not a replay file: allowed a file written by aamverify "
                         f'export --format json ("format": "{FORMAT}")')
    source = load_source(path)
    recorded = data.get("model") or {}
    mfile = model_file or recorded.get("file")
    if not isinstance(mfile, str) or not Path(mfile).is_file():
        raise InputError(f"{path}: its model file {mfile!r} is not there: allowed --model FILE "
                         "naming the model file it was written with")
    got = _file_sha256(mfile)
    if got != recorded.get("sha256"):
        raise InputError(f"{path}: model file {mfile} has sha256 {got[:12]}…, the replay file "
                         f"was written with {str(recorded.get('sha256'))[:12]}…: the model has "
                         "changed; allowed the model file the replay was written with")
    model = load_model(mfile)
    flown = fly_source(model, source)
    if source.kind == "collaborative-trace":  # flown with its protocol's model: check it too
        pm = flown.model.source
        if _file_sha256(pm) != recorded.get("sha256"):
            raise InputError(f"{path}: the trace's protocol builds on {pm}, whose sha256 is not "
                             "the replay file's: allowed the model file it was written with")
    digest = trajectory_digest(flown.trajectory)
    if digest != data.get("trajectory_sha256"):
        raise InputError(f"{path}: the replay DIFFERS from the recorded trajectory (sha256 "
                         f"{digest[:12]}… against {str(data.get('trajectory_sha256'))[:12]}…; "
                         f"written by {data.get('code_version')}, this is {_code_version()}): "
                         "allowed a replay file written by this version of aamverify")
    return data, flown


def export_source(model: Model, source: Source, fmt: str, path: str,
                  reference: tuple[float, float] | None = None) -> Flown:
    """Fly a source and write it as ``fmt`` (geodesy about ``reference``, default the model
    file's ``[airspace]`` anchor); InputError for a format it cannot give."""
    from aamverify.export import TEXT_FORMATS, write

    allowed = formats_of(source)
    if fmt not in allowed:
        why = (" (DAIDALUS's traffic file replays a DAA encounter; a cell-method flight has "
               "no DAA)" if fmt == "daa" and fmt in EXPORT_FORMATS else "")
        raise InputError(f"--format {fmt!r}: a {source.kind} source gives {', '.join(allowed)}"
                         f"{why}")
    flown = fly_source(model, source)
    ref = reference or flown.model.airspace.anchor  # the model file's geodetic anchor
    if fmt == "json":
        text = json.dumps(replay_record(source, flown), indent=1) + "\n"
        tmp = f"{path}.partial"
        Path(tmp).write_text(text, encoding="utf-8")
        os.replace(tmp, path)
    elif fmt in TEXT_FORMATS:
        write(flown.trajectory, fmt, path, flown.names, ref, flown.title,
              lattice=flown.lattice, held=flown.held)
    elif fmt == "gif":
        from aamverify.report import animate_trajectories

        tmp = f"{path}.partial.gif"
        animate_trajectories(flown.lattice, flown.trajectory, tmp, flown.names, flown.title,
                             flown.cell_paths)
        os.replace(tmp, path)
    else:  # png
        from aamverify.report import plot_trajectories

        plot_trajectories(flown.lattice, flown.scenario, flown.trajectory, flown.metrics, path,
                          title=flown.title, cell_paths=flown.cell_paths)
    return flown
