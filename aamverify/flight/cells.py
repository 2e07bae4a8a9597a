"""The cell methods flown continuously: an aircraft follows its cell path centroid to centroid.

A cell method (Strategic or Collaborative) gives each aircraft a *schedule*: the cells it holds
and when it passes each cell's centroid, one cell per cell time ``T = S / v``. This module turns
a schedule into a flight in the closed-form flight model of :mod:`aamverify.flight.kinematics` and
checks the flight against the discrete contract.

**Reference path.** The legs join consecutive centroids (length ``S``, flown in ``T``). A corner
of turn angle θ (a multiple of 60° on the hexagonal lattice) is flown as a symmetric three-arc
manoeuvre at the turn-rate limit — away from the turn by β, toward it by θ + 2β, away by β —
that leaves the in-leg ``a`` metres before the centroid and joins the out-leg ``a`` metres after
it, with length exactly ``2a``: the same length as the legs it replaces, so the aircraft keeps
its schedule at constant speed and crosses every cell border at the scheduled instant, at the
middle of the edge. It bulges to the outer side of the corner (the paper's Fig. 3 remark); a
180° reversal is the "light bulb" turn (β = 60°). :func:`corner` solves ``(β, a)``; every
manoeuvre stays within ``a ≤ 1,433 m`` of the centroid, inside the cell (inradius 2,000 m).

**Flight.** The reference has arcs that start between decision instants, which the flight model
(one arc from the start of each 1 s interval, then straight) cannot fly exactly, so each
aircraft *tracks* it: once per decision period it picks the command ``(s, turn time)`` whose
closed-form end state is nearest to the reference state one period later (position, and track
weighted by ``v·Δt`` metres per radian). The flown trajectory is exact in the flight model; its
distance from the reference is the tracking error, reported per scenario
(``track_error_m``) together with the contract excess (below).

**Contract.** Aircraft ``i`` holds the ``k``-th cell of its schedule over
``[t_k − T/2, t_k + T/2]`` (its centroid time ``t_k`` ± half a cell time; from its appearance at
the origin, to its arrival at the destination). :func:`contract_excess` measures how far outside
the held cell (both cells at a border instant) each aircraft gets at the metric points; the
discrete exclusivity proof carries over to the continuous flight up to that excess.

Arrival and metrics are those of DAA (:mod:`aamverify.flight.kinematics`,
:mod:`aamverify.flight.metrics`): an
aircraft arrives at the first decision instant within ``v·Δt`` of its destination centroid.
An aircraft that has not appeared yet (``collab_rec``'s intruder before it enters) has NaN
states, which the metrics skip.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from functools import cache

import numpy as np
from numba import njit

from aamverify.airspace import HexLattice
from aamverify.flight.kinematics import (
    FlightParams,
    Perturbation,
    Trajectory,
    _arrivals,
    _resume_command,
    _wrap_2pi,
    _wrap_pi,
    arc_end,
    fly,
)
from aamverify.flight.metrics import MetricParams, ScenarioMetrics, measure

__all__ = [
    "CONTRACT_TOLERANCE_M",
    "CellFlight",
    "CellSchedule",
    "cell_time_s",
    "Corner",
    "contract_excess",
    "corner",
    "fly_schedules",
    "measure_flight",
    "plan_command",
    "reference_segments",
]

#: Candidate turn times per turn direction of the tracking search (then refined).
_GRID = 8
#: Weight of the track error in the tracking cost, in (v·Δt)² per rad² (see docs/sim.md).
LAM_SCALE = 64.0
#: Cross-track error (m) below which a straight reference is flown straight without a search.
_ON_LINE_M = 0.05


#: The contract tolerance the cell flights are held to (m): docs/sim.md, tests/test_sim_cells.py.
CONTRACT_TOLERANCE_M = 10.0


def cell_time_s(lattice: HexLattice, fp: FlightParams) -> float:
    """The cell time T = spacing / ground speed: a schedule's slot, the time between two
    centroids (about 90.09 s in the paper)."""
    return lattice.spacing / fp.speed_mps


@dataclass(frozen=True)
class CellSchedule:
    """One aircraft's cells and centroid times (s); ``cells[0]`` is its origin, entered at
    ``times[0]`` (its appearance; ``inf`` if it never appears), ``cells[-1]`` its destination.
    ``stuck`` marks a schedule cut short by a Collaborative play that stopped at a violation
    (the aircraft leaves at its last centroid); ``destination`` is then its mission's."""

    cells: tuple[int, ...]
    times: tuple[float, ...]
    stuck: bool = False
    destination: int | None = None

    def __post_init__(self) -> None:
        if len(self.cells) != len(self.times) or not self.cells:
            raise ValueError("a schedule needs one centroid time per cell")

    @property
    def dest(self) -> int:
        return self.cells[-1] if self.destination is None else self.destination

    @property
    def appears(self) -> bool:
        return math.isfinite(self.times[0])


