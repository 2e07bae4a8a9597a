"""The continuous simulator: turn-rate-limited aircraft at constant speed, flown in closed form.

Every aircraft flies at constant ground speed ``v`` with a turn-rate limit ``ω``. Once per
decision period ``Δt`` (1 s in the paper) each active aircraft chooses a *command* — a turn
direction ``s`` (+1 clockwise, −1 counter-clockwise, 0 straight) and a target track — and flies
it for the whole interval as an exact arc at rate ``ω`` until the target track is reached, then
straight on. The state at the end of the interval is computed in closed form (no integration
step), so a trajectory is fully described by the states at the decision instants plus each
interval's ``(s, turn time)``; :func:`position_in_interval` re-creates any point in between, and
:mod:`aamverify.flight.metrics` measures separations from exactly that description.

Guidance (what the command is):

- ``Guidance.DIRECT`` — "no DAA": every aircraft turns toward its destination and ignores the
  traffic. It exists to test the flight model and the arrival rule; it is never a DAA result.
- ``Guidance.DAA`` — the paper's Fig. 4 logic over the DAIDALUS-compatible kernels of
  :mod:`aamverify.daa.kernels` (see ``docs/sim.md``).

Arrival rule: an aircraft whose distance to its destination centroid is at most the *capture
radius* at a decision instant has arrived; it leaves the airspace at that instant and is no longer
traffic. The capture radius defaults to ``v·Δt`` (44.4 m), the distance flown in one decision
period: an aircraft flying straight at its destination has successive decision positions
``v·Δt`` apart along the line to it, so one of them always falls inside — it can never step over
its destination — and arrival is late by less than one period.

Everything is deterministic: no randomness, aircraft handled in id order, all aircraft deciding
from the same snapshot of the states at the decision instant.

Perturbations (:class:`Perturbation`, the falsifier's inputs; all zero = the paper's scenario,
flown exactly as without them): per-aircraft departure delay, airspeed error and initial heading
error, a constant wind, and Gaussian position and velocity noise on the states the DAA sees
(drawn from an explicit seed, so a run replays bit for bit). The decision period is
``FlightParams.decision_period_s``. Before its departure an aircraft is absent: its state is NaN
(like the absent points of :meth:`Trajectory.dense`), it is nobody's traffic and counts in no
separation.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import IntEnum

import numpy as np
from numba import njit

from aamverify.model import Model

__all__ = [
    "FlightParams",
    "Guidance",
    "Perturbation",
    "Trajectory",
    "arc_end",
    "flight_params",
    "fly_commands",
    "position_in_interval",
]

TWO_PI = 2.0 * math.pi


class Guidance(IntEnum):
    """What chooses each aircraft's command once per decision period."""

    DIRECT = 0  # "no DAA": straight for the destination, blind to traffic (flight-model tests)
    DAA = 1  # the paper's Fig. 4 logic over the DAA kernels


@dataclass(frozen=True)
class FlightParams:
    """The flight model's constants in SI units."""

    speed_mps: float
    turn_rate_rad_s: float
    decision_period_s: float
    timeout_s: float
    capture_radius_m: float

    @property
    def turn_radius_m(self) -> float:
        return self.speed_mps / self.turn_rate_rad_s

    @property
    def n_steps(self) -> int:
        """Decision intervals until the timeout (1000 for the paper)."""
        return int(math.ceil(self.timeout_s / self.decision_period_s - 1e-9))

    def as_array(self) -> np.ndarray:
        return np.array([self.speed_mps, self.turn_rate_rad_s, self.decision_period_s,
                         self.timeout_s, self.capture_radius_m], dtype=np.float64)


def flight_params(model: Model, capture_radius_m: float | None = None) -> FlightParams:
    """The flight constants of a model file; the capture radius defaults to ``v·Δt``."""
    v = model.aircraft.ground_speed_mps
    dt = model.simulation.decision_period_s
    return FlightParams(v, model.aircraft.turn_rate_rad_s, dt, model.simulation.timeout_s,
                        v * dt if capture_radius_m is None else capture_radius_m)


