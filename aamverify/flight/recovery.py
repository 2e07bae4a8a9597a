"""The DAA recovery sets (``daa_rec*``, paper §IV.C): regulars on their strategic plans with DAA
active, and an intruder that appears late and flies straight for its destination.

Aircraft ``0 … n−2`` are *regulars*: from t = 0 each tracks its proved optimal strategic plan
exactly as :mod:`aamverify.flight.cells` flies ``strategic_u`` (the same reference, the same
tracking command), so a regular that never obeys a DAA alert flies its plan bit for bit. The last
aircraft is the *intruder*: absent (NaN states, nobody's traffic) until ``appear_time_s``, then at
its origin centroid on the track to its destination, flying the paper's Fig. 4 DAA logic
(DAA-cooperative) and resuming straight toward its destination, as in the ``daa_u`` sets.

DAA is always active: every present aircraft calls its stateful DAIDALUS
(:func:`aamverify.daa.kernels.stateful_step`) at every decision step with all other present
aircraft, wherever they are (inside the lattice or out of it), as :mod:`aamverify.flight.daa_loop`
does. Whether an alert is *obeyed* follows the paper's assumptions 1–5 (rules in
``docs/sim.md``, "daa_rec choices"): by default (``obey = "global"``) alerts are ignored while
the central system is working and every present aircraft verifiably follows its strategic plan,
and obeyed by every aircraft otherwise — while the intruder is present, while a regular that has
deviated is still flying, and for ever after a central-system failure (assumption 2). With
``obey = "pairwise"`` an alert between two aircraft is obeyed only when one of them is the
intruder or has deviated (a sensitivity variant).

An obeyed alert (level ≥ 2) is flown as Fig. 4: clockwise to the right resolution, else
counter-clockwise to the left one, else hold the track. A regular that obeys one has *deviated*
for the rest of its flight (its 4D plan is lost: constant speed, no catching up). When its alerts
clear it picks a resume path by the paper's three criteria:

1. its current cell is in the rest of its path: continue on the path from that cell on, i.e. fly
   to the next path cell's centroid and on centroid to centroid;
2. else a neighbour of its current cell is in the rest of its path and its centroid lies ahead
   (within 90° of the track, no "going back"): seek that centroid (the one furthest along the
   path) and continue on the path from there;
3. else seek the destination centroid directly.

Centroids are sought with the DAA resume manoeuvre
(:func:`aamverify.flight.kinematics._resume_command`) and
reached within the capture radius ``v·Δt``, as destinations are.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np
from numba import njit

from aamverify.airspace import HexLattice
from aamverify.daa.kernels import (
    EDGE_WIDTH,
    MAX_EDGES,
    NB,
    P_DTHR,
    K,
    band_state_reset,
    hysteresis_init,
    stateful_step,
)
from aamverify.errors import InputError
from aamverify.flight.cells import (
    CellSchedule,
    _ref_state,
    _ref_time,
    cell_time_s,
    plan_command,
    reference_segments,
)
from aamverify.flight.coordination import (
    C_ORBIT_C,
    C_ORBIT_R,
    C_RES,
    C_SEQ,
    alert_command,
    coord_array,
    coordination_arrivals,
    coordination_state,
    coordination_step,
    disabled,
    must_hold,
    orbit_command,
    priority_command,
    priority_keys,
    traffic_for,
)
from aamverify.flight.daa_loop import sensed_rows
from aamverify.flight.kinematics import (
    FlightParams,
    Perturbation,
    Trajectory,
    _arrivals,
    _resume_command,
    _wrap_2pi,
    _wrap_pi,
    fly,
    resolution_command,
)
from aamverify.flight.metrics import MetricParams, ScenarioMetrics, measure
from aamverify.model import Coordination

__all__ = [
    "MODE_ABSENT",
    "MODE_DAA",
    "MODE_DESTINATION",
    "MODE_NAMES",
    "MODE_NEIGHBOUR",
    "MODE_PATH",
    "MODE_PLAN",
    "OBEY_RULES",
    "RecoveryFlight",
    "RecoveryRules",
    "fly_recovery",
    "measure_recovery",
]

MODE_ABSENT = -1  # not appeared yet, or arrived
MODE_PLAN = 0  # a regular tracking its strategic plan (on schedule)
MODE_DAA = 1  # flying an obeyed DAA alert (Fig. 4)
MODE_PATH = 2  # resume criterion 1: on the path from the current cell on
MODE_NEIGHBOUR = 3  # resume criterion 2: seeking a neighbour cell of the path ahead
MODE_DESTINATION = 4  # resume criterion 3 (a regular), or the intruder's resume
MODE_NAMES = {MODE_ABSENT: "absent", MODE_PLAN: "plan", MODE_DAA: "daa",
              MODE_PATH: "criterion 1 (path from the current cell)",
              MODE_NEIGHBOUR: "criterion 2 (a neighbour cell of the path ahead)",
              MODE_DESTINATION: "criterion 3 (straight to the destination)"}

OBEY_RULES = ("global", "pairwise")


@dataclass(frozen=True)
class RecoveryRules:
    """The choices of the recovery loop the paper leaves open (docs/sim.md "daa_rec choices").

    ``appear_time_s``: the intruder's appearance (paper: 30 s, ``[intruder] appear_time_s``);
    ``obey``: ``"global"`` (default: every aircraft obeys every alert whenever not all present
    aircraft follow their plans) or ``"pairwise"`` (an alert is obeyed only when the pair
    includes the intruder or a deviated regular); ``central_failure_s``: time of a major failure
    of the central coordination (assumption 2: DAA has top priority from then on; ``inf``, the
    paper's sets, never).
    """

    appear_time_s: float = 30.0
    obey: str = "global"
    central_failure_s: float = math.inf

    def check(self, fp: FlightParams) -> None:
        if self.obey not in OBEY_RULES:
            raise InputError(f"recovery obey rule {self.obey!r}: allowed "
                             f"{', '.join(map(repr, OBEY_RULES))}")
        if not (math.isfinite(self.appear_time_s) and 0 <= self.appear_time_s < fp.timeout_s):
            raise InputError(f"intruder appear time {self.appear_time_s} s: allowed 0 <= t < "
                             f"the timeout ({fp.timeout_s:g} s)")
        if math.isnan(self.central_failure_s) or self.central_failure_s < 0:
            raise InputError(f"central failure time {self.central_failure_s} s: allowed >= 0 "
                             "or inf (no failure)")

    def as_array(self) -> np.ndarray:
        return np.array([self.appear_time_s, float(OBEY_RULES.index(self.obey)),
                         self.central_failure_s], dtype=np.float64)


@dataclass(frozen=True)
class RecoveryFlight:
    """A flown recovery scenario: the trajectory, the regulars' schedules and references, each
    aircraft's mode at every decision instant (``MODE_*``) and whether its DAA alerts were
    obeyed then (``obey``: by the rule, alert or not; pairwise: for some traffic aircraft),
    which regulars deviated, the number of resumes by each criterion per aircraft (``(n, 3)``),
    the intruder's appearance time and the largest tracking error (m) while on plan."""

    trajectory: Trajectory
    schedules: tuple[CellSchedule, ...]
    references: tuple[np.ndarray, ...]
    mode: np.ndarray
    obey: np.ndarray
    deviated: np.ndarray
    resumes: np.ndarray
    appear_s: float
    track_error_m: float
    events: np.ndarray  # the coordination log (aamverify.flight.coordination; empty without)

    @property
    def plan_arrival_s(self) -> np.ndarray:
        """Each regular's plan at its destination centroid (s): :func:`plan_arrivals`."""
        return plan_arrivals(self.references)

    @property
    def start_s(self) -> np.ndarray:
        """Each aircraft's appearance time (0 for the regulars unless delayed)."""
        tr = self.trajectory
        return tr.start_step * tr.params.decision_period_s


@njit(cache=True)
def _cell_of(x: float, y: float, centroids: np.ndarray, half: float) -> int:
    """The cell containing ``(x, y)`` (the nearest centroid, if the point is inside its
    hexagon of inradius ``half``), −1 outside the lattice."""
    best, c = np.inf, -1
    for q in range(centroids.shape[0]):
        d = (x - centroids[q, 0]) ** 2 + (y - centroids[q, 1]) ** 2
        if d < best:
            best, c = d, q
    for j in range(6):
        a = j * math.pi / 3.0
        if (math.sin(a) * (x - centroids[c, 0]) + math.cos(a) * (y - centroids[c, 1])
                > half + 1e-9):
            return -1
    return c


@njit(cache=True)
def _choose_resume(x, y, psi, prog, path, npath, centroids, neigh, half):
    """The paper's three resume criteria: ``(mode, target path index, new progress)``."""
    cur = _cell_of(x, y, centroids, half)
    if cur < 0:
        return MODE_DESTINATION, npath - 1, prog
    for j in range(prog, npath):  # criterion 1
        if path[j] == cur:
            return MODE_PATH, min(j + 1, npath - 1), j
    best = -1
    for d in range(6):  # criterion 2
        nb = neigh[cur, d]
        if nb < 0:
            continue
        bearing = math.atan2(centroids[nb, 0] - x, centroids[nb, 1] - y)
        if abs(_wrap_pi(bearing - psi)) > math.pi / 2:
            continue
        for j in range(prog, npath):
            if path[j] == nb and j > best:
                best = j
    if best >= 0:
        return MODE_NEIGHBOUR, best, prog
    return MODE_DESTINATION, npath - 1, prog


@njit(cache=True)
def _coordinated(i, ni, t, x, y, psi, obeyed, levels, ids, lo, hi, rg, right, left, md, tgt,
                 prog, deviated, resumes, segs, nseg, paths, npath, centroids, neigh, half,
                 cell_time, dests, rank, cleared, present, coord, leader, last_leader,
                 manoeuvre, swaps, nswap, events, count, v, vi, w, dt, wx, wy, ratio, t0, ref):
    """One aircraft's command under the coordination rules (docs/coordination.md, "The
    recovery sets"): the command it flies without an alert — the hold orbit when it must hold,
    else its mode's (a regular on plan tracks the plan, a deviated one seeks the resume path it
    has or would now choose, the intruder its destination; a deviated leader under the
    priority rule flies straight to its destination, as the abstraction's leader closes a cell
    per round) — then the priority rule over an obeyed alert. Updates the mode; ``(s, turn
    time, pending swaps)``."""
    s, tt = 0, 0.0
    if obeyed >= 2:  # the paper's Fig. 4 command (or the free band, saturated)
        s, tt = alert_command(psi, right, left, lo, hi, rg, coord, w, dt,
                              math.atan2(dests[i, 0] - x, dests[i, 1] - y))
    mnew, tg, pg = (MODE_DESTINATION if i == ni else md[i]), tgt[i], prog[i]
    if mnew == MODE_DAA:  # the resume path it would take now (committed only if flown)
        mnew, tg, pg = _choose_resume(x, y, psi, prog[i], paths[i], npath[i], centroids, neigh,
                                      half)
    if i == leader and coord[C_RES] > 0.0 and MODE_PATH <= mnew <= MODE_NEIGHBOUR:
        mnew = MODE_DESTINATION  # the leader yields to no one: straight to its destination
    hold = must_hold(i, x, y, dests, rank, cleared, present, coord)
    if hold:
        sr, ttr, target = orbit_command(x, y, psi, dests[i, 0], dests[i, 1], coord[C_ORBIT_R],
                                        coord[C_ORBIT_C], w, dt)
    elif mnew == MODE_PLAN:
        sr, ttr = plan_command(x, y, psi, segs[i], nseg[i], t, t0, ratio, v, vi, w, dt,
                               dests[i, 0], dests[i, 1], wx, wy, ref)
        target = _wrap_2pi(psi + sr * w * ttr)
    else:
        cx, cy = dests[i, 0], dests[i, 1]
        if mnew != MODE_DESTINATION:
            cx, cy = centroids[paths[i, tg], 0], centroids[paths[i, tg], 1]
        sr, ttr = _resume_command(x, y, psi, cx, cy, vi, w, dt)
        target = math.atan2(cx - x, cy - y)
    s, tt, nswap, keep = priority_command(i, t, psi, s, tt, sr, ttr, target, obeyed, levels,
                                          ids, lo, hi, rg, rank, coord, leader, last_leader,
                                          manoeuvre, swaps, nswap, events, count)
    if keep:
        if md[i] == MODE_DAA:
            resumes[i, mnew - MODE_PATH] += 1
        if hold and mnew == MODE_PLAN:  # a held regular has left its plan
            mnew = MODE_DESTINATION
            deviated[i] = True
        md[i], tgt[i], prog[i] = mnew, tg, pg
    else:
        _obeys(i, ni, t, t0, ratio, cell_time, md, prog, npath, deviated)
    return s, tt, nswap


@njit(cache=True)
def _obeys(i, ni, t, t0, ratio, cell_time, md, prog, npath, deviated):
    """Aircraft ``i`` flies a resolution: a regular on plan leaves it (its progress held at the
    path cell its plan had reached) and has deviated for the rest of its flight."""
    if i != ni and md[i] == MODE_PLAN:
        held = int(math.floor((_ref_time(t, t0, ratio) - t0) / cell_time + 0.5))
        prog[i] = min(max(held, 0), npath[i] - 1)
    md[i] = MODE_DAA
    if i != ni:
        deviated[i] = True


@njit(cache=True)
def simulate_rec_kernel(origins, dests, segs, nseg, paths, npath, centroids, neigh, half,
                        cell_time, fp, p, rules, pert, wind, noise, coord, rank0):
    """Fly one recovery scenario (module docstring). Returns ``(state, turn, turn_time,
    end_step, arrived, alert, mode, obey, deviated, resumes, track error, coordination log,
    events lost)``.

    ``coord`` and ``rank0`` select the coordination rules (as in
    :func:`aamverify.flight.daa_loop.simulate_daa_kernel`; all zero, the paper's loop, bit for
    bit, nothing logged). Under them the resume command of an obeying aircraft is its mode's
    (a regular on plan: its plan's tracking command), a regular that holds or flies a
    resolution has deviated, and one that keeps its command under the priority rule has not.

    The perturbation inputs are those of
    :meth:`aamverify.flight.kinematics.Perturbation.kernel_arrays`:
    ``pert`` rows ``[delay, speed error, heading error]`` (a regular's delay is already in its
    reference ``segs``, which starts at it; the intruder's row has no delay, its appearance is
    ``rules[0]``), ``wind`` (East, North), ``noise`` ``(K, n, 4)`` or ``(0, n, 4)``. All zero,
    the kernel flies exactly the unperturbed scenario."""
    v, w, dt, timeout, capture = fp[0], fp[1], fp[2], fp[3], fp[4]
    wx, wy = wind[0], wind[1]
    windy = wx != 0.0 or wy != 0.0
    n = origins.shape[0]
    ni = n - 1  # the intruder
    k_max = int(math.ceil(timeout / dt - 1e-9))
    state = np.full((k_max + 1, n, 3), np.nan)
    turn = np.zeros((k_max, n), dtype=np.int8)
    turn_time = np.zeros((k_max, n))
    alert = np.zeros((k_max + 1, n), dtype=np.int8)
    mode = np.full((k_max + 1, n), MODE_ABSENT, dtype=np.int8)
    obey = np.zeros((k_max + 1, n), dtype=np.bool_)
    end_step = np.full(n, k_max, dtype=np.int64)
    arrived = np.zeros(n, dtype=np.bool_)  # also "absent" for the intruder before it appears
    deviated = np.zeros(n, dtype=np.bool_)
    resumes = np.zeros((n, 3), dtype=np.int64)
    md = np.zeros(n, dtype=np.int64)
    tgt = np.zeros(n, dtype=np.int64)
    prog = np.zeros(n, dtype=np.int64)
    appear = int(math.ceil(rules[0] / dt - 1e-9))
    pairwise = rules[1] > 0.0
    failure = rules[2]
    # each regular's first decision step (its delay rounded up to a decision instant); absent,
    # like the intruder before it appears, until then (flagged in ``arrived``: nobody's traffic)
    start = np.zeros(n, dtype=np.int64)
    last_start = appear
    for i in range(ni):
        if pert[i, 0] > 0.0:
            start[i] = int(math.ceil(pert[i, 0] / dt - 1e-9))
        last_start = max(last_start, start[i])
        if start[i] == 0:
            xr, yr, pr = _ref_state(segs[i], nseg[i], 0.0, v, w)
            if pert[i, 2] != 0.0:
                pr = _wrap_2pi(pr + pert[i, 2])
            state[0, i, 0], state[0, i, 1], state[0, i, 2] = xr, yr, pr
        else:
            arrived[i] = True
    psi0 = _wrap_2pi(math.atan2(dests[ni, 0] - origins[ni, 0], dests[ni, 1] - origins[ni, 1]))
    if pert[ni, 2] != 0.0:
        psi0 = _wrap_2pi(psi0 + pert[ni, 2])
    first = np.array([origins[ni, 0], origins[ni, 1], psi0])
    md[ni] = MODE_DESTINATION
    if appear == 0:
        state[0, ni] = first
    else:
        arrived[ni] = True
    hyst = np.empty((n, n, K))
    scal = np.empty((n, NB))
    edges = np.empty((n, MAX_EDGES, EDGE_WIDTH))
    for i in range(n):
        hyst[i] = hysteresis_init(n)
        band_state_reset(scal[i])
    rows = np.empty((n, 4))
    own = np.empty(4)
    ref = np.empty(6)
    dev_snap = np.zeros(n, dtype=np.bool_)
    err = 0.0
    seq = coord[C_SEQ] > 0.0
    coordinated = seq or coord[C_RES] > 0.0
    rank = rank0.copy()
    cleared, holding, logged, manoeuvre, present, events, count, swaps = coordination_state(
        n, k_max, coordinated)
    leader, last_leader = -1, -1
    lo = np.empty(0)
    hi = np.empty(0)
    rg = np.empty(0, dtype=np.int64)
    no_levels = np.zeros(0, dtype=np.int64)
    k_end = k_max
    for k in range(k_max):
        t = k * dt
        nswap = 0
        if k == appear and appear > 0:
            state[k, ni] = first
            arrived[ni] = False
        for i in range(ni):
            if k == start[i] and k > 0:  # a late regular appears on its (late) reference
                xr, yr, pr = _ref_state(segs[i], nseg[i], t, v, w)
                if pert[i, 2] != 0.0:
                    pr = _wrap_2pi(pr + pert[i, 2])
                state[k, i, 0], state[k, i, 1], state[k, i, 2] = xr, yr, pr
                arrived[i] = False
        if coordinated:
            leader = coordination_step(state, k, t, dests, arrived, rank, cleared, holding,
                                       logged, present, coord, events, count)
        sensed_rows(state, k, v, pert, wx, wy, windy, noise, rows)
        # one snapshot of who deviates, for every decision of this instant
        failed = t >= failure
        obey_all = failed or not arrived[ni]
        for i in range(n):
            dev_snap[i] = deviated[i] and not arrived[i]
            if dev_snap[i]:
                obey_all = True
        for i in range(n):
            x, y, psi = state[k, i, 0], state[k, i, 1], state[k, i, 2]
            if arrived[i]:
                state[k + 1, i, 0], state[k + 1, i, 1], state[k + 1, i, 2] = x, y, psi
                continue
            vi = v + pert[i, 1]
            ratio = vi / v  # a regular's reference time runs at its airspeed (sim_cells)
            t0 = segs[i, 0, 0] if i != ni else 0.0
            traffic, ids = traffic_for(rows, arrived, i, rank, coord, p[P_DTHR])
            m = traffic.shape[0]
            top = 0
            obeyed = 0
            right, left = math.nan, math.nan
            levels = no_levels
            if pairwise:
                obey[k, i] = failed or i == ni or dev_snap[i]
            else:
                obey[k, i] = obey_all
            if m > 0:
                for c in range(4):
                    own[c] = rows[i, c]
                out = stateful_step(hyst[i], ids, scal[i], edges[i], own, traffic, t, p)
                levels, right, left = out[0], out[4], out[5]
                lo, hi, rg = out[1], out[2], out[3]
                for q in range(m):
                    top = max(top, levels[q])
                    if pairwise:
                        j = ids[q]
                        if failed or i == ni or j == ni or dev_snap[i] or dev_snap[j]:
                            obeyed = max(obeyed, levels[q])
                            obey[k, i] = True
                if not pairwise and obey_all:
                    obeyed = top
            alert[k, i] = top
            s, tt = 0, 0.0
            if coordinated:
                s, tt, nswap = _coordinated(i, ni, t, x, y, psi, obeyed, levels, ids, lo, hi,
                                            rg, right, left, md, tgt, prog, deviated, resumes,
                                            segs, nseg, paths, npath, centroids, neigh, half,
                                            cell_time, dests, rank, cleared, present, coord,
                                            leader, last_leader, manoeuvre, swaps, nswap,
                                            events, count, v, vi, w, dt, wx, wy, ratio, t0,
                                            ref)
            elif obeyed >= 2:
                s, tt = resolution_command(psi, right, left, w, dt)
                _obeys(i, ni, t, t0, ratio, cell_time, md, prog, npath, deviated)
            elif i == ni:
                md[i] = MODE_DESTINATION
                s, tt = _resume_command(x, y, psi, dests[i, 0], dests[i, 1], vi, w, dt)
            elif md[i] == MODE_PLAN:
                s, tt = plan_command(x, y, psi, segs[i], nseg[i], t, t0, ratio, v, vi, w, dt,
                                     dests[i, 0], dests[i, 1], wx, wy, ref)
            else:
                if md[i] == MODE_DAA:  # alerts cleared: choose the resume path
                    mnew, tgt[i], prog[i] = _choose_resume(x, y, psi, prog[i], paths[i],
                                                           npath[i], centroids, neigh, half)
                    md[i] = mnew
                    resumes[i, mnew - MODE_PATH] += 1
                if md[i] == MODE_DESTINATION:
                    s, tt = _resume_command(x, y, psi, dests[i, 0], dests[i, 1], vi, w, dt)
                else:
                    c = paths[i, tgt[i]]
                    s, tt = _resume_command(x, y, psi, centroids[c, 0], centroids[c, 1], vi, w,
                                            dt)
            mode[k, i] = md[i]
            turn[k, i] = s
            turn_time[k, i] = tt
            x1, y1, p1 = fly(x, y, psi, s, tt, vi, w, wx, wy, dt)
            state[k + 1, i, 0], state[k + 1, i, 1], state[k + 1, i, 2] = x1, y1, p1
            if md[i] == MODE_PLAN:
                e = math.hypot(x1 - ref[0], y1 - ref[1])
                if e > err:
                    err = e
        for i in range(ni):  # a sought centroid reached: on to the next cell of the path
            if not arrived[i] and (md[i] == MODE_PATH or md[i] == MODE_NEIGHBOUR):
                c = paths[i, tgt[i]]
                ex, ey = state[k + 1, i, 0] - centroids[c, 0], state[k + 1, i, 1] - centroids[c, 1]
                if ex * ex + ey * ey <= capture * capture and tgt[i] < npath[i] - 1:
                    prog[i] = tgt[i]
                    tgt[i] += 1
                    md[i] = MODE_PATH
        if coordinated:
            last_leader = leader
            done = coordination_arrivals(state, k + 1, (k + 1) * dt, dests, capture, arrived,
                                         end_step, cleared, seq, logged, rank, swaps, nswap,
                                         events, count)
        else:
            done = _arrivals(state, k + 1, dests, capture, arrived, end_step)
        if done and k + 1 > last_start:
            k_end = k + 1
            break
    return (state[: k_end + 1].copy(), turn[:k_end].copy(), turn_time[:k_end].copy(), end_step,
            arrived, alert[: k_end + 1].copy(), mode[: k_end + 1].copy(),
            obey[: k_end + 1].copy(), deviated, resumes, err, events[: count[0]].copy(),
            count[1])


def plan_arrivals(references: tuple[np.ndarray, ...]) -> np.ndarray:
    """When each regular's plan reaches its destination centroid (s): a reference's last row
    (:func:`aamverify.flight.cells.reference_segments`) starts there."""
    return np.array([r[-1, 0] for r in references], dtype=np.float64)


def fly_recovery(lattice: HexLattice, schedules: tuple[CellSchedule, ...],
                 intruder_xy: tuple[tuple[float, float], tuple[float, float]],
                 fp: FlightParams, daa_params: np.ndarray,
                 rules: RecoveryRules = RecoveryRules(),
                 perturbation: Perturbation | None = None,
                 coordination: Coordination | None = None, scenario: int = 0) -> RecoveryFlight:
    """Fly the regulars' ``schedules`` (each from t = 0) and the intruder from
    ``intruder_xy = (origin, destination)`` (m; any points, inside the lattice or not), under
    the rules of a ``[coordination]`` table if it enables any (``scenario`` seeds a random
    order; with ``eta-at-departure`` a regular's key is its plan's arrival time at its
    destination centroid, and the intruder ranks last).

    ``perturbation`` (per aircraft: the regulars in order, then the intruder; all zero flies
    bit for bit as without it): ``delay_s`` flies a regular's whole plan that much later
    (absent until then; the intruder's must be 0, its appearance is ``rules.appear_time_s``),
    ``speed_error_mps`` its airspeed (a regular on plan runs ahead of or behind its schedule),
    ``heading_error_rad`` its initial track, ``wind_mps`` carries everyone (the plan tracker
    knows it), ``position_noise_m`` and ``velocity_noise_mps`` perturb what the DAA sees
    (seeded by ``noise_seed``). The central system does not see the perturbations: a regular
    counts as on plan until it obeys an alert (docs/sim.md, "daa_rec choices")."""
    rules.check(fp)
    if not schedules:
        raise InputError("a recovery scenario needs at least one regular aircraft")
    for i, s in enumerate(schedules):
        if s.times[0] != 0.0 or s.stuck:
            raise InputError(f"regular V{i}: its plan must start at t = 0 (got "
                             f"{s.times[0]} s): allowed a strategic plan's schedule")
        for cell in s.cells:
            lattice.check_cell(cell)
    if daa_params is None:
        raise InputError("fly_recovery needs the DAA parameters (daa.kernels.params_array)")
    nr = len(schedules)
    try:
        pert, wind, noise = (perturbation or Perturbation()).kernel_arrays(nr + 1, fp)
    except ValueError as exc:
        raise InputError(f"recovery perturbation: {exc}") from None
    if pert[nr, 0] != 0.0:
        raise InputError(f"intruder delay {pert[nr, 0]} s: allowed 0 (its appearance is the "
                         "recovery rules' appear time)")
    if not (np.isfinite(pert).all() and np.isfinite(wind).all()):
        raise InputError("recovery perturbation: allowed finite values")
    c = lattice.centroids
    flown = tuple(s if d == 0.0 else replace(s, times=tuple(t + d for t in s.times))
                  for s, d in zip(schedules, pert[:nr, 0], strict=True))
    refs = tuple(reference_segments(c, s, fp) for s in flown)
    width = max(len(r) for r in refs)
    segs = np.zeros((nr, width, 6))
    nseg = np.zeros(nr, dtype=np.int64)
    plen = max(len(s.cells) for s in schedules)
    paths = np.full((nr, plen), -1, dtype=np.int64)
    npath = np.zeros(nr, dtype=np.int64)
    for i, (r, s) in enumerate(zip(refs, schedules, strict=True)):
        segs[i, : len(r)] = r
        nseg[i] = len(r)
        paths[i, : len(s.cells)] = s.cells
        npath[i] = len(s.cells)
    (o_xy, d_xy) = intruder_xy
    origins = np.vstack([c[[s.cells[0] for s in schedules]], np.asarray(o_xy, float)[None]])
    dests = np.vstack([c[[s.dest for s in schedules]], np.asarray(d_xy, float)[None]])
    origins = np.ascontiguousarray(origins, dtype=np.float64)
    dests = np.ascontiguousarray(dests, dtype=np.float64)
    if not np.isfinite(origins).all() or not np.isfinite(dests).all():
        raise InputError("intruder origin and destination must be finite points (m)")
    cell_time = cell_time_s(lattice, fp)
    coord, rank = disabled(), np.arange(nr + 1, dtype=np.int64)
    if coordination is not None and coordination.enabled:
        coord = coord_array(coordination, lattice.spacing)
        # the intruder, with no plan, gives way to the aircraft that have one
        plan_eta = np.append(plan_arrivals(refs), math.inf)
        delays = np.append(pert[:nr, 0], rules.appear_time_s)
        rank = priority_keys(coordination, origins, dests, delays, fp.speed_mps + pert[:, 1],
                             fp.decision_period_s, scenario, plan_eta)
    out = simulate_rec_kernel(origins, dests, segs, nseg, paths, npath,
                              np.ascontiguousarray(c, dtype=np.float64),
                              np.ascontiguousarray(lattice.neighbour_table, dtype=np.int64),
                              lattice.spacing / 2.0, cell_time, fp.as_array(), daa_params,
                              rules.as_array(), pert, wind, noise, coord, rank)
    (state, turn, turn_time, end_step, arrived, alert, mode, obey, deviated, resumes, err,
     events, lost) = out
    if lost:
        raise RuntimeError(f"coordination log overflow: {lost} events lost")
    traj = Trajectory(fp, origins, dests, state, turn, turn_time, end_step, arrived, alert,
                      fp.speed_mps + pert[:, 1], (float(wind[0]), float(wind[1])))
    for a in (mode, obey, deviated, resumes, events):
        a.setflags(write=False)
    return RecoveryFlight(traj, tuple(schedules), refs, mode, obey, deviated, resumes,
                          float(rules.appear_time_s), float(err), events)


def measure_recovery(flight: RecoveryFlight, mp: MetricParams) -> ScenarioMetrics:
    """:func:`aamverify.flight.metrics.measure`, with the intruder's flight time and flown distance
    counted from its appearance."""
    m = measure(flight.trajectory, mp)  # flown distance already counts from appearance
    return replace(m, flight_time_s=np.maximum(m.flight_time_s - flight.start_s, 0.0))