@dataclass(frozen=True)
class Corner:
    """The three-arc manoeuvre of a turn of ``theta`` rad (> 0): arcs of ``beta``,
    ``theta + 2 beta`` and ``beta`` rad; it spans ``a`` m of each leg."""

    theta: float
    beta: float
    a: float

    @property
    def duration_s_per_radius(self) -> float:
        return self.theta + 4.0 * self.beta


def _three_arc_displacement(beta: float, theta: float) -> float:
    """Displacement along the bisector (track θ/2) of the unit-radius three-arc path
    (−β, θ + 2β, −β) from track 0: signed, so that the 180° case has a root."""
    x = y = psi = 0.0
    for s, ang in ((-1, beta), (1, theta + 2 * beta), (-1, beta)):
        x, y, psi = arc_end(x, y, psi, s, 1.0, 1.0, ang)
    return x * math.sin(theta / 2) + y * math.cos(theta / 2)


@cache
def corner(theta: float, turn_radius_m: float) -> Corner:
    """Solve the equal-length corner of a turn of ``theta`` (0 < θ ≤ π) for a turn radius.

    Symmetric about the corner's bisector, the path's displacement lies along the bisector; it
    must equal the legs' ``2a cos(θ/2)`` with ``2a`` its length ``r(θ + 4β)``. At β = 0 the
    chord is too long (tan(θ/2) > θ/2) and it shrinks as β grows: bisection on β.
    """
    if not 0 < theta <= math.pi + 1e-9:
        raise ValueError(f"turn angle {theta} rad: allowed 0 < θ ≤ π")
    theta = min(theta, math.pi)

    def g(b: float) -> float:
        return _three_arc_displacement(b, theta) - (theta + 4 * b) * math.cos(theta / 2)

    lo, hi = 0.0, math.pi / 2
    if g(hi) > 0:
        raise ValueError("no equal-length corner")
    for _ in range(80):
        mid = 0.5 * (lo + hi)
        if g(mid) > 0:
            lo = mid
        else:
            hi = mid
    beta = 0.5 * (lo + hi)
    return Corner(theta, beta, turn_radius_m * (theta + 4 * beta) / 2)


def _track(dx: float, dy: float) -> float:
    return math.atan2(dx, dy) % (2 * math.pi)


def reference_segments(centroids: np.ndarray, sched: CellSchedule, fp: FlightParams,
                       tail_s: float = 5.0) -> np.ndarray:
    """The reference path of a schedule as ``(m, 6)`` rows ``(t0, x0, y0, track0, s, duration)``:
    straight (``s = 0``) or arcs at the rate limit, in time order, ending ``tail_s`` beyond the
    destination centroid (on the last leg's line) so the tracker can look ahead."""
    v, w = fp.speed_mps, fp.turn_rate_rad_s
    r = v / w
    pts = centroids[list(sched.cells)]
    t0 = sched.times[0]
    n_legs = len(pts) - 1
    if n_legs == 0 or not math.isfinite(t0):
        return np.array([[t0 if math.isfinite(t0) else 0.0, pts[0, 0], pts[0, 1], 0.0, 0,
                          tail_s]])
    tracks = [_track(*(pts[k + 1] - pts[k])) for k in range(n_legs)]
    legs = [float(np.hypot(*(pts[k + 1] - pts[k]))) for k in range(n_legs)]
    turns = [0.0] + [_wrap_pi(tracks[k] - tracks[k - 1]) for k in range(1, n_legs)] + [0.0]
    corners = [None if abs(th) < 1e-6 else corner(abs(th), r) for th in turns]
    rows: list[tuple] = []
    t = t0
    for k in range(n_legs):
        c_in, c_out = corners[k], corners[k + 1]
        a_in = c_in.a if c_in is not None else 0.0
        a_out = c_out.a if c_out is not None else 0.0
        ux, uy = (pts[k + 1] - pts[k]) / legs[k]
        x, y = pts[k, 0] + a_in * ux, pts[k, 1] + a_in * uy  # on the leg: re-anchored exactly
        straight = legs[k] - a_in - a_out
        rows.append((t, x, y, tracks[k], 0, straight / v))
        t += straight / v
        x, y = x + straight * ux, y + straight * uy
        c = corners[k + 1]
        if c is None:
            continue
        sigma = 1 if turns[k + 1] > 0 else -1
        if abs(abs(turns[k + 1]) - math.pi) < 1e-6:
            sigma = 1  # a reversal loops clockwise (the DAA logic's bias)
        psi = tracks[k]
        for s, ang in ((-sigma, c.beta), (sigma, c.theta + 2 * c.beta), (-sigma, c.beta)):
            rows.append((t, x, y, psi, s, ang / w))
            x, y, psi = arc_end(x, y, psi, s, v, w, ang / w)
            t += ang / w
    end = pts[-1]
    rows.append((t, end[0], end[1], tracks[-1], 0, tail_s))
    return np.array(rows, dtype=np.float64)


