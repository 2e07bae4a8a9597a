"""The paper's Fig. 4 DAA loop for the ``daa_u`` sets, as one numba kernel over the DAA kernels.

Once per decision period, from one snapshot of all states, each active aircraft in id order:

1. calls its DAA with every other active aircraft: by default the stateful DAIDALUS of
   :mod:`aamverify.daa.stateful` (alert hysteresis, M-of-N bands, band, resolution and
   preferred-direction persistence; its state kept per ownship in ``hyst``, ``scal`` and
   ``edges``), or, with ``[daa] bands_hysteresis = false``, the earlier variant (alert hysteresis
   only, stateless resolutions);
2. if any displayed alert is level ≥ 2: turns clockwise toward the right-hand (persistent)
   resolution if it is finite, else counter-clockwise toward the left-hand one if finite, else
   holds its track;
3. otherwise resumes toward its destination (:func:`aamverify.flight.kinematics._resume_command`).

Then every aircraft flies its command over the interval in closed form and arrivals are checked
(:mod:`aamverify.flight.kinematics`). The perturbation inputs (``pert``, ``wind``, ``noise``: see
:meth:`aamverify.flight.kinematics.Perturbation.kernel_arrays`) change only the set-up, the rows
the DAA sees and the flight step; all zero, the kernel flies exactly the unperturbed scenario. The
DAIDALUS-compatible computations are :mod:`aamverify.daa.kernels`; nothing of DAA is
re-implemented here.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from aamverify.daa.kernels import (
    EDGE_WIDTH,
    MAX_EDGES,
    NB,
    P_BANDS_HYSTERESIS,
    P_DTHR,
    K,
    band_state_reset,
    conflict_intervals,
    hysteresis_init,
    hysteresis_step,
    resolutions,
    stateful_step,
)
from aamverify.flight.coordination import (
    C_RES,
    C_SEQ,
    alert_command,
    coord_array,
    coordinated_command,
    coordination_arrivals,
    coordination_state,
    coordination_step,
    disabled,
    priority_keys,
    traffic_for,
)
from aamverify.flight.kinematics import (
    FlightParams,
    Guidance,
    Perturbation,
    Trajectory,
    _arrivals,
    _departures,
    _perturb_start,
    _resume_command,
    _simulate_direct,
    _start,
    fly,
)
from aamverify.model import Coordination

__all__ = ["sensed_rows", "simulate", "simulate_daa_kernel", "simulate_logged"]


@njit(cache=True)
def sensed_rows(state: np.ndarray, k: int, v: float, pert: np.ndarray, wx: float, wy: float,
                windy: bool, noise: np.ndarray, rows: np.ndarray) -> None:
    """Every aircraft's state as the DAA sees it at instant ``k`` into ``rows`` (``[x, y, vx,
    vy]``): its position and ground velocity (its own airspeed, the wind) plus the sensor
    noise of that instant, if any. The rows of the DAA loops, uniform and recovery."""
    for i in range(rows.shape[0]):
        psi = state[k, i, 2]
        vi = v + pert[i, 1]
        rows[i, 0] = state[k, i, 0]
        rows[i, 1] = state[k, i, 1]
        rows[i, 2] = vi * math.sin(psi)
        rows[i, 3] = vi * math.cos(psi)
        if windy:
            rows[i, 2] += wx
            rows[i, 3] += wy
        if noise.shape[0] > 0:
            for c in range(4):
                rows[i, c] += noise[k, i, c]


@njit(cache=True)
def simulate_daa_kernel(origins: np.ndarray, dests: np.ndarray, fp: np.ndarray, p: np.ndarray,
                        pert: np.ndarray, wind: np.ndarray, noise: np.ndarray,
                        coord: np.ndarray, rank0: np.ndarray):
    """Fly one scenario with DAA guidance; returns the
    :class:`aamverify.flight.kinematics.Trajectory` arrays
    ``(state, turn, turn_time, end_step, arrived, alert)`` and the coordination log
    ``(events, events lost)``. ``coord`` (:func:`aamverify.flight.coordination.coord_array`)
    and ``rank0`` (each aircraft's priority rank) select the coordination rules; all zero, the
    paper's loop is flown exactly and nothing is logged."""
    v, w, dt, capture = fp[0], fp[1], fp[2], fp[4]
    k_max, state, turn, turn_time, alert, end_step, arrived = _start(origins, dests, fp)
    n = origins.shape[0]
    start, first = _perturb_start(state, pert, dt, arrived)
    seq = coord[C_SEQ] > 0.0
    coordinated = seq or coord[C_RES] > 0.0
    rank = rank0.copy()
    cleared, held, logged, manoeuvre, present, events, count, swaps = coordination_state(
        n, k_max, coordinated)
    leader, last_leader = -1, -1
    lo = np.empty(0)
    hi = np.empty(0)
    rg = np.empty(0, dtype=np.int64)
    no_levels = np.zeros(0, dtype=np.int64)
    last_start = start.max()
    windy = wind[0] != 0.0 or wind[1] != 0.0
    hyst = np.empty((n, n, K))
    scal = np.empty((n, NB))
    edges = np.empty((n, MAX_EDGES, EDGE_WIDTH))
    stateful = p[P_BANDS_HYSTERESIS] > 0.0
    for i in range(n):
        hyst[i] = hysteresis_init(n)
        band_state_reset(scal[i])
    rows = np.empty((n, 4))  # [x, y, vx, vy] of every aircraft at the current instant
    own = np.empty(4)
    k_end = k_max
    for k in range(k_max):
        t = k * dt
        _departures(state, k, start, first, arrived)
        nswap = 0
        if coordinated:
            leader = coordination_step(state, k, t, dests, arrived, rank, cleared, held, logged,
                                       present, coord, events, count)
        sensed_rows(state, k, v, pert, wind[0], wind[1], windy, noise, rows)
        for i in range(n):
            x, y, psi = state[k, i, 0], state[k, i, 1], state[k, i, 2]
            if arrived[i]:
                state[k + 1, i, 0], state[k + 1, i, 1], state[k + 1, i, 2] = x, y, psi
                continue
            # the other active aircraft (under yield: those that outrank it or are within
            # DTHR), in id order, and this ownship's hysteresis rows for them
            traffic, ids = traffic_for(rows, arrived, i, rank, coord, p[P_DTHR])
            m = traffic.shape[0]
            s, tt = 0, 0.0
            levels = no_levels
            top = 0
            if m > 0:
                for c in range(4):
                    own[c] = rows[i, c]
                if stateful:
                    out = stateful_step(hyst[i], ids, scal[i], edges[i], own, traffic, t, p)
                    levels, right, left = out[0], out[4], out[5]
                    lo, hi, rg = out[1], out[2], out[3]
                    for q in range(m):
                        top = max(top, levels[q])
                else:
                    # The earlier variant: alert hysteresis only, stateless resolutions.
                    pair = np.empty((m, K))
                    for q in range(m):
                        pair[q] = hyst[i, ids[q]]
                    levels = hysteresis_step(pair, conflict_intervals(own, traffic, p), t, p)
                    for q in range(m):
                        hyst[i, ids[q]] = pair[q]
                        top = max(top, levels[q])
                    right, left = math.nan, math.nan
                    if top >= 2:
                        right, left = resolutions(own, traffic, levels, p)
                if top >= 2:
                    s, tt = alert_command(psi, right, left, lo, hi, rg, coord, w, dt,
                                          math.atan2(dests[i, 0] - x, dests[i, 1] - y))
            alert[k, i] = top
            if coordinated:
                s, tt, nswap = coordinated_command(
                    i, t, x, y, psi, dests, s, tt, top, levels, ids, lo, hi, rg,
                    rank, cleared, present, coord, leader, last_leader, manoeuvre, swaps, nswap,
                    events, count, v, w, dt)
            elif top < 2:
                s, tt = _resume_command(x, y, psi, dests[i, 0], dests[i, 1], v, w, dt)
            turn[k, i] = s
            turn_time[k, i] = tt
            x1, y1, p1 = fly(x, y, psi, s, tt, v + pert[i, 1], w, wind[0], wind[1], dt)
            state[k + 1, i, 0], state[k + 1, i, 1], state[k + 1, i, 2] = x1, y1, p1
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
            arrived, alert[: k_end + 1].copy(), events[: count[0]].copy(), count[1])


