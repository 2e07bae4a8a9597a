"""Replay files: a flown source with the model file's hash, the code version and the sha256 of
its trajectory arrays, so that anyone can fly it again and get the same bits
(``aamverify simulate --replay``), or one InputError naming what differs.
"""

from __future__ import annotations

import hashlib
from pathlib import Path

import numpy as np

from aamverify import __version__
from aamverify.errors import InputError
from aamverify.exchange.sources import (
    REPLAY_FORMAT,
    Source,
    fly_source,
    load_source,
    read_json,
    title_of,
)
from aamverify.execution.provenance import model_sha256
from aamverify.flight.kinds import Flight
from aamverify.flight.kinematics import Trajectory
from aamverify.model import Model, default_models_dir, load_model

__all__ = ["replay", "replay_record", "trajectory_digest"]


def trajectory_digest(traj: Trajectory) -> str:
    """sha256 of every array of a trajectory and its wind: equal exactly when bit for bit."""
    h = hashlib.sha256()
    for a in (traj.state, traj.turn, traj.turn_time, traj.end_step, traj.arrived, traj.alert,
              traj.speed, np.asarray(traj.wind, dtype=np.float64)):
        arr = np.ascontiguousarray(a)
        h.update(str((arr.dtype.str, arr.shape)).encode())
        h.update(arr.tobytes())
    return h.hexdigest()


def _model_sha256(model: Model) -> str:
    """A loaded model's file hash, with the file it builds on (:func:`model_sha256`)."""
    return model_sha256(model.source, model.base_source)


def _code_version() -> str:
    return f"aamverify {__version__}"


def replay_record(source: Source, flight: Flight) -> dict:
    """The replay file of a flown source."""
    model = flight.setup.model
    m = flight.metrics
    return {"format": REPLAY_FORMAT, "code_version": _code_version(),
            "model": {"file": str(Path(model.source).resolve()),
                      "sha256": _model_sha256(model)},
            "source": {"kind": source.kind, "spec": source.spec},
            "title": title_of(source, flight),
            "trajectory_sha256": trajectory_digest(flight.trajectory),
            "result": {"hmd_m": float(m.hmd_m), "hmd_time_s": float(m.hmd_time_s),
                       "timeout": bool(m.timeout), "excursion": bool(m.excursion),
                       "n_arrived": int(m.arrived.sum())}}


def _read_replay(path: str) -> dict:
    data = read_json(path)
    if not (isinstance(data, dict) and data.get("format") == REPLAY_FORMAT):
        raise InputError(f"{path}: not a replay file: allowed a file written by aamverify "
                         f'export --format json ("format": "{REPLAY_FORMAT}")')
    return data


def is_replay_file(path: str) -> bool:
    """Whether ``path`` is a replay file (a JSON object of :data:`REPLAY_FORMAT`)."""
    try:
        data = read_json(path)
    except InputError:
        return False
    return isinstance(data, dict) and data.get("format") == REPLAY_FORMAT


def replay_model(path: str, model_file: str | None = None) -> Model:
    """The model a replay file was written with: ``model_file``, else its recorded file, else
    (a tree moved or cloned elsewhere) the file of that name among the package's models;
    InputError unless its hash is the recorded one."""
    recorded = _read_replay(path).get("model") or {}
    mfile = model_file or recorded.get("file")
    if model_file is None and isinstance(mfile, str) and not Path(mfile).is_file():
        here = _moved(mfile)
        mfile = here if here is not None else mfile
    if not isinstance(mfile, str) or not Path(mfile).is_file():
        raise InputError(f"{path}: its model file {mfile!r} is not there: allowed --model FILE "
                         "naming the model file it was written with")
    model = load_model(mfile)
    got = _model_sha256(model)
    if got != recorded.get("sha256"):
        raise InputError(f"{path}: model file {mfile} has sha256 {got[:12]}…, the replay file "
                         f"was written with {str(recorded.get('sha256'))[:12]}…: the model has "
                         "changed; allowed the model file the replay was written with")
    return model


def _moved(recorded: str) -> str | None:
    """The recorded model file's place in this tree: its path below a ``models`` folder,
    under the package's models folder (the hash is checked by the caller)."""
    parts = Path(recorded).parts
    if "models" not in parts:
        return None
    last = len(parts) - 1 - parts[::-1].index("models")
    candidate = default_models_dir().joinpath(*parts[last + 1:])
    return str(candidate) if candidate.is_file() else None


def replay(path: str, model_file: str | None = None) -> tuple[dict, Flight]:
    """Fly a replay file's source again: InputError if the model file's hash no longer matches
    (checked first) or the trajectory's digest differs; the record and the flight otherwise."""
    data = _read_replay(path)
    source = load_source(path)
    recorded = data.get("model") or {}
    model = replay_model(path, model_file)
    flight = fly_source(model, source)
    if source.kind == "collaborative-trace":  # flown with its protocol's model: check it too
        pm = flight.setup.model.source
        if _model_sha256(flight.setup.model) != recorded.get("sha256"):
            raise InputError(f"{path}: the trace's protocol builds on {pm}, whose sha256 is not "
                             "the replay file's: allowed the model file it was written with")
    digest = trajectory_digest(flight.trajectory)
    if digest != data.get("trajectory_sha256"):
        raise InputError(f"{path}: the replay DIFFERS from the recorded trajectory (sha256 "
                         f"{digest[:12]}… against {str(data.get('trajectory_sha256'))[:12]}…; "
                         f"written by {data.get('code_version')}, this is {_code_version()}): "
                         "allowed a replay file written by this version of aamverify")
    return data, flight
