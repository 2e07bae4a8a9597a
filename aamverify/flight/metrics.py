"""Separation, excursion, timeout and efficiency metrics of one simulated scenario
(docs/sim.md, "Metrics").

Two separations are measured:

- **sampled** — pairwise distances at ``t = 0, Ts, 2Ts, …`` (Ts = 2 s), as the paper's simulator
  checks them ("sampled HMD");
- **exact** — the minimum over continuous time. Each aircraft's path is interpolated linearly
  between ``substeps`` points per decision interval (positions from the closed-form arcs), and
  the minimum distance between two piecewise-linear paths is found in closed form on every
  common piece. Where both aircraft fly straight this is exact. Where one turns, the linear
  interpolation of a C¹ path with curvature ``ω/v`` errs by at most ``h²·v·ω/8`` per aircraft
  (h the piece's duration), so the reported minimum is within ``h²·v·ω/4`` of the true one:
  0.079 m for the paper's aircraft with ``h = 0.25 s`` (4 substeps per 1 s decision).

A pair's distance counts only while both aircraft are present (an arrived aircraft has left).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit

from aamverify.flight.kinematics import Trajectory, _dense, fly

__all__ = [
    "AircraftCpa",
    "MetricParams",
    "ScenarioMetrics",
    "exact_error_bound_m",
    "measure",
    "sample_std",
]


@dataclass(frozen=True)
class MetricParams:
    """Thresholds and resolutions of the metrics, SI units."""

    sample_period_s: float = 2.0
    substeps: int = 4
    hmd_violation_m: float = 0.66 * 1852.0
    astm_m: float = 2000 * 0.3048
    nmac_m: float = 500 * 0.3048
    excursion_radius_m: float = 10_400.0
    centre: tuple[float, float] = (0.0, 0.0)


def metric_params(model, lattice) -> MetricParams:
    """The metric thresholds of a model file and its lattice."""
    d = model.daa
    c = lattice.centroid(0)
    return MetricParams(model.simulation.sample_period_s, 4, d.hmd_violation_m, d.astm_m,
                        d.nmac_m, lattice.excursion_radius, (c[0], c[1]))


def exact_error_bound_m(traj: Trajectory, substeps: int) -> float:
    """Bound on |exact minimum − true minimum| (m) for this flight model and resolution."""
    p = traj.params
    h = p.decision_period_s / substeps
    return h * h * p.speed_mps * p.turn_rate_rad_s / 4.0


@dataclass(frozen=True)
class AircraftCpa:
    """One aircraft's closest point of approach (exact minimum over its flight)."""

    distance_m: float  # inf when it never shared the airspace
    time_s: float
    own_xy: tuple[float, float]
    other_xy: tuple[float, float]
    other: int  # aircraft index, −1 when none


@dataclass(frozen=True)
class ScenarioMetrics:
    """Every metric of one scenario
(docs/sim.md, "Metrics")."""

    hmd_m: float  # exact minimum over all pairs and times (inf with one aircraft)
    hmd_time_s: float
    hmd_sampled_m: float  # minimum at the sample instants
    hmd_violation: bool  # hmd_m < hmd_violation_m
    hmd_violation_sampled: bool
    pairs_under_astm: int  # pairs whose exact minimum < 2,000 ft
    pairs_under_nmac: int  # pairs whose exact minimum < 500 ft
    pair_min_m: np.ndarray  # (n, n) exact minimum per pair (inf on the diagonal)
    cpa: tuple[AircraftCpa, ...]
    max_radius_m: float  # farthest any aircraft got from the centre (at the substep points)
    excursion: bool  # max_radius_m > excursion radius
    timeout: bool  # not all arrived by the timeout
    arrived: np.ndarray  # (n,) bool
    flight_time_s: np.ndarray  # (n,) to arrival or timeout
    flown_m: np.ndarray  # (n,) distance flown, plus the capture gap to the centroid on arrival
    straight_m: np.ndarray  # (n,) origin-to-destination centroid distance
    extra_m: np.ndarray  # (n,) flown_m − straight_m
    extra_mean_m: float
    extra_std_m: float  # sample standard deviation across aircraft (ddof = 1)
    exact_error_bound_m: float