def simulate(origins: np.ndarray, destinations: np.ndarray, params: FlightParams,
             guidance: Guidance = Guidance.DAA, daa_params: np.ndarray | None = None,
             perturbation: Perturbation | None = None) -> Trajectory:
    """Fly one scenario from its origin centroids (``(n, 2)`` m) to its destinations;
    ``perturbation`` (DAA guidance only) departs from the paper's scenario."""
    return simulate_logged(origins, destinations, params, guidance, daa_params,
                           perturbation)[0]


def simulate_logged(origins: np.ndarray, destinations: np.ndarray, params: FlightParams,
                    guidance: Guidance = Guidance.DAA, daa_params: np.ndarray | None = None,
                    perturbation: Perturbation | None = None,
                    coordination: Coordination | None = None, spacing_m: float = 0.0,
                    scenario: int = 0) -> tuple[Trajectory, np.ndarray]:
    """:func:`simulate` under the rules of a ``[coordination]`` table (cell spacing
    ``spacing_m``; ``scenario`` seeds a random order), and the flight's coordination log (rows
    ``[t, aircraft, event code, argument]``, :mod:`aamverify.flight.coordination`; empty
    without coordination)."""
    o = np.ascontiguousarray(origins, dtype=np.float64)
    d = np.ascontiguousarray(destinations, dtype=np.float64)
    fp = params.as_array()
    n = o.shape[0]
    pert, wind, noise = (perturbation or Perturbation()).kernel_arrays(n, params)
    coord, rank = disabled(), np.arange(n, dtype=np.int64)
    if coordination is not None and coordination.enabled:
        coord = coord_array(coordination, spacing_m)
        rank = priority_keys(coordination, o, d, pert[:, 0], params.speed_mps + pert[:, 1],
                             params.decision_period_s, scenario)
    events = np.zeros((0, 4))
    if guidance == Guidance.DIRECT:
        if perturbation is not None and perturbation != Perturbation():
            raise ValueError("Guidance.DIRECT flies unperturbed scenarios only")
        if coord.any():
            raise ValueError("Guidance.DIRECT flies no coordination")
        out = _simulate_direct(o, d, fp)
    else:
        if daa_params is None:
            raise ValueError("Guidance.DAA needs daa_params (aamverify.daa.kernels.params_array)")
        *out, events, lost = simulate_daa_kernel(o, d, fp, daa_params, pert, wind, noise, coord,
                                                 rank)
        if lost:
            raise RuntimeError(f"coordination log overflow: {lost} events lost")
    state, turn, turn_time, end_step, arrived, alert = out
    traj = Trajectory(params, o, d, state, turn, turn_time, end_step, arrived, alert,
                      params.speed_mps + pert[:, 1], (float(wind[0]), float(wind[1])))
    return traj, events