@njit(cache=True)
def _ref_state(seg: np.ndarray, m: int, t: float, v: float, w: float):
    """Reference state at time ``t`` (clamped to the segments' span)."""
    j = 0
    while j + 1 < m and seg[j + 1, 0] <= t:
        j += 1
    tau = min(max(t - seg[j, 0], 0.0), seg[j, 5]) if j + 1 < m else max(t - seg[j, 0], 0.0)
    return arc_end(seg[j, 1], seg[j, 2], seg[j, 3], int(seg[j, 4]), v, w, tau)


@njit(cache=True)
def _cost(x, y, psi, s, tt, ref, v, w, dt, lam2, wx, wy):
    """Squared distance to the reference one period ahead, plus that of a second period flown
    turning the shortest way toward the reference track two periods ahead (a preview: a track
    lag going into a turn at the rate limit cannot be made up during it), plus the track error
    at the end weighted by ``lam2``. Positions are predicted with the wind ``(wx, wy)`` (the
    tracker knows it; without wind exactly the calm prediction)."""
    x1, y1, p1 = fly(x, y, psi, s, tt, v, w, wx, wy, dt)
    d = _wrap_pi(ref[5] - p1)
    s2 = 0 if abs(d) < 1e-12 else (1 if d > 0 else -1)
    x2, y2, p2 = fly(x1, y1, p1, s2, min(dt, abs(d) / w), v, w, wx, wy, dt)
    dp = _wrap_pi(p2 - ref[5])
    return ((x1 - ref[0]) ** 2 + (y1 - ref[1]) ** 2 + (x2 - ref[3]) ** 2 + (y2 - ref[4]) ** 2
            + lam2 * dp * dp)


@njit(cache=True)
def _track_command(x, y, psi, ref, v, w, dt, wx, wy):
    """The command ``(s, turn time)`` of least :func:`_cost`; ``ref`` holds the reference
    states one and two periods ahead."""
    lam2 = LAM_SCALE * (v * dt) ** 2
    best_s, best_t = 0, 0.0
    # on a straight reference, on its line and track: straight on (an along-track error,
    # which no command at constant speed can remove, does not start a search)
    cross = (x - ref[0]) * math.cos(ref[2]) - (y - ref[1]) * math.sin(ref[2])
    if (abs(_wrap_pi(psi - ref[2])) < 1e-5 and abs(_wrap_pi(ref[5] - ref[2])) < 1e-12
            and abs(cross) < _ON_LINE_M):
        return 0, 0.0
    best = _cost(x, y, psi, 0, 0.0, ref, v, w, dt, lam2, wx, wy)
    for s in (-1, 1):
        # grid, then golden-section refinement around the best grid point
        gb, gt = np.inf, 0.0
        for q in range(1, _GRID + 1):
            tt = dt * q / _GRID
            c = _cost(x, y, psi, s, tt, ref, v, w, dt, lam2, wx, wy)
            if c < gb:
                gb, gt = c, tt
        lo = max(0.0, gt - dt / _GRID)
        hi = min(dt, gt + dt / _GRID)
        phi = 0.6180339887498949
        a = hi - phi * (hi - lo)
        b = lo + phi * (hi - lo)
        ca = _cost(x, y, psi, s, a, ref, v, w, dt, lam2, wx, wy)
        cb = _cost(x, y, psi, s, b, ref, v, w, dt, lam2, wx, wy)
        for _ in range(16):
            if ca < cb:
                hi, b, cb = b, a, ca
                a = hi - phi * (hi - lo)
                ca = _cost(x, y, psi, s, a, ref, v, w, dt, lam2, wx, wy)
            else:
                lo, a, ca = a, b, cb
                b = lo + phi * (hi - lo)
                cb = _cost(x, y, psi, s, b, ref, v, w, dt, lam2, wx, wy)
        for tt, c in ((a, ca), (b, cb), (gt, gb)):
            if c < best:
                best, best_s, best_t = c, s, tt
    return best_s, best_t


