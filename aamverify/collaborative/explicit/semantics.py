"""Executable semantics of the Collaborative protocol: a deterministic step over explicit state.

``docs/protocols/collaborative.md`` is the text this code implements, rule by rule (the rule
names in comments, R1…R9, are the document's). Time is in integer ticks, ``Q`` per cell time;
aircraft ``i`` holds the cell it entered at tick ``t`` over ``[t, t + Q)``. One call of
:func:`run` plays one configuration under one timing to the end and returns the first violated
property, if any, together with the event log — the discrete trace.

The kernel is written over small integer arrays and compiled by numba; the explicit engine
(:mod:`.engine`), ``simulate collaborative`` and the trace replay all call this one kernel. The
monitor (:func:`_enter`) checks exclusivity and legality independently of how the protocol
chose its moves. The rules, event kinds and phases are the vocabulary's
(:mod:`aamverify.collaborative.vocabulary`); the lattice tables are :mod:`..lattice`'s.
"""

from __future__ import annotations

from typing import Any

import numba
import numpy as np

from aamverify.collaborative.lattice import Tables, bearing, tables
from aamverify.collaborative.vocabulary import (
    APPEAR,
    ARRIVE,
    ARRIVED,
    CELL_CLASH,
    EDGE_CLASH,
    ENTER,
    EVENTS,
    FLYING,
    ILLEGAL_MOVE,
    LATE,
    LEFT_LATTICE,
    OK,
    PREEMPTED,
    PROPERTY_OF,
    RESERVE,
    STUCK,
    WAIT,
    WAITING,
)

__all__ = ["APPEAR", "ARRIVE", "CELL_CLASH", "EDGE_CLASH", "ENTER", "EVENT_NAMES", "ILLEGAL_MOVE",
           "LATE", "LEFT_LATTICE", "N_PARAMS", "OK", "PREEMPTED", "PROPERTY_OF", "RESERVE",
           "STUCK", "Tables", "WAIT", "bearing", "run", "tables"]

#: The event kinds of the log (one row: tick, aircraft, kind, cell, other) are the vocabulary's
#: codes; numba freezes them (and the phase codes) into the compiled kernel.
EVENT_NAMES = EVENTS

# Parameter vector layout.
P_Q, P_H, P_PREEMPT, P_NOTIFY, P_EDGE, P_EARLY, P_LEAVE, P_HOVER, P_WAITS, P_RESCUE = range(10)
# The progress variant's leader guard (0 off; 1 the leader's; 2 every higher-priority aircraft's).
P_GUARD = 10
# The progress variant's push with backtracking (R11): 0 off, 1 on.
P_PUSH = 11
N_PARAMS = 12

# Phases of an aircraft (the vocabulary's).
_NOT_APPEARED, _FLYING, _ARRIVED = WAITING, FLYING, ARRIVED

# The helpers that run calls allocate nothing, so they are compiled without numba's runtime
# (_nrt=False): its atomic refcounting of every array argument at every call took two thirds
# of the kernel's time (benchmarks/explicit_kernel.py). An allocation there fails to compile.
_NO_NRT: dict[str, Any] = {"cache": True, "nogil": True, "_nrt": False}


@numba.njit(**_NO_NRT)
def _turn(heading: float, track: float) -> float:
    """Signed turn from ``heading`` to ``track`` in (-180, 180]; positive is clockwise."""
    return 180.0 - ((180.0 - (track - heading)) % 360.0)


@numba.njit(**_NO_NRT)
def _overlap(a0: int, a1: int, b0: int, b1: int) -> bool:
    return a0 < b1 and b0 < a1


@numba.njit(**_NO_NRT)
def _holds_for(j, y, r0, r1, cur, pend, cur_t, phase, origin, next_try, is_intruder, q, early):
    """Whether aircraft ``j`` holds cell ``y`` over an interval overlapping ``[r0, r1)``."""
    if phase[j] == _NOT_APPEARED:
        return (is_intruder[j] == 0 and origin[j] == y
                and _overlap(r0, r1, next_try[j], next_try[j] + q - early))
    if cur[j] == y and _overlap(r0, r1, cur_t[j], cur_t[j] + q - early):
        return True
    return (phase[j] == _FLYING and pend[j] == y
            and _overlap(r0, r1, cur_t[j] + q, cur_t[j] + 2 * q - early))


