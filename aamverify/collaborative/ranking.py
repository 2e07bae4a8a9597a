"""The leader's ranking function, measured on kernel plays (the explicit engine's side).

Termination by a ranking function (``docs/protocols/collaborative.md``, "Termination by a
ranking function") claims that at every cell time after the departures the measure

    mu = (number of aircraft not yet arrived, the leader's hex distance to its destination)

decreases lexicographically, the *leader* being the highest-priority aircraft in flight: at each
of the leader's entries it either arrives (the first component falls) or is one cell closer
(the second falls). This module checks that claim on every play the kernel makes, by reading
its event log: :func:`leader_failures` counts the leader's entries that do not get closer, and
:func:`explore_ranking` does it for every (configuration, timing, priority order) of a set,
inside numba, as the explicit engine explores. It is the enumeration that cross-checks the
symbolic engines' ranking proof on ``collab_u``.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numba
import numpy as np

from aamverify.collaborative.configs import Configs, Play
from aamverify.collaborative.explicit import semantics as sem
from aamverify.collaborative.explicit.engine import MAX_EVENTS, _bearings, params, play
from aamverify.collaborative.explicit.instance import instance_of, tables_of
from aamverify.collaborative.induction import cpsat_harness, z3_step
from aamverify.collaborative.protocol import Protocol
from aamverify.collaborative.vocabulary import PHASES

__all__ = ["QueryCounts", "RankingCounts", "explore_ranking", "leader_failures", "next_actor",
           "ranking_crosscheck", "z3_state"]


@numba.njit(cache=True, nogil=True)
def _leader(appeared, arrived, rank):
    """The highest-priority aircraft that has appeared and not arrived (-1: none)."""
    lead = -1
    for j in range(rank.shape[0]):
        if appeared[j] == 1 and arrived[j] == 0 and (lead < 0 or rank[j] < rank[lead]):
            lead = j
    return lead


@numba.njit(cache=True, nogil=True)
def leader_failures(log, m, dest, rank, dist):
    """The leader's decisions without progress in one play's log.

    A decision (a ``reserve`` event, first or after a pre-emption) is the *leader's* when its
    aircraft is the highest-priority one that has appeared and not arrived; it fails the
    ranking when the reserved cell is not closer to the aircraft's destination than the cell
    it is in. Only the reservation an aircraft holds when it enters counts (a reservation lost
    to a pre-emption is replaced by the next). Returns ``(in_window, after, first)``: failing
    decisions made while some aircraft has not appeared yet (``in_window``: the departure
    window, where a higher-priority aircraft may still appear and take the lead) and after
    every aircraft has appeared (``after``), the log row of the first ``after`` failure's
    entry (-1 when none), and the most failures of one aircraft in one tenure as leader
    (``after`` ones; a tenure lasts from its first decision as leader to its arrival).
    """
    n = dest.shape[0]
    appeared = np.zeros(n, dtype=np.int64)
    arrived = np.zeros(n, dtype=np.int64)
    cur = np.full(n, -1, dtype=np.int64)
    verdict = np.zeros(n, dtype=np.int64)  # of the held reservation: 0 none/fine, 1, 2 failing
    in_window = 0
    after = 0
    first = -1
    tenure = np.zeros(n, dtype=np.int64)
    most = 0
    for e in range(min(m, log.shape[0])):
        a = log[e, 1]
        kind = log[e, 2]
        if kind == sem.APPEAR:
            appeared[a] = 1
        elif kind == sem.ARRIVE:
            arrived[a] = 1
        elif kind == sem.RESERVE:
            verdict[a] = 0
            if _leader(appeared, arrived, rank) == a and dist[log[e, 3], dest[a]] >= dist[
                    cur[a], dest[a]]:
                everyone = True
                for j in range(n):
                    if appeared[j] == 0:
                        everyone = False
                verdict[a] = 2 if everyone else 1
        elif kind == sem.ENTER:
            if log[e, 4] >= 0:
                if verdict[a] == 2:
                    after += 1
                    tenure[a] += 1
                    most = max(most, tenure[a])
                    if first < 0:
                        first = e
                elif verdict[a] == 1:
                    in_window += 1
            verdict[a] = 0
            cur[a] = log[e, 3]
    return in_window, after, first, most


@numba.njit(parallel=True)
def _explore(cand, heads, dist, inside, bearing, missions, plans, attempts, is_intruder, ranks,
             p, status, window, after, flight, tenure):
    n_s, n = missions.shape[0], missions.shape[1]
    q = p[sem.P_Q]
    for s in numba.prange(n_s):
        log = np.zeros((MAX_EVENTS, 5), dtype=np.int64)
        origin = missions[s, :, 0].copy()
        dest = missions[s, :, 1].copy()
        head0 = np.empty(n, dtype=np.float64)
        for i in range(n):
            head0[i] = bearing[origin[i], dest[i]]
        for w in range(attempts.shape[0]):
            for r in range(ranks.shape[0]):
                st, m = sem.run(cand, heads, dist, inside, origin, dest, head0, ranks[r],
                                attempts[w], is_intruder, plans[s], p, log)
                status[s, w, r] = st
                a, b, _, t = leader_failures(log, m, dest, ranks[r], dist)
                window[s, w, r] = a
                after[s, w, r] = b
                tenure[s, w, r] = t
                first = np.zeros(n, dtype=np.int64)
                most = 0
                for e in range(min(m, MAX_EVENTS)):
                    if log[e, 2] == sem.APPEAR:
                        first[log[e, 1]] = log[e, 0]
                    elif log[e, 2] == sem.ARRIVE:
                        most = max(most, (log[e, 0] - first[log[e, 1]]) // q)
                flight[s, w, r] = most


@dataclass(frozen=True)
class RankingCounts:
    """Per play (configuration, timing, priority): the kernel's status, the leader's decisions
    without progress in and after the departure window, the longest flight (cell times from
    appearing to arriving) of any aircraft, and the most failures in one leader tenure."""
    status: np.ndarray
    in_window: np.ndarray
    after: np.ndarray
    longest_flight: np.ndarray
    tenure: np.ndarray

    def summary(self) -> dict:
        """Counts of plays and entries where the ranking fails, and the longest flight."""
        ok = self.status == sem.OK
        return {"plays": int(self.status.size),
                "plays_completed": int(ok.sum()),
                "plays_failing_after_departures": int((self.after > 0).sum()),
                "leader_entries_failing_after_departures": int(self.after.sum()),
                "plays_failing_in_departure_window": int((self.in_window > 0).sum()),
                "leader_entries_failing_in_departure_window": int(self.in_window.sum()),
                "most_failures_in_one_tenure": int(self.tenure.max()),
                "longest_flight_cells": int(self.longest_flight[ok].max()) if ok.any() else -1}


def explore_ranking(protocol: Protocol, configs: Configs) -> RankingCounts:
    """Play every play of ``configs`` by the kernel and measure the leader's ranking."""
    tb = tables_of(protocol)
    s, n = configs.missions.shape[:2]
    plans = configs.plans if configs.plans is not None else np.full((s, n, 1), -1,
                                                                      dtype=np.int64)
    shape = (s, configs.attempts.shape[0], configs.ranks.shape[0])
    status = np.empty(shape, dtype=np.int8)
    window = np.zeros(shape, dtype=np.int16)
    after = np.zeros(shape, dtype=np.int16)
    flight = np.zeros(shape, dtype=np.int16)
    tenure = np.zeros(shape, dtype=np.int16)
    _explore(tb.candidates, tb.headings, tb.distance, tb.inside, _bearings(protocol),
             np.ascontiguousarray(configs.missions, dtype=np.int64), np.ascontiguousarray(plans),
             np.ascontiguousarray(configs.attempts, dtype=np.int64),
             configs.is_intruder.astype(np.int64), np.ascontiguousarray(configs.ranks,
                                                                      dtype=np.int64),
             params(protocol), status, window, after, flight, tenure)
    return RankingCounts(status, window, after, flight, tenure)