def sample_std(values: np.ndarray) -> float:
    """Sample standard deviation (ddof = 1); 0 for fewer than two values."""
    return float(np.std(values, ddof=1)) if len(values) > 1 else 0.0


def measure(traj: Trajectory, mp: MetricParams) -> ScenarioMetrics:
    """All metrics of one trajectory."""
    p = traj.params
    (pair_min, pair_time, pair_own, pair_other, sampled, max_r) = _separations(
        traj.state, traj.turn, traj.turn_time, traj.end_step, traj.speed, traj.wind[0],
        traj.wind[1], p.turn_rate_rad_s, p.decision_period_s, mp.sample_period_s, mp.substeps,
        mp.centre[0], mp.centre[1])
    n = traj.n_aircraft
    cpas = []
    for i in range(n):
        j = int(np.argmin(pair_min[i])) if n > 1 else -1
        if j < 0 or not math.isfinite(pair_min[i, j]):
            cpas.append(AircraftCpa(math.inf, math.nan, (math.nan, math.nan),
                                    (math.nan, math.nan), -1))
            continue
        cpas.append(AircraftCpa(float(pair_min[i, j]), float(pair_time[i, j]),
                                (float(pair_own[i, j, 0]), float(pair_own[i, j, 1])),
                                (float(pair_other[i, j, 0]), float(pair_other[i, j, 1])), j))
    iu = np.triu_indices(n, 1)
    mins = pair_min[iu]
    hmd = float(mins.min()) if len(mins) else math.inf
    hmd_t = float(pair_time[iu][np.argmin(mins)]) if len(mins) else math.nan
    flown, straight = _distances(traj)
    extra = flown - straight
    return ScenarioMetrics(
        hmd_m=hmd, hmd_time_s=hmd_t, hmd_sampled_m=float(sampled),
        hmd_violation=hmd < mp.hmd_violation_m,
        hmd_violation_sampled=float(sampled) < mp.hmd_violation_m,
        pairs_under_astm=int((mins < mp.astm_m).sum()),
        pairs_under_nmac=int((mins < mp.nmac_m).sum()),
        pair_min_m=pair_min, cpa=tuple(cpas), max_radius_m=float(max_r),
        excursion=float(max_r) > mp.excursion_radius_m, timeout=traj.timed_out,
        arrived=traj.arrived.copy(), flight_time_s=traj.end_time_s.astype(float),
        flown_m=flown, straight_m=straight, extra_m=extra,
        extra_mean_m=float(extra.mean()), extra_std_m=sample_std(extra),
        exact_error_bound_m=exact_error_bound_m(traj, mp.substeps),
    )


def _distances(traj: Trajectory) -> tuple[np.ndarray, np.ndarray]:
    """Flown and straight distances per aircraft. An arrived aircraft is credited the gap from
    its capture point to the centroid, so an unimpeded straight flight has zero extra. Flown is
    airspeed × time present (from departure); in a wind it is the distance through the air."""
    p = traj.params
    flown = (traj.end_step - traj.start_step) * p.decision_period_s * traj.speed
    last = traj.state[traj.end_step, np.arange(traj.n_aircraft), :2]
    gap = np.hypot(*(last - traj.destinations).T)
    flown = flown + np.where(traj.arrived, gap, 0.0)
    straight = np.hypot(*(traj.destinations - traj.origins).T)
    return flown, straight