@numba.njit(**_NO_NRT)
def _guarded(i, x, t_req, cur, pend, cur_t, phase, origin, dest, rank, next_try, is_intruder,
             tb_cand, tb_dist, tb_inside, p):
    """R10 (progress variant): whether reserving ``x`` for ``[t_req, t_req + Q)`` would take
    the last free *progress cell* of a higher-priority aircraft ``L`` — a neighbour of
    ``pend[L]`` closer to ``dest[L]`` — for ``L``'s next request interval ``[r, r + Q)``,
    ``r = cur_t[L] + 2Q``. ``p[P_GUARD]`` = 1 guards the leader (the highest-priority aircraft
    in flight) only, 2 every higher-priority aircraft in flight. A guarded candidate ranks
    after every unguarded one of its mode: a preference, never a block."""
    q = p[P_Q]
    early = p[P_EARLY]
    n = cur.shape[0]
    lead = -1
    for j in range(n):
        if phase[j] == _FLYING and (lead < 0 or rank[j] < rank[lead]):
            lead = j
    for g in range(n):
        if g == i or phase[g] != _FLYING or rank[g] > rank[i] or pend[g] < 0:
            continue
        if p[P_GUARD] == 1 and g != lead:
            continue
        c = pend[g]
        if c == dest[g]:
            continue
        r = cur_t[g] + 2 * q
        if not _overlap(t_req, t_req + q, r, r + q):
            continue
        is_progress = False
        others_free = False
        for k in range(tb_cand.shape[1]):
            y = tb_cand[c, k]
            if y < 0 or tb_inside[y] == 0 or tb_dist[y, dest[g]] >= tb_dist[c, dest[g]]:
                continue
            if y == x:
                is_progress = True
                continue
            free = True
            for j in range(n):
                if j in (i, g):
                    continue
                if _holds_for(j, y, r, r + q, cur, pend, cur_t, phase, origin, next_try,
                              is_intruder, q, early):
                    free = False
                    break
                if (phase[j] == _FLYING and cur[j] == y and pend[j] == c
                        and cur_t[j] + q == r):
                    free = False  # the swap y -> c at g's crossing c -> y
                    break
            if free:
                others_free = True
        if is_progress and not others_free:
            return True
    return False