@dataclass
class QueryCounts:
    """The symbolic ranking query against the kernel's plays (:func:`ranking_crosscheck`).

    Over the leader's decisions at its own entries after the departures (every aircraft
    appeared): ``decisions`` of them and ``failing``, those that leave it no closer (the
    kernel's verdict); per engine, of the decisions put to it (``checked``: every failing one
    and a sample of the others), those on which its query says the ranking *may fail*, split
    by the kernel's verdict. A failing decision the query rules out would contradict the
    engine (or the kernel). ``displaced_failing``: the leader's re-negotiations, in another
    aircraft's round, that leave it no closer (outside the query). ``witnesses``: ``(s, w, r,
    event, leader, cell entered, cell reserved)`` of failing decisions the first engine's
    query admits."""
    decisions: int = 0
    failing: int = 0
    checked: int = 0
    query_failing: dict = field(default_factory=dict)
    query_progressing: dict = field(default_factory=dict)
    missed: dict = field(default_factory=dict)  # failing decisions the query rules out
    displaced_failing: int = 0
    witnesses: list = field(default_factory=list)


def next_actor(state) -> int:
    """The aircraft of the next event from a rebuilt state (smallest event time, then rank)."""
    def key(i):
        a = state[i]
        return (a.time + (0 if a.phase == "waiting" else 1_000_000), a.rank)
    live = [i for i, a in enumerate(state) if a.phase != "arrived"]
    return min(live, key=key)