@njit(cache=True)
def _segment_min(ax, ay, bx, by, h):
    """Minimum of |a + (b − a)·s/h| over s ∈ [0, h]: (distance, s)."""
    ux, uy = bx - ax, by - ay
    uu = ux * ux + uy * uy
    s = 0.0
    if uu > 0.0:
        s = -(ax * ux + ay * uy) / uu
        s = min(1.0, max(0.0, s))
    px, py = ax + s * ux, ay + s * uy
    return math.sqrt(px * px + py * py), s * h


@njit(cache=True)
def _separations(state, turn, turn_time, end_step, speed, wx, wy, w, dt, ts, m, cx, cy):
    """Per pair the exact minimum (time, both positions); the sampled minimum; the max radius.
    Absent points (NaN: before a delayed departure) compare false and so never count."""
    n = state.shape[1]
    k_max = turn.shape[0]
    h = dt / m
    # exact positions at the substep points of every interval, NaN once absent
    pts = _dense(state, turn, turn_time, end_step, speed, wx, wy, w, dt, m)
    max_r = 0.0
    for i in range(n):
        for q in range(min(k_max, end_step[i]) * m + 1):
            r = math.hypot(pts[q, i, 0] - cx, pts[q, i, 1] - cy)
            if r > max_r:
                max_r = r
    pair_min = np.full((n, n), np.inf)
    pair_time = np.full((n, n), np.nan)
    pair_own = np.full((n, n, 2), np.nan)
    pair_other = np.full((n, n, 2), np.nan)
    sampled = np.inf
    for i in range(n):
        for j in range(i + 1, n):
            e = min(end_step[i], end_step[j], k_max)
            best, best_q, best_s = np.inf, 0, 0.0
            for q in range(e * m):
                ax = pts[q, i, 0] - pts[q, j, 0]
                ay = pts[q, i, 1] - pts[q, j, 1]
                bx = pts[q + 1, i, 0] - pts[q + 1, j, 0]
                by = pts[q + 1, i, 1] - pts[q + 1, j, 1]
                d, s = _segment_min(ax, ay, bx, by, h)
                if d < best:
                    best, best_q, best_s = d, q, s
            if e == 0:  # both present only at t = 0
                best = math.hypot(pts[0, i, 0] - pts[0, j, 0], pts[0, i, 1] - pts[0, j, 1])
            f = best_s / h
            for a, b in ((i, j), (j, i)):
                pair_min[a, b] = best
                pair_time[a, b] = best_q * h + best_s
                nxt = min(best_q + 1, e * m)
                pair_own[a, b, 0] = pts[best_q, a, 0] + f * (pts[nxt, a, 0] - pts[best_q, a, 0])
                pair_own[a, b, 1] = pts[best_q, a, 1] + f * (pts[nxt, a, 1] - pts[best_q, a, 1])
                pair_other[a, b, 0] = pts[best_q, b, 0] + f * (pts[nxt, b, 0] - pts[best_q, b, 0])
                pair_other[a, b, 1] = pts[best_q, b, 1] + f * (pts[nxt, b, 1] - pts[best_q, b, 1])
            # sampled: at t = 0, ts, 2ts, ... while both are present
            t_end = e * dt
            q = 0
            while q * ts <= t_end + 1e-9:
                t = q * ts
                k = min(int(math.floor(t / dt + 1e-9)), e)
                tau = t - k * dt
                if k >= k_max or tau <= 1e-12:
                    xi, yi = state[k, i, 0], state[k, i, 1]
                    xj, yj = state[k, j, 0], state[k, j, 1]
                else:
                    xi, yi, _ = fly(state[k, i, 0], state[k, i, 1], state[k, i, 2],
                                    turn[k, i], turn_time[k, i], speed[i], w, wx, wy, tau)
                    xj, yj, _ = fly(state[k, j, 0], state[k, j, 1], state[k, j, 2],
                                    turn[k, j], turn_time[k, j], speed[j], w, wx, wy, tau)
                d = math.hypot(xi - xj, yi - yj)
                if d < sampled:
                    sampled = d
                q += 1
    return pair_min, pair_time, pair_own, pair_other, sampled, max_r