@numba.njit(**_NO_NRT)
def _decide(i, now, t_req, cur, prev, pend, pend_head, cur_t, phase, origin, dest, head, rank,
            on_plan, step, plan, next_try, is_intruder, tb_cand, tb_head, tb_dist,
            tb_inside, p, displaced, locked, force, skip, scr):
    """R4–R6: aircraft ``i`` reserves its next cell for ``[t_req, t_req + Q)``.

    Returns the chosen cell or -1 (stuck). Lower-priority aircraft whose reservations it takes
    are marked in ``displaced`` (R5). ``skip = 0`` is the rule: the preferred candidate of
    mode 0 (free), else of mode 1 (rescue). The progress variant's push (R11) calls it with
    ``force`` >= 0 (that cell alone, taking not-yet-started reservations as a rescue does) and,
    backtracking, with ``skip`` = k > 0: the (k+1)-th candidate of the list mode 0 then mode 1,
    each in R4's order; -1 when the list is exhausted. ``scr``: the play's work arrays
    (:func:`_scratch`).
    """
    q = p[P_Q]
    early = p[P_EARLY]
    n = cur.shape[0]
    c = cur[i]
    planned = -1
    if on_plan[i] == 1 and step[i] + 1 < plan.shape[1]:
        planned = plan[i, step[i] + 1]
    slots = tb_cand.shape[1] + 1
    # skip = 0 (the rule) keeps the best candidate as it goes; backtracking (skip > 0) keeps
    # every candidate's key, to take the (skip+1)-th: the same order, the same first pick
    ranked = skip > 0
    keys, cells, tracks, used = scr[0], scr[1], scr[2], scr[3]
    if ranked:
        keys[:] = 1e18
    best, best_key, best_track = -1, 1e18, 0.0
    for mode in range(2):
        if force >= 0 and mode == 0:
            continue  # R11: a push may take not-yet-started reservations, as a rescue does
        if force < 0 and mode == 1 and (p[P_RESCUE] == 0 or best >= 0):
            break  # R6: a rescue only when no candidate is free (the rule's pick is made)
        for k in range(slots):
            if k < tb_cand.shape[1]:
                x = tb_cand[c, k]
                track = tb_head[c, k]
            else:  # R6 mutant: hovering is the last resort
                if p[P_HOVER] == 0:
                    break
                x = c
                track = head[i]
            if x < 0 or (force >= 0 and x != force):
                continue
            if tb_inside[x] == 0 and p[P_LEAVE] == 0:
                continue
            if ranked and mode == 1 and keys[0, k] < 1e18:
                continue  # admissible in mode 0 already
            blocked = False
            owner = n  # the highest priority (smallest rank) whose reservation x takes
            for j in range(n):
                if j == i:
                    continue
                if phase[j] == _NOT_APPEARED:
                    # R3: a regular aircraft that has not appeared holds its origin from its
                    # departure tick (an intruder holds nothing until it enters).
                    if is_intruder[j] == 0 and origin[j] == x and _overlap(
                            t_req, t_req + q, next_try[j], next_try[j] + q - early):
                        blocked = True
                    continue
                # R1, R7: j holds its current cell over [cur_t, cur_t + Q - E)
                if cur[j] == x and _overlap(t_req, t_req + q, cur_t[j], cur_t[j] + q - early):
                    blocked = True
                    continue
                if pend[j] < 0:
                    continue
                # R4: j's reserved next cell, or (edge reservations) the opposite crossing
                hit = pend[j] == x and _overlap(t_req, t_req + q, cur_t[j] + q,
                                                cur_t[j] + 2 * q - early)
                swap = (p[P_EDGE] == 1 and pend[j] == c and cur[j] == x
                        and cur_t[j] + q == t_req)
                if hit or swap:
                    if (p[P_PREEMPT] == 1 and rank[j] > rank[i] and cur_t[j] + q > now
                            and locked[j] == 0):
                        continue  # R5: pre-emptable (lower, not yet started); taken below
                    if mode == 1 and cur_t[j] + q > now and locked[j] == 0:
                        owner = min(owner, rank[j])
                        continue  # R6': rescue: any not-yet-started, unlocked reservation
                    blocked = True
            if blocked:
                continue
            if x == planned:
                key = -1.0  # R4: a regular of collab_rec keeps to its strategic plan when it can
            else:  # R4: nearest to the destination, then the smaller turn, clockwise first
                turn = _turn(head[i], track)
                key = tb_dist[x, dest[i]] * 1000.0 + abs(turn) * 2.0 + (1.0 if turn < 0 else 0.0)
                if x == c:  # a hover ranks after every move that does not lead away
                    key = tb_dist[x, dest[i]] * 1000.0 + 999.0
            if p[P_GUARD] > 0:
                if _guarded(i, x, t_req, cur, pend, cur_t, phase, origin, dest, rank, next_try,
                            is_intruder, tb_cand, tb_dist, tb_inside, p):
                    key += 1e7  # R10: after every candidate of the mode that leaves it a way on
                if owner < n:
                    key += 1e5 * (n - owner)  # R10: a rescue displaces the lowest priority
            if not ranked:
                if key < best_key:
                    best, best_key, best_track = x, key, track
                continue
            keys[mode, k] = key
            cells[k] = x
            tracks[k] = track
    if ranked:
        # R4: the order of preference, mode 0 then mode 1; the (skip+1)-th candidate
        left = skip
        for mode in range(2):
            used[:] = 0
            while best < 0:
                k = -1
                for kk in range(slots):
                    if used[kk] == 0 and keys[mode, kk] < 1e18 and (
                            k < 0 or keys[mode, kk] < keys[mode, k]):
                        k = kk
                if k < 0:
                    break
                used[k] = 1
                if left == 0:
                    best, best_track = cells[k], tracks[k]
                left -= 1
    if best < 0:
        return -1  # R6: no free candidate: stuck
    if best != planned:
        on_plan[i] = 0  # R8: it had to leave its plan, for good
    locked[i] = 1  # R6: one decision per aircraft per negotiation round: rounds terminate
    for j in range(n):  # R5: take the cell from lower-priority aircraft (or any, by R6')
        if j == i or phase[j] != _FLYING or pend[j] < 0:
            continue
        hit = pend[j] == best and _overlap(t_req, t_req + q, cur_t[j] + q,
                                           cur_t[j] + 2 * q - early)
        swap = p[P_EDGE] == 1 and pend[j] == c and cur[j] == best and cur_t[j] + q == t_req
        if (hit or swap) and cur_t[j] + q > now and locked[j] == 0:
            displaced[j] = 1
    pend[i] = best
    pend_head[i] = best_track
    return best


