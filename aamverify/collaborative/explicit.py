"""The explicit engine: play every configuration under every timing of the family.

One configuration is one call of :func:`aamverify.collaborative.semantics.run`; the exhaustive
loops run inside numba over the family's mission array, so 122,415 configurations × 75 weak
orders take seconds, not hours. Each (configuration, timing, priority order) is played from the
start; no symmetry or caching argument is involved.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from functools import cache

import numba
import numpy as np

from aamverify.collaborative import semantics as sem
from aamverify.collaborative.protocol import Protocol
from aamverify.collaborative.timing import intruder_attempts, uniform_offsets
from aamverify.scenarios import Scenario

MAX_EVENTS = 512


def params(protocol: Protocol) -> np.ndarray:
    """The kernel's parameter vector for a protocol."""
    r, t = protocol.rules, protocol.timing
    p = np.zeros(sem.N_PARAMS, dtype=np.int64)
    p[sem.P_Q] = t.ticks_per_cell
    p[sem.P_H] = r.horizon_cells
    p[sem.P_PREEMPT] = int(r.preemption)
    p[sem.P_NOTIFY] = int(r.notify_preempted)
    p[sem.P_EDGE] = int(r.edge_reservations)
    p[sem.P_EARLY] = t.ticks_per_cell // 2 if r.release == "early" else 0
    p[sem.P_LEAVE] = int(r.may_leave_lattice)
    p[sem.P_HOVER] = int(r.may_hover)
    p[sem.P_WAITS] = int(r.intruder_waits)
    p[sem.P_RESCUE] = int(r.rescue)
    return p


@dataclass(frozen=True)
class Instance:
    """Everything one play needs: missions, timing, priorities, plans, as kernel arrays."""

    origin: np.ndarray
    dest: np.ndarray
    head0: np.ndarray
    rank: np.ndarray
    attempts: np.ndarray
    is_intruder: np.ndarray
    plan: np.ndarray

    def to_json(self) -> dict:
        return {"offsets_ticks": [int(a[0]) for a in self.attempts],
                "intruder_attempts_ticks": [int(x) for x in self.attempts[-1] if x >= 0]
                if self.is_intruder[-1] else None,
                "priority_rank": [int(x) for x in self.rank],
                "plans": [[int(c) for c in row if c >= 0] for row in self.plan]
                if (self.plan >= 0).any() else None}


def initial_headings(tb: sem.Tables, origin: np.ndarray, dest: np.ndarray) -> np.ndarray:
    """Each aircraft starts heading for its destination (R4's tie-break reference)."""
    return np.array([sem.bearing(tb.centroids[o], tb.centroids[d])
                     for o, d in zip(origin, dest, strict=True)], dtype=np.float64)


def instance(protocol: Protocol, scenario: Scenario, offsets: tuple[int, ...] | None = None,
             ranks: np.ndarray | Sequence[int] | None = None,
             plans: tuple[tuple[int, ...], ...] | None = None,
             phase: str = "interleaved") -> Instance:
    """The kernel arrays for one configuration of ``scenario``."""
    tb = tables_of(protocol)
    n = scenario.n_aircraft
    origin = np.array(scenario.origins, dtype=np.int64)
    dest = np.array(scenario.destinations, dtype=np.int64)
    rank = protocol.priority_ranks(n) if ranks is None else np.asarray(ranks, dtype=np.int64)
    regular = n - 1 if scenario.intruder else n
    offs = (0,) * regular if offsets is None else tuple(offsets)
    schedule = None
    if scenario.intruder:
        m, intr, r = protocol.model, protocol.model.intruder, protocol.rules
        schedule = intruder_attempts(intr.appear_time_s, intr.retry_wait_s, m.cell_time_s,
                                     protocol.timing.ticks_per_cell, phase, r.horizon_cells)
    width = 1 if schedule is None else len(schedule)
    attempts = np.full((n, width), -1, dtype=np.int64)
    for i in range(regular):
        attempts[i, 0] = offs[i]
    if schedule is not None:
        attempts[n - 1, :] = schedule
    is_intruder = np.zeros(n, dtype=np.int64)
    if scenario.intruder:
        is_intruder[n - 1] = 1
    length = 1 + max((len(p) for p in plans), default=0) if plans else 1
    plan = np.full((n, length), -1, dtype=np.int64)
    for i, path in enumerate(plans or ()):
        plan[i, :len(path)] = path
    return Instance(origin, dest, initial_headings(tb, origin, dest), rank, attempts,
                    is_intruder, plan)


def tables_of(protocol: Protocol) -> sem.Tables:
    return sem.tables(protocol.model.airspace.radius, protocol.rules.candidates)


