"""Discrete traces of the Collaborative protocol: build, export, read back and replay.

A trace file holds everything a replay needs — the protocol file and its rules, the missions,
the timing (departure ticks and the intruder's schedule), the priority ranks, the strategic
plans of ``collab_rec``'s regulars — and the step-by-step events. Replaying plays the same
instance again and demands the same events, so a counterexample is checkable by anyone.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from aamverify.collaborative import semantics as sem
from aamverify.collaborative.explicit import Instance, initial_headings, play, tables_of
from aamverify.collaborative.protocol import Protocol, load_protocol
from aamverify.errors import InputError

FORMAT = "aamverify-collaborative-trace/1"


@dataclass(frozen=True)
class Trace:
    """One play: the instance and its events (tick, aircraft, kind, cell, other)."""

    protocol: Protocol
    set_name: str
    scenario_id: int | None
    timing: str
    instance: Instance
    status: int
    events: np.ndarray

    @property
    def violated(self) -> str | None:
        return None if self.status == sem.OK else sem.PROPERTY_OF[self.status]

    @property
    def verdict_text(self) -> str:
        if self.status == sem.OK:
            return "every aircraft arrived; no violation"
        last = self.events[-1]
        return (f"{sem.EVENT_NAMES[self.status]} ({self.violated}) at tick {last[0]} by "
                f"V{last[1]} in cell {last[3]}")

    def arrivals(self) -> dict[int, int]:
        return {int(e[1]): int(e[0]) for e in self.events if e[2] == sem.ARRIVE}

    def extra_cells(self) -> list[int | None]:
        """Cells flown beyond each aircraft's hex distance (None if it did not arrive)."""
        tb = tables_of(self.protocol)
        q = self.protocol.timing.ticks_per_cell
        start = {int(e[1]): int(e[0]) for e in self.events if e[2] == sem.APPEAR}
        arr = self.arrivals()
        out: list[int | None] = []
        for i in range(len(self.instance.origin)):
            if i in arr:
                d = int(tb.distance[self.instance.origin[i], self.instance.dest[i]])
                out.append((arr[i] - start[i]) // q - d)
            else:
                out.append(None)
        return out

    def to_json(self) -> dict:
        q = self.protocol.timing.ticks_per_cell
        tick_s = self.protocol.model.cell_time_s / q
        inst = self.instance
        return {
            "format": FORMAT,
            "protocol": {"file": self.protocol.source, "name": self.protocol.name,
                         "rules": _plain(self.protocol.rules.__dict__),
                         "timing": _plain(self.protocol.timing.__dict__)},
            "set": self.set_name, "scenario": self.scenario_id, "timing": self.timing,
            "ticks_per_cell": q, "tick_s": round(tick_s, 6),
            "aircraft": [{"id": f"V{i}", "origin": int(inst.origin[i]),
                          "destination": int(inst.dest[i]),
                          "role": "intruder" if inst.is_intruder[i] else "regular",
                          "priority_rank": int(inst.rank[i]),
                          "attempts_ticks": [int(t) for t in inst.attempts[i] if t >= 0],
                          "plan": [int(c) for c in inst.plan[i] if c >= 0] or None}
                         for i in range(len(inst.origin))],
            "result": {"status": "ok" if self.status == sem.OK else
                       sem.EVENT_NAMES[self.status], "property": self.violated,
                       "summary": self.verdict_text, "extra_cells": self.extra_cells()},
            "events": [{"tick": int(e[0]), "time_s": round(float(e[0]) * tick_s, 3),
                        "aircraft": f"V{e[1]}", "event": sem.EVENT_NAMES[e[2]],
                        "cell": int(e[3]),
                        "other": None if e[4] < 0 else (f"V{e[4]}" if e[2] in _OTHER_IS_AIRCRAFT
                                                        else int(e[4]))}
                       for e in self.events],
        }


_OTHER_IS_AIRCRAFT = (sem.PREEMPTED, sem.CELL_CLASH, sem.EDGE_CLASH)


def _plain(d: dict) -> dict:
    return {k: list(v) if isinstance(v, tuple) else v for k, v in d.items()}


def make_trace(protocol: Protocol, set_name: str, scenario_id: int | None, timing: str,
               inst: Instance) -> Trace:
    status, events = play(protocol, inst)
    return Trace(protocol, set_name, scenario_id, timing, inst, status, events)


def write_trace(trace: Trace, path: str | Path) -> None:
    """Write a trace file whole (temporary file, then rename)."""
    path = Path(path)
    tmp = path.with_name(path.name + ".partial")
    tmp.write_text(json.dumps(trace.to_json(), indent=1) + "\n", encoding="utf-8")
    tmp.replace(path)


def read_trace(path: str | Path) -> tuple[Trace, list[dict]]:
    """Rebuild a trace's instance from its file and replay it; returns the replay and the
    file's recorded events (the caller compares them)."""
    src = str(path)
    try:
        data = json.loads(Path(path).read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise InputError(f"{src}: no such trace file") from None
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise InputError(f"{src}: not a readable JSON trace file ({exc})") from None
    if not isinstance(data, dict) or data.get("format") != FORMAT:
        raise InputError(f"{src}: not an aamverify collaborative trace: allowed files with "
                         f'"format": "{FORMAT}"')
    try:
        proto = data["protocol"]
        protocol = load_protocol(proto["file"])
        if _plain(protocol.rules.__dict__) != proto["rules"]:
            raise InputError(f"{src}: the protocol file {proto['file']} has changed since the "
                             "trace was written: its rules differ")
        aircraft = data["aircraft"]
        n = len(aircraft)
        origin = np.array([a["origin"] for a in aircraft], dtype=np.int64)
        dest = np.array([a["destination"] for a in aircraft], dtype=np.int64)
        width = max(len(a["attempts_ticks"]) for a in aircraft)
        attempts = np.full((n, width), -1, dtype=np.int64)
        plan_len = max([len(a["plan"] or []) for a in aircraft] + [1])
        plan = np.full((n, plan_len), -1, dtype=np.int64)
        for i, a in enumerate(aircraft):
            attempts[i, :len(a["attempts_ticks"])] = a["attempts_ticks"]
            plan[i, :len(a["plan"] or [])] = a["plan"] or []
        n_cells = tables_of(protocol).distance.shape[0]
        if ((origin < 0) | (origin >= n_cells) | (dest < 0) | (dest >= n_cells)).any():
            raise InputError(f"{src}: a mission cell is off the lattice: allowed "
                             f"0..{n_cells - 1}")
        inst = Instance(origin, dest, initial_headings(tables_of(protocol), origin, dest),
                        np.array([a["priority_rank"] for a in aircraft], dtype=np.int64),
                        attempts,
                        np.array([a["role"] == "intruder" for a in aircraft], dtype=np.int64),
                        plan)
        recorded = data["events"]
    except (KeyError, TypeError, ValueError) as exc:
        raise InputError(f"{src}: malformed trace file (missing or bad field: {exc})") from None
    trace = make_trace(protocol, data.get("set", "?"), data.get("scenario"),
                       data.get("timing", "?"), inst)
    return trace, recorded