@numba.njit(cache=True, nogil=True)
def _scratch(n, slots):
    """The work arrays of one play, allocated once rather than at every decision (a few per
    cent of the kernel's time when they were): :func:`_decide`'s candidate keys, cells, tracks and
    marks (``slots`` = candidates + the hover), :func:`_round`'s deciders, skips, log marks and
    the states to backtrack to (one per decision of a round, at most ``n + 1``)."""
    return (np.full((2, slots), 1e18), np.full(slots, -1, dtype=np.int64),
            np.zeros(slots, dtype=np.float64), np.zeros(slots, dtype=np.int64),
            np.full(n + 1, -1, dtype=np.int64), np.zeros(n + 1, dtype=np.int64),
            np.zeros(n + 1, dtype=np.int64), np.zeros((n + 1, n), dtype=np.int64),
            np.zeros((n + 1, n), dtype=np.float64), np.zeros((n + 1, n), dtype=np.int64),
            np.zeros((n + 1, n), dtype=np.int64), np.zeros((n + 1, n), dtype=np.int64))


@numba.njit(cache=True, nogil=True)
def run(tb_cand, tb_head, tb_dist, tb_inside, origin, dest, head0, rank, attempts, is_intruder,
        plan, p, log):
    """Play one configuration to the end (R1–R9); returns ``(status, n_events)``.

    ``attempts[i]`` lists the ticks at which aircraft ``i`` tries to enter (one entry for a
    regular aircraft, the retry schedule for the intruder, -1 padded); ``plan[i]`` is a
    strategic plan to keep to (-1 padded; all -1 for none). ``status`` is ``OK`` (-1) or the
    kind of the first violation; the log holds the trace up to it.
    """
    n = origin.shape[0]
    q = p[P_Q]
    horizon = p[P_H] * q
    phase = np.zeros(n, dtype=np.int64)
    cur = np.full(n, -1, dtype=np.int64)
    prev = np.full(n, -1, dtype=np.int64)
    pend = np.full(n, -1, dtype=np.int64)
    cur_t = np.zeros(n, dtype=np.int64)
    head = head0.copy()
    pend_head = np.zeros(n, dtype=np.float64)
    attempt_k = np.zeros(n, dtype=np.int64)
    first_attempt = attempts[:, 0].copy()
    next_try = attempts[:, 0].copy()
    on_plan = np.zeros(n, dtype=np.int64)
    step = np.zeros(n, dtype=np.int64)
    displaced = np.zeros(n, dtype=np.int64)
    locked = np.zeros(n, dtype=np.int64)
    scr = _scratch(n, tb_cand.shape[1] + 1)
    for i in range(n):
        if plan[i, 0] >= 0:
            on_plan[i] = 1
    m = 0
    while True:
        # R2: the next event is the earliest; ties go to the higher priority.
        who = -1
        when = 0
        for i in range(n):
            if phase[i] == _NOT_APPEARED:
                t = next_try[i]
            elif phase[i] == _FLYING:
                t = cur_t[i] + q
            else:
                continue
            if who < 0 or t < when or (t == when and rank[i] < rank[who]):
                who = i
                when = t
        if who < 0:
            return OK, m
        i = who
        locked[:] = 0
        if phase[i] == _NOT_APPEARED:
            # R8: entry, the intruder waiting while its entry cell is taken.
            taken = False
            for j in range(n):
                if j != i and (phase[j] == _FLYING or phase[j] == _ARRIVED) and (
                        (cur[j] == origin[i] and _overlap(when, when + q, cur_t[j],
                                                          cur_t[j] + q - p[P_EARLY]))
                        or (pend[j] == origin[i] and _overlap(
                            when, when + q, cur_t[j] + q, cur_t[j] + 2 * q - p[P_EARLY]))):
                    taken = True
            if taken and (p[P_WAITS] == 0 or is_intruder[i] == 0):
                taken = False  # mutant, or a regular's filed origin: it enters regardless
            if taken:
                m = _log(log, m, when, i, WAIT, origin[i], -1)
                if is_intruder[i] == 1:
                    attempt_k[i] += 1
                    if attempt_k[i] >= attempts.shape[1] or attempts[i, attempt_k[i]] < 0:
                        m = _log(log, m, when, i, LATE, origin[i], -1)
                        return LATE, m
                    next_try[i] = attempts[i, attempt_k[i]]
                if next_try[i] - first_attempt[i] >= horizon:
                    m = _log(log, m, when, i, LATE, origin[i], -1)
                    return LATE, m
                continue
            phase[i] = _FLYING
            m = _log(log, m, when, i, APPEAR, origin[i], -1)
            status = _enter(i, origin[i], -1, when, q, cur, prev, cur_t, tb_dist, tb_inside,
                            n, log, m)
            m = status[1]
            if status[0] != OK:
                return status[0], m
        else:
            nxt = pend[i]
            pend[i] = -1
            head[i] = pend_head[i]
            step[i] += 1
            status = _enter(i, nxt, cur[i], when, q, cur, prev, cur_t, tb_dist, tb_inside,
                            n, log, m)
            m = status[1]
            if status[0] != OK:
                return status[0], m
            if nxt == dest[i]:
                phase[i] = _ARRIVED
                m = _log(log, m, when, i, ARRIVE, nxt, -1)
                continue
        if when - first_attempt[i] >= horizon:  # R9: the termination bound H
            m = _log(log, m, when, i, LATE, cur[i], -1)
            return LATE, m
        # R4-R5: reserve the next cell; then let every displaced aircraft re-negotiate,
        # highest priority first (R11: the leader first tries to push its way closer).
        if p[P_PUSH] == 1 and _is_leader(i, phase, rank):
            status = _push_round(i, when, cur, prev, pend, pend_head, cur_t, phase, origin,
                                 dest, head, rank, on_plan, step, plan, next_try, is_intruder,
                                 tb_cand, tb_head, tb_dist, tb_inside, p, displaced, locked,
                                 log, m, scr)
        else:
            status = _round(i, -1, when, cur, prev, pend, pend_head, cur_t, phase, origin, dest,
                            head, rank, on_plan, step, plan, next_try, is_intruder, tb_cand,
                            tb_head, tb_dist, tb_inside, p, displaced, locked, log, m, scr)
        m = status[1]
        if status[0] != OK:
            return status[0], m