@dataclass(frozen=True)
class Trajectory:
    """A simulated scenario: the states at decision instants and each interval's command.

    ``state[k, i] = (x, y, track)`` at time ``k·Δt`` (m, m, rad clockwise from North);
    ``turn[k, i]`` in {−1, 0, +1} and ``turn_time[k, i]`` (s) describe interval ``k`` (an arc of
    that duration at the rate limit, then straight); aircraft ``i`` is present on
    ``[0, end_step[i]·Δt]`` (from its departure when delayed: NaN states before), and
    ``arrived[i]`` says whether it ended by arriving (else by timeout). ``alert[k, i]`` is the
    highest displayed DAA alert level it saw at instant ``k`` (0 without DAA). ``speed`` is each
    aircraft's airspeed (default: the nominal one) and ``wind`` the constant wind (m/s, East and
    North) that carries it: the ground velocity is ``speed·(sin ψ, cos ψ) + wind``. Arrays are
    read-only.
    """

    params: FlightParams
    origins: np.ndarray  # (n, 2) m
    destinations: np.ndarray  # (n, 2) m
    state: np.ndarray  # (K+1, n, 3)
    turn: np.ndarray  # (K, n) int8
    turn_time: np.ndarray  # (K, n) s
    end_step: np.ndarray  # (n,) int64
    arrived: np.ndarray  # (n,) bool
    alert: np.ndarray  # (K+1, n) int8
    speed: np.ndarray | None = None  # (n,) m/s airspeed; None: the nominal speed for all
    wind: tuple[float, float] = (0.0, 0.0)  # m/s East, North

    def __post_init__(self) -> None:
        if self.speed is None:
            object.__setattr__(self, "speed", np.full(self.origins.shape[0],
                                                      self.params.speed_mps))
        for name in ("origins", "destinations", "state", "turn", "turn_time", "end_step",
                     "arrived", "alert", "speed"):
            getattr(self, name).setflags(write=False)

    @property
    def n_aircraft(self) -> int:
        return self.origins.shape[0]

    @property
    def end_time_s(self) -> np.ndarray:
        """Each aircraft's time of arrival (or of the timeout)."""
        return self.end_step * self.params.decision_period_s

    @property
    def start_step(self) -> np.ndarray:
        """Each aircraft's departure instant (index; 0 unless delayed)."""
        return np.argmax(~np.isnan(self.state[:, :, 0]), axis=0).astype(np.int64)

    @property
    def timed_out(self) -> bool:
        return not bool(self.arrived.all())

    def dense(self, substeps: int = 8) -> tuple[np.ndarray, np.ndarray]:
        """``(times, xy)``: positions at ``substeps`` points per interval, NaN when absent."""
        p = self.params
        k_max = self.turn.shape[0]
        times = np.arange(k_max * substeps + 1) * (p.decision_period_s / substeps)
        xy = _dense(self.state, self.turn, self.turn_time, self.end_step, self.speed,
                    self.wind[0], self.wind[1], p.turn_rate_rad_s, p.decision_period_s,
                    substeps)
        return times, xy