@njit(cache=True)
def _ref_time(t: float, t0: float, ratio: float) -> float:
    """The reference time an aircraft flying ``ratio`` times the nominal speed has reached at
    time ``t`` (its reference starts at ``t0``): ``t`` itself at the nominal speed."""
    if ratio == 1.0:
        return t
    return t0 + (t - t0) * ratio


@njit(cache=True)
def plan_command(x: float, y: float, psi: float, seg: np.ndarray, nseg: int, t: float,
                 t0: float, ratio: float, v: float, vi: float, w: float, dt: float,
                 dest_x: float, dest_y: float, wx: float, wy: float, ref: np.ndarray):
    """The command ``(s, turn time)`` of an aircraft tracking its reference ``seg`` from
    ``(x, y, psi)`` at time ``t`` (``ref``: scratch for the reference one and two periods
    ahead). Past the reference's end and not arrived (only a perturbed flight gets there: on
    schedule it arrives within half a period of its centroid time): straight for the
    destination, as the DIRECT guidance flies. The cell flights' and the recovery regulars'."""
    t_ref = _ref_time(t + dt, t0, ratio)
    xr, yr, pr = _ref_state(seg, nseg, t_ref, v, w)
    ref[0], ref[1], ref[2] = xr, yr, pr
    ref[3], ref[4], ref[5] = _ref_state(seg, nseg, _ref_time(t + 2 * dt, t0, ratio), v, w)
    tail = seg[nseg - 1]
    if t_ref > tail[0] + tail[5]:
        return _resume_command(x, y, psi, dest_x, dest_y, vi, w, dt)
    return _track_command(x, y, psi, ref, vi, w, dt, wx, wy)


@njit(cache=True)
def _fly(segs: np.ndarray, nseg: np.ndarray, start: np.ndarray, dests: np.ndarray,
         last: np.ndarray, fp: np.ndarray, speed: np.ndarray, heading_error: np.ndarray,
         wind: np.ndarray):
    """Track every aircraft's reference; the :class:`Trajectory` arrays plus the largest
    tracking error (m) at a decision instant. ``start[i]``: first decision step present;
    ``last[i]``: for a stuck schedule, the step it leaves at (else −1). ``speed[i]``: its
    airspeed (a speed error flies the reference path at that speed, so it runs ahead of or
    behind its schedule); ``heading_error[i]``: added to its track when it appears; ``wind``:
    a constant wind (m/s East, North) that carries every aircraft and that the tracker knows."""
    v, w, dt, timeout, capture = fp[0], fp[1], fp[2], fp[3], fp[4]
    wx, wy = wind[0], wind[1]
    n = dests.shape[0]
    k_max = int(math.ceil(timeout / dt - 1e-9))
    state = np.full((k_max + 1, n, 3), np.nan)
    turn = np.zeros((k_max, n), dtype=np.int8)
    turn_time = np.zeros((k_max, n))
    alert = np.zeros((k_max + 1, n), dtype=np.int8)
    end_step = np.full(n, k_max, dtype=np.int64)
    arrived = np.zeros(n, dtype=np.bool_)
    gone = np.zeros(n, dtype=np.bool_)
    err = 0.0
    ref = np.empty(6)
    for i in range(n):
        if last[i] == 0:  # never appears (a play that stopped before it entered)
            gone[i] = True
            end_step[i] = 0
        elif start[i] == 0:
            xr, yr, pr = _ref_state(segs[i], nseg[i], 0.0, v, w)
            if heading_error[i] != 0.0:
                pr = _wrap_2pi(pr + heading_error[i])
            state[0, i, 0], state[0, i, 1], state[0, i, 2] = xr, yr, pr
    k_end = k_max
    for k in range(k_max):
        t = k * dt
        for i in range(n):
            if arrived[i] or gone[i]:
                state[k + 1, i] = state[k, i]
                continue
            if k + 1 < start[i]:
                continue
            if k + 1 == start[i]:  # appears on its reference at the next instant
                xr, yr, pr = _ref_state(segs[i], nseg[i], t + dt, v, w)
                if heading_error[i] != 0.0:
                    pr = _wrap_2pi(pr + heading_error[i])
                state[k + 1, i, 0], state[k + 1, i, 1], state[k + 1, i, 2] = xr, yr, pr
                continue
            vi = speed[i]
            ratio = vi / v
            t0 = segs[i, 0, 0]
            x, y, psi = state[k, i, 0], state[k, i, 1], state[k, i, 2]
            s, tt = plan_command(x, y, psi, segs[i], nseg[i], t, t0, ratio, v, vi, w, dt,
                                 dests[i, 0], dests[i, 1], wx, wy, ref)
            turn[k, i] = s
            turn_time[k, i] = tt
            x1, y1, p1 = fly(x, y, psi, s, tt, vi, w, wx, wy, dt)
            state[k + 1, i, 0], state[k + 1, i, 1], state[k + 1, i, 2] = x1, y1, p1
            e = math.hypot(x1 - ref[0], y1 - ref[1])  # the reference at t + Δt
            if e > err:
                err = e
        for i in range(n):  # a stuck play: the aircraft leaves where the play stopped
            if last[i] == k + 1 and not arrived[i]:
                gone[i] = True
                end_step[i] = k + 1
        done = _arrivals(state, k + 1, dests, capture, arrived, end_step)
        all_done = True
        for i in range(n):
            if not (arrived[i] or gone[i]):
                all_done = False
        if done or all_done:
            k_end = k + 1
            break
    return (state[: k_end + 1].copy(), turn[:k_end].copy(), turn_time[:k_end].copy(), end_step,
            arrived, alert[: k_end + 1].copy(), err)