@numba.njit(**_NO_NRT)
def _is_leader(i, phase, rank):
    """Whether ``i`` is the leader: the highest-priority aircraft in flight."""
    for j in range(rank.shape[0]):
        if j != i and phase[j] == _FLYING and rank[j] < rank[i]:
            return False
    return True


@numba.njit(**_NO_NRT)
def _round(i, force, when, cur, prev, pend, pend_head, cur_t, phase, origin, dest, head, rank,
           on_plan, step, plan, next_try, is_intruder, tb_cand, tb_head, tb_dist, tb_inside, p,
           displaced, locked, log, m, scr):
    """One negotiation round (R4–R6): ``i`` decides, then every displaced aircraft
    re-negotiates, highest priority first. Returns ``(status, m)``: ``OK`` or ``STUCK``
    (logged).

    ``force`` >= 0 is R11's push of the leader onto that cell, searched with backtracking:
    when a displaced aircraft finds no candidate, the latest decision of the round that has
    another candidate (mode 0, then mode 1, in R4's order) takes the next one, and the round
    goes on from there; ``STUCK`` (not logged) when every combination fails.
    """
    q = p[P_Q]
    n = cur.shape[0]
    search = force >= 0
    who, skips, marks = scr[4], scr[5], scr[6]
    s_pend, s_head, s_plan, s_disp, s_lock = scr[7], scr[8], scr[9], scr[10], scr[11]
    who[:] = -1
    skips[:] = 0
    d = 0
    who[0] = i
    j = i
    while True:
        if search:  # the state before decision d, to come back to (no NRT: element-wise)
            for a in range(n):
                s_pend[d, a], s_head[d, a], s_plan[d, a] = pend[a], pend_head[a], on_plan[a]
                s_disp[d, a], s_lock[d, a] = displaced[a], locked[a]
            marks[d] = m
        t_req = when + q if j == i else cur_t[j] + q
        got = _decide(j, when, t_req, cur, prev, pend, pend_head, cur_t, phase, origin,
                      dest, head, rank, on_plan, step, plan, next_try, is_intruder,
                      tb_cand, tb_head, tb_dist, tb_inside, p, displaced, locked,
                      force if j == i else -1, skips[d], scr)
        while got < 0 and search:
            # backtrack: the latest earlier decision with another candidate takes it
            d -= 1
            if d < 0:
                return STUCK, m
            for a in range(n):
                pend[a], pend_head[a], on_plan[a] = s_pend[d, a], s_head[d, a], s_plan[d, a]
                displaced[a], locked[a] = s_disp[d, a], s_lock[d, a]
            m = marks[d]
            j = who[d]
            skips[d] += 1
            t_req = when + q if j == i else cur_t[j] + q
            got = _decide(j, when, t_req, cur, prev, pend, pend_head, cur_t, phase, origin,
                          dest, head, rank, on_plan, step, plan, next_try, is_intruder,
                          tb_cand, tb_head, tb_dist, tb_inside, p, displaced, locked,
                          force if j == i else -1, skips[d], scr)
        if got < 0:
            m = _log(log, m, when, j, STUCK, cur[j], -1)
            return STUCK, m
        m = _log(log, m, when, j, RESERVE, got, -1)
        while True:
            j = -1
            for a in range(n):
                if displaced[a] == 1 and (j < 0 or rank[a] < rank[j]):
                    j = a
            if j < 0:
                return OK, m
            displaced[j] = 0
            m = _log(log, m, when, j, PREEMPTED, pend[j], i)
            if p[P_NOTIFY] == 1:
                break
            # mutant: the displaced aircraft is never told
        pend[j] = -1
        d += 1
        who[d] = j
        skips[d] = 0


