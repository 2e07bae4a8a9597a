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

from aamverify.airspace import HexLattice
from aamverify.collaborative.explicit import semantics as sem
from aamverify.collaborative.explicit.engine import play
from aamverify.collaborative.explicit.instance import Instance, initial_headings, tables_of
from aamverify.collaborative.protocol import Protocol, load_protocol
from aamverify.errors import InputError

__all__ = ["FORMAT", "Trace", "load_trace", "make_trace", "read_trace", "recorded_differences",
           "write_trace"]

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
        q = self.protocol.ticks.q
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
        q = self.protocol.ticks.q
        tick_s = self.protocol.model.cell_time_s / q
        inst = self.instance
        return {
            "format": FORMAT,
            "protocol": {"file": self.protocol.source, "name": self.protocol.name,
                         "rules": _plain(self.protocol.rules.__dict__),
                         "timing": _plain(self.protocol.timing.__dict__),
                         "radius": self.protocol.model.airspace.radius,
                         "aircraft": self.protocol.model.aircraft.count},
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


def _int(value: object, what: str, lo: int, hi: int) -> int:
    """A JSON integer (not a bool) in ``lo..hi``, or one InputError naming it."""
    if not isinstance(value, int) or isinstance(value, bool) or not lo <= value <= hi:
        raise InputError(f"{what} {value!r}: allowed an integer in {lo}..{hi}")
    return value


def _cell(value: object, what: str, n_cells: int) -> int:
    if isinstance(value, int) and not isinstance(value, bool) and not 0 <= value < n_cells:
        raise InputError(f"{what} {value!r} is off the lattice: allowed a cell id in "
                         f"0..{n_cells - 1}")
    return _int(value, what, 0, n_cells - 1)


def _cells(value: object, what: str, n_cells: int) -> list[int]:
    if not isinstance(value, list) or not value:
        raise InputError(f"{what} {value!r}: allowed a non-empty list of cell ids")
    return [_cell(c, what, n_cells) for c in value]


def _instance(protocol: Protocol, aircraft: object, src: str) -> Instance:
    """The instance a trace file's ``aircraft`` describe, each field checked against the
    protocol's lattice and horizon before it reaches the kernel."""
    tb = tables_of(protocol)
    n_cells = HexLattice(protocol.model.airspace.radius).n_cells
    # the intruder's last retry can fall one tick past H (timing.intruder_attempts)
    horizon = protocol.ticks.h + 1
    if not isinstance(aircraft, list) or not 1 <= len(aircraft) <= n_cells:
        raise InputError(f"{src}: aircraft: allowed a list of 1..{n_cells} aircraft")
    n = len(aircraft)
    origin, dest, rank, attempts, intruder, plans = [], [], [], [], [], []
    for i, a in enumerate(aircraft):
        at = f"{src}: aircraft {i}"
        if not isinstance(a, dict):
            raise InputError(f"{at}: allowed an object with origin, destination, role, "
                             "priority_rank, attempts_ticks, plan")
        origin.append(_cell(a.get("origin"), f"{at} origin", n_cells))
        dest.append(_cell(a.get("destination"), f"{at} destination", n_cells))
        rank.append(_int(a.get("priority_rank"), f"{at} priority_rank", 0, n - 1))
        if a.get("role") not in ("regular", "intruder"):
            raise InputError(f"{at} role {a.get('role')!r}: allowed regular or intruder")
        intruder.append(a["role"] == "intruder")
        ticks = a.get("attempts_ticks")
        if not isinstance(ticks, list) or not ticks:
            raise InputError(f"{at} attempts_ticks {ticks!r}: allowed a non-empty list of ticks")
        ticks = [_int(t, f"{at} attempts_ticks", 0, horizon) for t in ticks]
        if any(b <= t for t, b in zip(ticks, ticks[1:], strict=False)):
            raise InputError(f"{at} attempts_ticks {ticks}: allowed increasing ticks")
        attempts.append(ticks)
        plan = a.get("plan")
        if plan is not None:
            plan = _cells(plan, f"{at} plan cell", n_cells)
            if plan[0] != origin[-1] or plan[-1] != dest[-1] or any(
                    tb.distance[c, d] != 1 for c, d in zip(plan, plan[1:], strict=False)):
                raise InputError(f"{at} plan {plan}: allowed a path of neighbouring cells "
                                 f"from its origin {origin[-1]} to its destination {dest[-1]}")
        plans.append(plan or [])
    if sorted(rank) != list(range(n)):
        raise InputError(f"{src}: priority_rank {rank}: allowed each of 0..{n - 1} once "
                         "(a priority order)")
    if any(intruder[:-1]):
        raise InputError(f"{src}: an intruder other than the last aircraft: allowed at most one "
                         "intruder, listed last")
    width = max(len(t) for t in attempts)
    att = np.full((n, width), -1, dtype=np.int64)
    plan_arr = np.full((n, max([len(p) for p in plans] + [1])), -1, dtype=np.int64)
    for i in range(n):
        att[i, :len(attempts[i])] = attempts[i]
        plan_arr[i, :len(plans[i])] = plans[i]
    o, d = np.array(origin, dtype=np.int64), np.array(dest, dtype=np.int64)
    return Instance(o, d, initial_headings(tb, o, d), np.array(rank, dtype=np.int64), att,
                    np.array(intruder, dtype=np.int64), plan_arr)


def load_trace(path: str | Path) -> tuple[Trace, dict]:
    """Rebuild a trace's instance from its file and replay it; returns the replay and the
    file's contents as read (``recorded_differences`` compares them). Every field is checked
    where it is read: one InputError names the field and what is allowed."""
    src = str(path)
    try:
        data = json.loads(Path(path).read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise InputError(f"{src}: no such trace file") from None
    except UnicodeDecodeError as exc:
        raise InputError(f"{src}: not UTF-8 text ({exc.reason} at byte {exc.start}): allowed "
                         "a JSON trace file") from None
    except (OSError, ValueError) as exc:  # JSONDecodeError, and integers of > 4300 digits
        raise InputError(f"{src}: not a readable JSON trace file ({exc})") from None
    if not isinstance(data, dict) or data.get("format") != FORMAT:
        raise InputError(f"{src}: not an aamverify collaborative trace: allowed files with "
                         f'"format": "{FORMAT}"')
    proto = data.get("protocol")
    if not isinstance(proto, dict) or not isinstance(proto.get("file"), str):
        raise InputError(f"{src}: protocol: allowed an object naming the protocol file")
    size = {k: _int(proto[k], f"{src}: protocol {k}", 1, 64) for k in ("radius", "aircraft")
            if k in proto}  # absent in traces written before sizes were variable
    protocol = load_protocol(proto["file"], **size)
    if _plain(protocol.rules.__dict__) != proto.get("rules"):
        raise InputError(f"{src}: the protocol file {proto['file']} has changed since the "
                         "trace was written: its rules differ")
    inst = _instance(protocol, data.get("aircraft"), src)
    if not isinstance(data.get("events"), list) or not isinstance(data.get("result"), dict):
        raise InputError(f"{src}: allowed a trace with an events list and a result object")
    sid = data.get("scenario")
    if sid is not None:
        _int(sid, f"{src}: scenario", 0, 2**63 - 1)
    trace = make_trace(protocol, str(data.get("set", "?")), sid, str(data.get("timing", "?")),
                       inst)
    return trace, data


def recorded_differences(trace: Trace, data: dict) -> list[str]:
    """Which recorded parts of a trace file (``events``, ``result``) its replay contradicts."""
    replay = trace.to_json()
    return [k for k in ("events", "result") if replay[k] != data.get(k)]


def read_trace(path: str | Path) -> tuple[Trace, list[dict]]:
    """Rebuild a trace's instance from its file and replay it; returns the replay and the
    file's recorded events (the caller compares them)."""
    trace, data = load_trace(path)
    return trace, data["events"]