@dataclass(frozen=True)
class CellFlight:
    """A flown cell scenario: the trajectory, each aircraft's schedule and reference, and the
    largest tracking error (m) at a decision instant."""

    trajectory: Trajectory
    schedules: tuple[CellSchedule, ...]
    references: tuple[np.ndarray, ...]
    track_error_m: float

    @property
    def start_s(self) -> np.ndarray:
        """Each aircraft's appearance time (its first centroid time)."""
        return np.array([s.times[0] for s in self.schedules])


def fly_schedules(lattice: HexLattice, schedules: tuple[CellSchedule, ...],
                  fp: FlightParams, perturbation: Perturbation | None = None) -> CellFlight:
    """Fly every aircraft's schedule from its appearance (its origin centroid time).

    ``perturbation`` departs from the schedule (all zero: flown bit for bit as without it):
    ``delay_s`` shifts an aircraft's whole schedule later (it flies its cells late),
    ``speed_error_mps`` flies its reference path at another airspeed (ahead of or behind the
    schedule), ``heading_error_rad`` turns its initial track, ``wind_mps`` carries every
    aircraft (the tracker knows it). The returned :class:`CellFlight` keeps the *planned*
    schedules, so :func:`contract_excess` measures the flight against the cells held by plan.
    Sensor noise has no meaning here (nothing is sensed): a non-zero one is a ValueError.
    """
    c = lattice.centroids
    n = len(schedules)
    pert = perturbation or Perturbation()
    delay, speed_err, hdg_err = (pert._column(name, n) for name in
                                 ("delay_s", "speed_error_mps", "heading_error_rad"))
    if pert._column("position_noise_m", n).any() or pert._column("velocity_noise_mps", n).any():
        raise ValueError("a cell flight senses nothing: Perturbation noise must be zero")
    if (delay < 0).any() or (delay >= fp.timeout_s).any():
        raise ValueError("Perturbation.delay_s must be in [0, timeout)")
    if (fp.speed_mps + speed_err <= 0).any():
        raise ValueError("Perturbation.speed_error_mps leaves a speed <= 0")
    flown = tuple(s if d == 0.0 else replace(s, times=tuple(t + d for t in s.times))
                  for s, d in zip(schedules, delay, strict=True))
    refs = tuple(reference_segments(c, s, fp) for s in flown)
    width = max(len(r) for r in refs)
    segs = np.zeros((n, width, 6))
    nseg = np.zeros(n, dtype=np.int64)
    for i, r in enumerate(refs):
        segs[i, : len(r)] = r
        nseg[i] = len(r)
    dt = fp.decision_period_s
    never = fp.n_steps + 2
    start = np.array([int(math.ceil(s.times[0] / dt - 1e-9)) if s.appears else never
                      for s in flown], np.int64)
    last = np.array([(int(math.floor(s.times[-1] / dt + 1e-9)) if s.appears else 0)
                     if s.stuck else -1 for s in flown], np.int64)
    dests = np.ascontiguousarray(c[[s.dest for s in schedules]], dtype=np.float64)
    origins = np.ascontiguousarray(c[[s.cells[0] for s in schedules]], dtype=np.float64)
    speed = fp.speed_mps + speed_err
    wind = np.asarray(pert.wind_mps, dtype=np.float64).reshape(2)
    state, turn, turn_time, end_step, arrived, alert, err = _fly(
        segs, nseg, start, dests, last, fp.as_array(), speed, hdg_err, wind)
    traj = Trajectory(fp, origins, dests, state, turn, turn_time, end_step, arrived, alert,
                      speed, (float(wind[0]), float(wind[1])))
    return CellFlight(traj, tuple(schedules), refs, float(err))