@numba.njit(cache=True, nogil=True)
def _push_round(i, when, cur, prev, pend, pend_head, cur_t, phase, origin, dest, head, rank,
                on_plan, step, plan, next_try, is_intruder, tb_cand, tb_head, tb_dist, tb_inside,
                p, displaced, locked, log, m, scr):
    """R11 (progress variant): the leader's round, with priority inheritance and backtracking.

    The ordinary round first; if it leaves the leader no closer to its destination, the round
    is undone and the leader *pushes*: it takes a progress cell (a neighbour closer to its
    destination, in R4's turn order) held only by not-yet-started reservations, whose owners
    re-negotiate (with rescue, so the push is inherited down the chain). A push whose round
    leaves someone stuck is undone (backtracking) and the next progress cell is tried; when
    none succeeds, the ordinary round is played. Undone rounds leave no event in the log.
    """
    c = cur[i]
    d = tb_dist[c, dest[i]]
    s_pend = pend.copy()
    s_head = pend_head.copy()
    s_plan = on_plan.copy()
    status = _round(i, -1, when, cur, prev, pend, pend_head, cur_t, phase, origin, dest, head,
                    rank, on_plan, step, plan, next_try, is_intruder, tb_cand, tb_head, tb_dist,
                    tb_inside, p, displaced, locked, log, m, scr)
    if status[0] == OK and tb_dist[pend[i], dest[i]] < d:
        return status
    # the progress cells in R4's order (smaller turn, clockwise first)
    ncand = tb_cand.shape[1]
    keys = np.full(ncand, 1e18)
    for k in range(ncand):
        y = tb_cand[c, k]
        if y >= 0 and tb_inside[y] == 1 and tb_dist[y, dest[i]] < d:
            turn = _turn(head[i], tb_head[c, k])
            keys[k] = abs(turn) * 2.0 + (1.0 if turn < 0 else 0.0)
    for _ in range(ncand):
        k = int(np.argmin(keys))
        if keys[k] >= 1e18:
            break
        keys[k] = 1e18
        pend[:] = s_pend
        pend_head[:] = s_head
        on_plan[:] = s_plan
        displaced[:] = 0
        locked[:] = 0
        status = _round(i, tb_cand[c, k], when, cur, prev, pend, pend_head, cur_t, phase, origin,
                        dest, head, rank, on_plan, step, plan, next_try, is_intruder, tb_cand,
                        tb_head, tb_dist, tb_inside, p, displaced, locked, log, m, scr)
        if status[0] == OK:
            return status
    pend[:] = s_pend
    pend_head[:] = s_head
    on_plan[:] = s_plan
    displaced[:] = 0
    locked[:] = 0
    return _round(i, -1, when, cur, prev, pend, pend_head, cur_t, phase, origin, dest, head,
                  rank, on_plan, step, plan, next_try, is_intruder, tb_cand, tb_head, tb_dist,
                  tb_inside, p, displaced, locked, log, m, scr)