@dataclass(frozen=True)
class Perturbation:
    """Departures from the paper's scenario, SI units; an empty tuple means zero for every
    aircraft, and the all-zero perturbation flies exactly the unperturbed scenario.

    Per aircraft: ``delay_s`` (departure delay, rounded up to a decision instant; absent
    before), ``speed_error_mps`` (airspeed − nominal), ``heading_error_rad`` (added to the
    initial track, clockwise), ``position_noise_m`` and ``velocity_noise_mps`` (standard
    deviations per axis of the Gaussian errors on the state the DAA sees, ownship and traffic
    alike, drawn anew at every decision instant from ``noise_seed``). ``wind_mps``: a constant
    wind (East, North) added to every aircraft's ground velocity.
    """

    delay_s: tuple[float, ...] = ()
    speed_error_mps: tuple[float, ...] = ()
    heading_error_rad: tuple[float, ...] = ()
    position_noise_m: tuple[float, ...] = ()
    velocity_noise_mps: tuple[float, ...] = ()
    wind_mps: tuple[float, float] = (0.0, 0.0)
    noise_seed: int = 0

    def _column(self, name: str, n: int) -> np.ndarray:
        v = getattr(self, name)
        if len(v) == 0:
            return np.zeros(n)
        if len(v) != n:
            raise ValueError(f"Perturbation.{name} has {len(v)} values for {n} aircraft")
        return np.asarray(v, dtype=np.float64)

    def kernel_arrays(self, n: int, params: FlightParams
                      ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(pert, wind, noise)`` for the kernel: ``pert`` rows ``[delay, speed error,
        heading error]``; ``noise`` ``(K, n, 4)`` errors ``[x, y, vx, vy]`` per instant, or
        ``(0, n, 4)`` without noise."""
        pert = np.stack([self._column(c, n) for c in
                         ("delay_s", "speed_error_mps", "heading_error_rad")], axis=1)
        if (pert[:, 0] < 0).any() or (pert[:, 0] >= params.timeout_s).any():
            raise ValueError("Perturbation.delay_s must be in [0, timeout)")
        if (params.speed_mps + pert[:, 1] <= 0).any():
            raise ValueError("Perturbation.speed_error_mps leaves a speed <= 0")
        sp = self._column("position_noise_m", n)
        sv = self._column("velocity_noise_mps", n)
        k_max = params.n_steps
        if (sp == 0).all() and (sv == 0).all():
            noise = np.zeros((0, n, 4))
        else:
            z = np.random.default_rng(self.noise_seed).standard_normal((k_max, n, 4))
            noise = z * np.stack([sp, sp, sv, sv], axis=1)[None, :, :]
        return pert, np.asarray(self.wind_mps, dtype=np.float64).reshape(2), noise


# --------------------------------------------------------------------------------------------
# Closed-form kinematics.


@njit(cache=True)
def arc_end(x: float, y: float, psi: float, s: int, v: float, w: float,
            t: float) -> tuple[float, float, float]:
    """State after flying ``t`` seconds from ``(x, y, psi)``: an arc at rate ``s·w`` (s = ±1),
    or straight when ``s == 0``. Exact (closed form)."""
    if s == 0 or t <= 0.0:
        return x + v * t * math.sin(psi), y + v * t * math.cos(psi), psi
    psi1 = psi + s * w * t
    r = v / (s * w)
    return (x + r * (math.cos(psi) - math.cos(psi1)), y + r * (math.sin(psi1) - math.sin(psi)),
            _wrap_2pi(psi1))


@njit(cache=True)
def position_in_interval(x: float, y: float, psi: float, s: int, t_turn: float, v: float,
                         w: float, tau: float) -> tuple[float, float, float]:
    """State ``tau`` seconds into an interval that starts at ``(x, y, psi)`` with command
    ``(s, t_turn)``: the arc for ``min(tau, t_turn)``, then straight."""
    ta = min(tau, t_turn) if s != 0 else 0.0
    x1, y1, p1 = arc_end(x, y, psi, s, v, w, ta)
    if tau > ta:
        x1, y1, p1 = arc_end(x1, y1, p1, 0, v, w, tau - ta)
    return x1, y1, p1


@njit(cache=True)
def fly(x: float, y: float, psi: float, s: int, t_turn: float, v: float, w: float, wx: float,
        wy: float, tau: float) -> tuple[float, float, float]:
    """:func:`position_in_interval` at airspeed ``v``, carried by the wind ``(wx, wy)`` (m/s);
    without wind exactly :func:`position_in_interval`."""
    x1, y1, p1 = position_in_interval(x, y, psi, s, t_turn, v, w, tau)
    if wx != 0.0 or wy != 0.0:
        x1 += wx * tau
        y1 += wy * tau
    return x1, y1, p1


@njit(cache=True)
def _wrap_2pi(a: float) -> float:
    a = a % TWO_PI
    return a if a >= 0.0 else a + TWO_PI


@njit(cache=True)
def _wrap_pi(a: float) -> float:
    """Angle in (−π, π]."""
    a = _wrap_2pi(a)
    return a - TWO_PI if a > math.pi else a


@njit(cache=True)
def _turn_toward(psi: float, target: float, s: int, w: float, dt: float) -> tuple[int, float]:
    """Command turning in direction ``s`` from ``psi`` to ``target`` (stopping there). A target
    within 1e-9 rad of the current track on either side (rounding) is already reached."""
    if s == 0:
        return 0, 0.0
    delta = _wrap_2pi(s * (target - psi))
    if delta <= 1e-9 or delta >= TWO_PI - 1e-9:
        return 0, 0.0
    return s, min(dt, delta / w)


@njit(cache=True)
def resolution_command(psi: float, right: float, left: float, w: float,
                       dt: float) -> tuple[int, float]:
    """The paper's Fig. 4 command at an alert of level >= 2: clockwise toward the right-hand
    resolution if it is finite, else counter-clockwise toward the left-hand one, else hold the
    track."""
    if math.isfinite(right):
        return _turn_toward(psi, right, 1, w, dt)
    if math.isfinite(left):
        return _turn_toward(psi, left, -1, w, dt)
    return 0, 0.0


@njit(cache=True)
def _resume_command(x: float, y: float, psi: float, dx: float, dy: float, v: float, w: float,
                    dt: float) -> tuple[int, float]:
    """Turn the shortest way toward the destination at the rate limit, then straight.

    When the destination lies inside the turn circle on that side the aircraft could never
    point at it by turning; it then flies straight until the destination leaves the circle
    (a fishhook), which always happens since straight flight moves the circle away.
    """
    ex, ey = dx - x, dy - y
    bearing = math.atan2(ex, ey)
    delta = _wrap_pi(bearing - psi)
    if abs(delta) <= 1e-12:
        return 0, 0.0
    s = 1 if delta > 0.0 else -1
    r = v / w
    cx = x + s * r * math.cos(psi)  # centre of the turn circle on side s
    cy = y - s * r * math.sin(psi)
    if (dx - cx) ** 2 + (dy - cy) ** 2 < r * r:
        return 0, 0.0
    return s, min(dt, abs(delta) / w)


# --------------------------------------------------------------------------------------------
# The simulation loop.


@njit(cache=True)
def _start(origins: np.ndarray, dests: np.ndarray, fp: np.ndarray):
    """The arrays of a trajectory to the timeout, every aircraft at its origin centroid
    heading for its destination: ``(k_max, state, turn, turn_time, alert, end_step,
    arrived)``. Shared by both simulation loops."""
    dt, timeout = fp[2], fp[3]
    n = origins.shape[0]
    k_max = int(math.ceil(timeout / dt - 1e-9))
    state = np.zeros((k_max + 1, n, 3))
    turn = np.zeros((k_max, n), dtype=np.int8)
    turn_time = np.zeros((k_max, n))
    alert = np.zeros((k_max + 1, n), dtype=np.int8)
    end_step = np.full(n, k_max, dtype=np.int64)
    arrived = np.zeros(n, dtype=np.bool_)
    for i in range(n):
        state[0, i, 0] = origins[i, 0]
        state[0, i, 1] = origins[i, 1]
        state[0, i, 2] = _wrap_2pi(math.atan2(dests[i, 0] - origins[i, 0],
                                              dests[i, 1] - origins[i, 1]))
    return k_max, state, turn, turn_time, alert, end_step, arrived


@njit(cache=True)
def _perturb_start(state: np.ndarray, pert: np.ndarray, dt: float,
                   arrived: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Apply the initial heading errors; make each delayed aircraft absent (NaN state, flagged
    inactive in ``arrived`` so that it is nobody's traffic) until its departure instant.
    Returns ``(start_step, initial states)``."""
    n = state.shape[1]
    start = np.zeros(n, dtype=np.int64)
    for i in range(n):
        if pert[i, 2] != 0.0:
            state[0, i, 2] = _wrap_2pi(state[0, i, 2] + pert[i, 2])
    first = state[0].copy()
    for i in range(n):
        if pert[i, 0] > 0.0:
            start[i] = int(math.ceil(pert[i, 0] / dt - 1e-9))
        if start[i] > 0:
            state[0, i, :] = np.nan
            arrived[i] = True
    return start, first


@njit(cache=True)
def _departures(state: np.ndarray, k: int, start: np.ndarray, first: np.ndarray,
                arrived: np.ndarray) -> None:
    """Aircraft whose departure instant is ``k > 0`` appear at their initial state."""
    for i in range(start.shape[0]):
        if k > 0 and start[i] == k:
            state[k, i, :] = first[i]
            arrived[i] = False


@njit(cache=True)
def _simulate_direct(origins: np.ndarray, dests: np.ndarray, fp: np.ndarray):
    """The loop with ``Guidance.DIRECT`` commands (no DAA)."""
    v, w, dt, capture = fp[0], fp[1], fp[2], fp[4]
    k_max, state, turn, turn_time, alert, end_step, arrived = _start(origins, dests, fp)
    n = origins.shape[0]
    k_end = k_max
    for k in range(k_max):
        for i in range(n):
            x, y, psi = state[k, i, 0], state[k, i, 1], state[k, i, 2]
            if arrived[i]:
                state[k + 1, i, 0], state[k + 1, i, 1], state[k + 1, i, 2] = x, y, psi
                continue
            s, tt = _resume_command(x, y, psi, dests[i, 0], dests[i, 1], v, w, dt)
            turn[k, i] = s
            turn_time[k, i] = tt
            x1, y1, p1 = position_in_interval(x, y, psi, s, tt, v, w, dt)
            state[k + 1, i, 0], state[k + 1, i, 1], state[k + 1, i, 2] = x1, y1, p1
        done = _arrivals(state, k + 1, dests, capture, arrived, end_step)
        if done:
            k_end = k + 1
            break
    return (state[: k_end + 1].copy(), turn[:k_end].copy(), turn_time[:k_end].copy(), end_step,
            arrived, alert[: k_end + 1].copy())


@njit(cache=True, inline="always")
def _traffic_of(rows: np.ndarray, arrived: np.ndarray, i: int) -> tuple[np.ndarray, np.ndarray]:
    """The other unarrived aircraft's DAA rows, in id order, and their ids: aircraft ``i``'s
    traffic at this instant."""
    n = rows.shape[0]
    m = 0
    for j in range(n):
        if j != i and not arrived[j]:
            m += 1
    traffic = np.empty((m, 4))
    ids = np.empty(m, dtype=np.int64)
    q = 0
    for j in range(n):
        if j != i and not arrived[j]:
            traffic[q] = rows[j]
            ids[q] = j
            q += 1
    return traffic, ids


@njit(cache=True)
def _arrivals(state: np.ndarray, k: int, dests: np.ndarray, capture: float,
              arrived: np.ndarray, end_step: np.ndarray) -> bool:
    """Mark the aircraft within the capture radius at instant ``k``; True when all are done."""
    all_done = True
    for i in range(dests.shape[0]):
        if not arrived[i]:
            ex = state[k, i, 0] - dests[i, 0]
            ey = state[k, i, 1] - dests[i, 1]
            if ex * ex + ey * ey <= capture * capture:
                arrived[i] = True
                end_step[i] = k
            else:
                all_done = False
    return all_done


@njit(cache=True)
def _dense(state, turn, turn_time, end_step, speed, wx, wy, w, dt, m):
    """Positions at ``m`` points per interval (airspeeds ``speed``, wind ``(wx, wy)``); NaN
    where absent (before departure: NaN states fly to NaN)."""
    k_max = turn.shape[0]
    n = state.shape[1]
    out = np.full((k_max * m + 1, n, 2), np.nan)
    for i in range(n):
        for k in range(min(k_max, end_step[i])):
            for j in range(m):
                x, y, _ = fly(state[k, i, 0], state[k, i, 1], state[k, i, 2], turn[k, i],
                              turn_time[k, i], speed[i], w, wx, wy, j * dt / m)
                out[k * m + j, i, 0] = x
                out[k * m + j, i, 1] = y
        e = min(k_max, end_step[i])
        out[e * m, i, 0] = state[e, i, 0]
        out[e * m, i, 1] = state[e, i, 1]
    return out


def fly_commands(origins: np.ndarray, tracks: np.ndarray, turn: np.ndarray,
                 turn_time: np.ndarray, params: FlightParams,
                 destinations: np.ndarray | None = None) -> Trajectory:
    """A trajectory flown from given commands (``turn``, ``turn_time``: ``(K, n)``), every
    aircraft present throughout and not arrived: for hand-built cases and replays."""
    o = np.ascontiguousarray(origins, dtype=np.float64)
    n, k_max = o.shape[0], turn.shape[0]
    state = np.zeros((k_max + 1, n, 3))
    state[0, :, :2] = o
    state[0, :, 2] = tracks
    v, w, dt = params.speed_mps, params.turn_rate_rad_s, params.decision_period_s
    for k in range(k_max):
        for i in range(n):
            x, y, psi = state[k, i]
            state[k + 1, i] = position_in_interval(x, y, psi, int(turn[k, i]),
                                                   float(turn_time[k, i]), v, w, dt)
    d = o.copy() if destinations is None else np.ascontiguousarray(destinations, float)
    return Trajectory(params, o, d, state, np.asarray(turn, np.int8).copy(),
                      np.asarray(turn_time, float).copy(), np.full(n, k_max, np.int64),
                      np.zeros(n, bool), np.zeros((k_max + 1, n), np.int8))