@njit(cache=True)
def _excess(pts, times, cells, t_in, t_out, m_cells, centroids, normals, half):
    n = pts.shape[1]
    worst = np.zeros(n)
    for i in range(n):
        for q in range(pts.shape[0]):
            x, y = pts[q, i, 0], pts[q, i, 1]
            if not (math.isfinite(x) and math.isfinite(y)):
                continue
            t = times[q]
            best = np.inf
            for k in range(m_cells[i]):
                if t_in[i, k] - 1e-6 <= t <= t_out[i, k] + 1e-6:
                    c = cells[i, k]
                    out = -np.inf
                    for j in range(6):
                        d = (normals[j, 0] * (x - centroids[c, 0])
                             + normals[j, 1] * (y - centroids[c, 1]) - half)
                        if d > out:
                            out = d
                    if out < best:
                        best = out
            if math.isfinite(best) and best > worst[i]:
                worst[i] = best
    return worst


def contract_excess(lattice: HexLattice, flight: CellFlight, substeps: int = 4) -> np.ndarray:
    """Per aircraft, the largest distance (m) outside the hexagon of the cell it holds (0 when
    always inside), at ``substeps`` points per decision interval while it is present. The
    distance is the largest signed distance to the hexagon's six edge lines — exact across an
    edge, an over-estimate near a vertex."""
    traj = flight.trajectory
    times, xy = traj.dense(substeps)
    half_t = cell_time_s(lattice, traj.params) / 2
    n = traj.n_aircraft
    m = max(len(s.cells) for s in flight.schedules)
    cells = np.zeros((n, m), np.int64)
    t_in = np.full((n, m), np.inf)
    t_out = np.full((n, m), -np.inf)
    counts = np.zeros(n, np.int64)
    for i, s in enumerate(flight.schedules):
        k = len(s.cells)
        counts[i] = k
        cells[i, :k] = s.cells
        t = np.asarray(s.times)
        t_in[i, :k] = t - half_t
        t_out[i, :k] = t + half_t
        t_in[i, 0] = t[0]
    ang = np.radians(60.0 * np.arange(6))
    normals = np.stack([np.sin(ang), np.cos(ang)], axis=1)
    return _excess(xy, times, cells, t_in, t_out, counts, lattice.centroids, normals,
                   lattice.spacing / 2)


def measure_flight(flight: CellFlight, mp: MetricParams) -> ScenarioMetrics:
    """The metrics of :func:`aamverify.flight.metrics.measure`, with flight time counted from each
    aircraft's appearance (``collab_rec``'s intruder appears late); the flown distance already
    is (:func:`aamverify.flight.metrics.measure` counts it from the trajectory's start steps)."""
    m = measure(flight.trajectory, mp)
    traj = flight.trajectory
    # a timeout is an aircraft still flying at the timeout, not one a stuck play removed
    still = ~traj.arrived & (traj.end_step >= traj.params.n_steps)
    m = replace(m, timeout=bool(still.any()))
    dt = traj.params.decision_period_s
    # each aircraft's appearance as flown (a delayed one appears after its planned time)
    start = np.where([s.appears for s in flight.schedules], traj.start_step * dt, 0.0)
    if not start.any():
        return m
    return replace(m, flight_time_s=np.maximum(m.flight_time_s - start, 0.0))