@numba.njit(**_NO_NRT)
def _enter(i, cell, from_cell, when, q, cur, prev, cur_t, tb_dist, tb_inside, n, log, m):
    """The monitor, at aircraft ``i`` entering ``cell`` at tick ``when`` (R1, R7)."""
    if from_cell >= 0 and tb_dist[from_cell, cell] != 1:
        m = _log(log, m, when, i, ILLEGAL_MOVE, cell, from_cell)
        return ILLEGAL_MOVE, m
    if tb_inside[cell] == 0:
        m = _log(log, m, when, i, LEFT_LATTICE, cell, from_cell)
        return LEFT_LATTICE, m
    for j in range(n):
        if j == i or cur[j] < 0:
            continue
        # j holds cur[j] over [cur_t[j], cur_t[j] + Q), whatever the protocol believed.
        if cur[j] == cell and when < cur_t[j] + q:
            m = _log(log, m, when, i, CELL_CLASH, cell, j)
            return CELL_CLASH, m
        if (from_cell >= 0 and cur_t[j] == when and cur[j] == from_cell and prev[j] == cell):
            m = _log(log, m, when, i, EDGE_CLASH, cell, j)
            return EDGE_CLASH, m
    prev[i] = from_cell
    cur[i] = cell
    cur_t[i] = when
    m = _log(log, m, when, i, ENTER, cell, from_cell)
    return OK, m


@numba.njit(**_NO_NRT)
def _log(log, m, tick, aircraft, kind, cell, other):
    if m < log.shape[0]:
        log[m, 0] = tick
        log[m, 1] = aircraft
        log[m, 2] = kind
        log[m, 3] = cell
        log[m, 4] = other
    return m + 1
