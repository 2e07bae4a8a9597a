"""The explicit engine: play every configuration under every timing of the family.

One configuration is one call of :func:`aamverify.collaborative.explicit.semantics.run`; the
exhaustive loops run inside numba over the family's mission array, so 122,415 configurations × 75
weak orders take seconds, not hours. Each (configuration, timing, priority order) is played from the
start; no symmetry or caching argument is involved.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass
from functools import cache

import numba
import numpy as np

from aamverify.collaborative.configs import Configs
from aamverify.collaborative.explicit import semantics as sem
from aamverify.collaborative.explicit.instance import Instance, tables_of
from aamverify.collaborative.lattice import bearing_table, tables
from aamverify.collaborative.protocol import Protocol
from aamverify.collaborative.result import EngineResult
from aamverify.collaborative.vocabulary import KINDS, PART_KINDS, PROPERTIES
from aamverify.verdict import Verdict

__all__ = ["KIND_CODES", "MAX_EVENTS", "Exploration", "explicit_engine", "exploration_summary",
           "explore", "kind_codes", "params", "play"]

MAX_EVENTS = 512

#: ``[protocol] leader_guard`` (the progress variant's R10) as the kernel's ``P_GUARD`` code.
GUARD_CODES = {"off": 0, "leader": 1, "higher": 2}


def kind_codes(kinds: tuple[str, ...]) -> tuple[int, ...]:
    """The kernel's status codes of violation ``kinds`` (the vocabulary's names)."""
    return tuple(sem.EVENT_NAMES.index(k) for k in kinds)



#: The kernel's status codes of each property's violations.
KIND_CODES = {p: kind_codes(KINDS[p]) for p in PROPERTIES}


def params(protocol: Protocol) -> np.ndarray:
    """The kernel's parameter vector for a protocol."""
    r, t = protocol.rules, protocol.ticks
    p = np.zeros(sem.N_PARAMS, dtype=np.int64)
    p[sem.P_Q] = t.q
    p[sem.P_H] = r.horizon_cells
    p[sem.P_PREEMPT] = int(r.preemption)
    p[sem.P_NOTIFY] = int(r.notify_preempted)
    p[sem.P_EDGE] = int(r.edge_reservations)
    p[sem.P_EARLY] = t.e
    p[sem.P_LEAVE] = int(r.may_leave_lattice)
    p[sem.P_HOVER] = int(r.may_hover)
    p[sem.P_WAITS] = int(r.intruder_waits)
    p[sem.P_RESCUE] = int(r.rescue)
    p[sem.P_GUARD] = GUARD_CODES[r.leader_guard]
    p[sem.P_PUSH] = int(r.leader_push)
    return p


def play(protocol: Protocol, inst: Instance) -> tuple[int, np.ndarray]:
    """Play one instance; returns ``(status, log rows)``."""
    tb = tables_of(protocol)
    log = np.zeros((MAX_EVENTS, 5), dtype=np.int64)
    status, m = sem.run(tb.candidates, tb.headings, tb.distance, tb.inside, inst.origin, inst.dest,
                   inst.head0, inst.rank, inst.attempts, inst.is_intruder, inst.plan,
                   params(protocol), log)
    return int(status), log[:min(m, MAX_EVENTS)].copy()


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
    return bearing_table(tables(radius, candidates))


def _bearings(protocol: Protocol) -> np.ndarray:
    return _bearing_table(protocol.model.airspace.radius, protocol.rules.candidates)


def explicit_engine(protocol: Protocol, configs: Configs,
                    explore_with: Callable[[Protocol, Configs], Exploration] | None = None
                    ) -> tuple[EngineResult, Exploration]:
    """Every play of ``configs`` by the kernel (here, or by ``explore_with``, e.g. batched on
    a cluster): a verdict per property and per part of termination, the first violating play
    of each property as its witness."""
    start = time.perf_counter()
    ex = (explore_with(protocol, configs) if explore_with is not None else
          explore(protocol, configs.missions, configs.attempts, configs.is_intruder,
                  configs.ranks, configs.plans))
    verdicts: dict[str, Verdict] = {}
    witnesses: dict[str, dict | None] = {}
    for prop in PROPERTIES:
        hits = np.argwhere(np.isin(ex.status, KIND_CODES[prop]))
        if len(hits):
            s, w, r = (int(x) for x in hits[0])
            verdicts[prop] = Verdict.COUNTEREXAMPLE
            witnesses[prop] = {"missions": configs.missions[s].tolist(), "timing": w,
                               "priority": r, "config": s}
        else:
            verdicts[prop] = Verdict.PROVED
            witnesses[prop] = None
    detail = (f"played all {configs.coverage()['plays']:,} (configuration, timing, priority) "
              "combinations to the end")
    parts = {part: Verdict.COUNTEREXAMPLE
             if np.isin(ex.status, kind_codes(kinds)).any() else Verdict.PROVED
             for part, kinds in PART_KINDS.items()}
    return (EngineResult("explicit", verdicts, witnesses, int(ex.status.size),
                         time.perf_counter() - start, detail, parts), ex)


def exploration_summary(ex: Exploration, configs: Configs) -> dict:
    """Counts by outcome and the cost of the plays that completed."""
    st = ex.status
    outcomes = {}
    for k in np.unique(st):
        name = "ok" if k == sem.OK else sem.EVENT_NAMES[int(k)]
        outcomes[name] = {"plays": int((st == k).sum()),
                          "configurations": int((st == k).any(axis=(1, 2)).sum())}
    ok = st == sem.OK
    n = configs.missions.shape[1]
    cost = {}
    if ok.any():
        cost = {"mean_extra_cells_per_aircraft": round(float(ex.extra_cells[ok].mean()) / n, 4),
                "worst_extra_cells_one_aircraft": int(ex.worst_cells[ok].max()),
                "completed_plays": int(ok.sum())}
    return {"outcomes": outcomes, "cost": cost}
