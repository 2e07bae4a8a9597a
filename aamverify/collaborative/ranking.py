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

from dataclasses import dataclass

import numba
import numpy as np

from aamverify.collaborative.configs import Configs
from aamverify.collaborative.explicit import semantics as sem
from aamverify.collaborative.explicit.engine import MAX_EVENTS, _bearings, params
from aamverify.collaborative.explicit.instance import tables_of
from aamverify.collaborative.protocol import Protocol

__all__ = ["RankingCounts", "explore_ranking", "leader_failures"]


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