def play(protocol: Protocol, inst: Instance) -> tuple[int, np.ndarray]:
    """Play one instance; returns ``(status, log rows)``."""
    tb = tables_of(protocol)
    log = np.zeros((MAX_EVENTS, 5), dtype=np.int64)
    status, m = sem.run(tb.candidates, tb.headings, tb.distance, tb.inside, inst.origin, inst.dest,
                   inst.head0, inst.rank, inst.attempts, inst.is_intruder, inst.plan,
                   params(protocol), log)
    return int(status), log[:min(m, MAX_EVENTS)].copy()


def offsets_table(protocol: Protocol, n: int) -> np.ndarray:
    return np.array(uniform_offsets(protocol.timing.uniform_offsets, n), dtype=np.int64)


@numba.njit(parallel=True)  # not cached: numba cannot see edits to the kernel it inlines
def _explore(cand, heads, dist, inside, bearing, missions, plans, attempts, is_intruder, ranks,
             p, status, extra, worst):
    """Play every (configuration s, timing w, priority order r); write status and cost."""
    n_s, n = missions.shape[0], missions.shape[1]
    q = p[sem.P_Q]
    for s in numba.prange(n_s):
        log = np.zeros((MAX_EVENTS, 5), dtype=np.int64)
        origin = missions[s, :, 0].copy()
        dest = missions[s, :, 1].copy()
        head0 = np.empty(n, dtype=np.float64)
        for i in range(n):
            head0[i] = bearing[origin[i], dest[i]]
        plan = plans[s]
        for w in range(attempts.shape[0]):
            for r in range(ranks.shape[0]):
                st, m = sem.run(cand, heads, dist, inside, origin, dest, head0, ranks[r],
                                attempts[w], is_intruder, plan, p, log)
                status[s, w, r] = st
                if st == sem.OK:
                    start = np.zeros(n, dtype=np.int64)
                    total = 0
                    most = 0
                    for e in range(min(m, MAX_EVENTS)):
                        a = log[e, 1]
                        if log[e, 2] == sem.APPEAR:
                            start[a] = log[e, 0]
                        elif log[e, 2] == sem.ARRIVE:
                            more = (log[e, 0] - start[a]) // q - dist[origin[a], dest[a]]
                            total += more
                            most = max(most, more)
                    extra[s, w, r] = total
                    worst[s, w, r] = most


def bearing_table(tb: sem.Tables) -> np.ndarray:
    n = tb.centroids.shape[0]
    return np.array([[sem.bearing(tb.centroids[a], tb.centroids[b]) if a != b else 0.0
                      for b in range(n)] for a in range(n)], dtype=np.float64)


@dataclass(frozen=True)
class Exploration:
    """Statuses and costs of every play: arrays indexed (configuration, timing, priority)."""

    status: np.ndarray
    extra_cells: np.ndarray
    worst_cells: np.ndarray


def explore(protocol: Protocol, missions: np.ndarray, attempts: np.ndarray,
            is_intruder: np.ndarray, ranks: np.ndarray, plans: np.ndarray | None = None,
            ) -> Exploration:
    """Play ``missions`` (S, n, 2) under every timing row of ``attempts`` (W, n, A) and every
    priority row of ``ranks`` (P, n); ``plans`` (S, n, L) are strategic plans to keep to."""
    tb = tables_of(protocol)
    s, n = missions.shape[:2]
    if plans is None:
        plans = np.full((s, n, 1), -1, dtype=np.int64)
    shape = (s, attempts.shape[0], ranks.shape[0])
    status = np.empty(shape, dtype=np.int8)
    extra = np.zeros(shape, dtype=np.int16)
    worst = np.zeros(shape, dtype=np.int16)
    _explore(tb.candidates, tb.headings, tb.distance, tb.inside, _bearings(protocol),
             np.ascontiguousarray(missions, dtype=np.int64), np.ascontiguousarray(plans),
             np.ascontiguousarray(attempts, dtype=np.int64), is_intruder.astype(np.int64),
             np.ascontiguousarray(ranks, dtype=np.int64), params(protocol), status, extra,
             worst)
    return Exploration(status, extra, worst)


@cache
def _bearing_table(radius: int, candidates: str) -> np.ndarray:
    return bearing_table(sem.tables(radius, candidates))


def _bearings(protocol: Protocol) -> np.ndarray:
    return _bearing_table(protocol.model.airspace.radius, protocol.rules.candidates)


def mission_cells(family, ids: np.ndarray | None = None) -> np.ndarray:
    """(S, n, 2) origin and destination cells of a uniform family's scenarios."""
    table = np.array([(m.origin, m.destination) for m in family.missions], dtype=np.int64)
    return table[family.mission_array(ids)]