def z3_state(state) -> list[dict]:
    """A rebuilt state (times in kernel ticks, Q = 4) as the Z3 encoding's field dicts."""
    return [{"rank": a.rank, "intr": a.intruder, "origin": a.origin, "dest": a.dest,
             "ph": PHASES.index(a.phase), "cur": a.cur, "prev": a.prev, "pend": a.pend,
             "t": a.time if a.phase != "waiting" else 0,
             "nx": a.time if a.phase == "waiting" else 0, "dep": a.dep} for a in state]


def ranking_crosscheck(protocol: Protocol, configs: Configs, engines: tuple[str, ...] = (
        "z3", "cpsat"), every: int = 20, max_witnesses: int = 5) -> QueryCounts:
    """Play every play of ``configs`` by the kernel; at each decision of the leader at its own
    entry after the departures, ask each engine's ranking query (pinned to the state before
    the event) whether the decision may leave the leader no closer. Every failing decision is
    asked, and every ``every``-th other one."""
    q = protocol.ticks.q
    if q != z3_step.Q:
        raise ValueError(f"the kernel's Q = {q}; the Z3 replay expects {z3_step.Q}")
    cells = configs.missions
    origins = tuple(sorted(set(cells[:, :, 0].ravel().tolist())))
    dests = tuple(sorted(set(cells[:, :, 1].ravel().tolist())))
    n = cells.shape[1]
    z3_check = z3_step.Replayer(protocol, n, origins, dests) if "z3" in engines else None
    cp_check = (cpsat_harness.RankingQuery(protocol, n, origins, dests) if "cpsat" in engines
                else None)
    checks = [name for name in ("z3", "cpsat") if name in engines]
    dist = tables_of(protocol).distance
    out = QueryCounts(query_failing=dict.fromkeys(checks, 0),
                      query_progressing=dict.fromkeys(checks, 0), missed=dict.fromkeys(checks, 0))
    seen = 0
    for s in range(configs.count):
        for w in range(configs.attempts.shape[0]):
            for r in range(configs.ranks.shape[0]):
                inst = instance_of(protocol, configs, Play(s, w, r))
                status, log = play(protocol, inst)
                if status != sem.OK:
                    continue
                events = cpsat_harness.kernel_states(inst, log, q, q)
                scaled = (cpsat_harness.kernel_states(inst, log, q, cp_check.scale.q)
                          if cp_check is not None else [])
                for k, ev in enumerate(events):
                    pre, post = ev.pre, ev.post
                    if any(a.phase == "waiting" for a in pre):
                        continue
                    i = next_actor(pre)
                    flying = [j for j, b in enumerate(pre) if b.phase == "flying"]
                    lead = min(flying, key=lambda j: pre[j].rank)
                    if lead != i:
                        b = post[lead]
                        if (b.phase == "flying" and b.pend != pre[lead].pend
                                and dist[b.pend, b.dest] >= dist[b.cur, b.dest]):
                            out.displaced_failing += 1
                        continue
                    a = pre[i]
                    if a.pend == a.dest:
                        continue
                    out.decisions += 1
                    fail = bool(dist[post[i].pend, a.dest] >= dist[post[i].cur, a.dest])
                    out.failing += int(fail)
                    seen += 1
                    if not fail and seen % every:
                        continue
                    out.checked += 1
                    for name in checks:
                        got = (z3_check.ranking_fails(z3_state(pre)) if z3_check and name == "z3"
                               else cp_check is not None and cp_check.fails(scaled[k].pre))
                        if got and fail:
                            out.query_failing[name] += 1
                            if name == checks[0] and len(out.witnesses) < max_witnesses:
                                out.witnesses.append((s, w, r, k, i, post[i].cur,
                                                      post[i].pend))
                        elif got:
                            out.query_progressing[name] += 1
                        elif fail:
                            out.missed[name] += 1
    return out
