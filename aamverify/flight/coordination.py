"""Coordination on top of DAA as the flight loops fly it (docs/coordination.md): the rules'
kernel helpers, the coordination log a flight writes, and its mapping onto the abstraction.

The rules read only what an aircraft can know: its own state, the broadcast states its DAA
already sees, its DAA's alert levels and bands, and the departure and arrival messages (each
aircraft's destination and priority key). The loops call these helpers only when the model
file's ``[coordination]`` table enables a rule; without it they fly the paper's Fig. 4 loop
unchanged, bit for bit.

- **Order** (C1): one strict order by the priority key, fixed at departure
  (:func:`priority_keys`); the seeded fault ``reorder = "on-conflict"`` swaps a yielding aircraft
  with the aircraft it yields to.
- **Sequencing** (C3): an aircraft reaching the orbit radius of its destination is *cleared*
  when nothing of higher priority bound there is unarrived (nor already cleared there), else it
  *holds*: its resume target becomes a clockwise orbit about the centroid; only a cleared
  aircraft arrives.
- **Priority resolutions** (C4): an alerted aircraft that outranks every aircraft alerting it
  keeps its resume path when that track is outside its DAIDALUS conflict bands (MID, NEAR);
  else it flies the paper's resolution, a *forced manoeuvre* when it is the leader.
- **Yield** (``resolutions = "yield"``, variant (d)): each aircraft's DAA runs on the traffic
  that outranks it and any other within DTHR (:func:`traffic_for`), the priority command
  rule on top.
- **Saturated** (``saturated = "free-band"``): an alerted aircraft to which DAIDALUS offers
  no resolution either way turns toward the nearest range of its bands that is not a conflict
  band (:func:`alert_command`) instead of holding its track.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit
from numpy.lib.stride_tricks import sliding_window_view

from aamverify.coordination.abstraction import Abstraction
from aamverify.coordination.mapping import Event, Mapped, map_events
from aamverify.coordination.vocabulary import EVENTS
from aamverify.daa.bands import MID, NEAR, TWO_PI
from aamverify.flight.kinematics import (
    FlightParams,
    Trajectory,
    _resume_command,
    _traffic_of,
    _turn_toward,
    _wrap_2pi,
    _wrap_pi,
    resolution_command,
)
from aamverify.model import Coordination

__all__ = [
    "C_ADMIT_FAULT",
    "C_ORBIT_C",
    "C_ORBIT_R",
    "C_REORDER_FAULT",
    "C_RES",
    "C_SEQ",
    "C_FREE",
    "C_YIELD",
    "C_ZONE",
    "EVENT_CODES",
    "NC",
    "FlightMap",
    "alert_command",
    "coord_array",
    "decode_events",
    "disabled",
    "map_flight",
    "must_hold",
    "orbit_command",
    "priority_command",
    "priority_keys",
    "traffic_for",
]

(C_SEQ, C_RES, C_REORDER_FAULT, C_ADMIT_FAULT, C_ORBIT_R, C_ORBIT_C, C_YIELD, C_FREE,
 C_ZONE, C_ALONG, C_SIDE, C_HOME) = range(12)
NC = 12
#: The log's event codes (index = code), the vocabulary's names.
#: ``resumed`` (the leader back on its resume track after a forced manoeuvre) is the flight's
#: own: the abstraction has no such event, the distance check reads it.
EVENT_CODES = ("depart", "hold", "clear", "arrive", "forced", "reorder", "resumed")
E_DEPART, E_HOLD, E_CLEAR, E_ARRIVE, E_FORCED, E_REORDER, E_RESUMED = range(7)
#: The orbit flies this fraction of a cell spacing outside the hold boundary, so that an
#: orbiting aircraft is never inside the boundary the abstraction's C5 keeps it out of.
ORBIT_MARGIN = 0.3
#: Length scale of the spiral onto the orbit (fraction of a cell spacing): 45 degrees inward at
#: this distance outside the orbit.
SPIRAL = 0.25
#: The bands that force an aircraft that outranks its intruders off its resume track: MID
#: (corrective) or NEAR (warning), i.e. every conflict band — where DAIDALUS's bands allow it,
#: literally. (NEAR alone, holding the path through corrective bands, measured on 300
#: scenarios of ``daa_u1.00nmi``: fewer forced manoeuvres but more extra distance, more
#: excursions and a lower HMD.)
FORCING = MID


def disabled() -> np.ndarray:
    """The coordination parameters of the paper's DAA (no rule)."""
    return np.zeros(NC)


def coord_array(c: Coordination, spacing_m: float) -> np.ndarray:
    """The kernel's coordination parameters (indices ``C_*``) of a ``[coordination]`` table."""
    out = disabled()
    out[C_SEQ] = float(c.sequencing == "priority")
    out[C_RES] = float(c.resolutions in ("priority", "yield"))
    out[C_YIELD] = float(c.resolutions == "yield")
    out[C_FREE] = float(c.saturated == "free-band")
    out[C_ZONE] = c.last_resort_dthr
    out[C_ALONG] = math.cos(math.radians(c.last_resort_alongside_deg))
    out[C_SIDE] = float(c.resolution_side == "toward-destination")
    out[C_HOME] = float(c.free_track == "toward-destination")
    out[C_REORDER_FAULT] = float(c.reorder == "on-conflict")
    out[C_ADMIT_FAULT] = float(c.admission == "on-reaching")
    out[C_ORBIT_R] = (c.hold_radius_cells + ORBIT_MARGIN) * spacing_m
    out[C_ORBIT_C] = SPIRAL * spacing_m
    return out


def priority_keys(c: Coordination, origins: np.ndarray, dests: np.ndarray, delays: np.ndarray,
                  speeds: np.ndarray, dt: float, scenario: int,
                  plan_eta: np.ndarray | None = None) -> np.ndarray:
    """Each aircraft's rank (0 highest, distinct) in the one order fixed at departure:
    ``eta-at-departure`` orders by departure instant plus straight-line time to the
    destination (or, where ``plan_eta`` is not NaN, that value: a recovery set's regular
    departs with its strategic plan, which says when it arrives, and its intruder, which has
    none, is given inf, after them), ``id`` by id, ``random-at-departure`` by a permutation
    drawn once from ``(seed, scenario)``; ties by id."""
    n = origins.shape[0]
    if c.priority == "id":
        key = np.arange(n, dtype=np.float64)
    elif c.priority == "random-at-departure":
        key = np.random.default_rng([c.seed, scenario]).permutation(n).astype(np.float64)
    else:
        start = np.ceil(delays / dt - 1e-9) * dt
        key = start + np.hypot(*(dests - origins).T) / speeds
        if plan_eta is not None:
            key = np.where(np.isnan(plan_eta), key, plan_eta)
    order = np.lexsort((np.arange(n), key))
    rank = np.empty(n, dtype=np.int64)
    rank[order] = np.arange(n)
    return rank


# --- kernel helpers ----------------------------------------------------------------------------


@njit(cache=True)
def log_event(events: np.ndarray, count: np.ndarray, t: float, i: int, code: int,
              arg: float) -> None:
    """Append ``(t, aircraft, code, arg)`` to the log (``count[1]`` counts what did not fit)."""
    j = count[0]
    if j < events.shape[0]:
        events[j, 0], events[j, 1], events[j, 2], events[j, 3] = t, i, code, arg
        count[0] = j + 1
    else:
        count[1] += 1


@njit(cache=True)
def waiting(i: int, rank: np.ndarray, dests: np.ndarray, present: np.ndarray,
            cleared: np.ndarray, admit_fault: bool) -> bool:
    """Whether aircraft ``i`` must hold (C3): a present unarrived aircraft bound for its
    destination outranks it or is cleared there. Never, under the ``on-reaching`` fault."""
    if admit_fault:
        return False
    for j in range(rank.shape[0]):
        if (j != i and present[j] and dests[j, 0] == dests[i, 0] and dests[j, 1] == dests[i, 1]
                and (rank[j] < rank[i] or cleared[j])):
            return True
    return False


@njit(cache=True)
def orbit_command(x: float, y: float, psi: float, cx: float, cy: float, r: float, c: float,
                  w: float, dt: float) -> tuple[int, float, float]:
    """Turn toward the track of a clockwise spiral onto the circle of radius ``r`` about
    ``(cx, cy)``: the tangent plus ``atan((d - r) / c)`` inward. ``(s, turn time, track)``."""
    d = math.hypot(x - cx, y - cy)
    theta = math.atan2(x - cx, y - cy)  # bearing of the aircraft from the centre
    target = _wrap_2pi(theta + 0.5 * math.pi + math.atan((d - r) / c))
    delta = _wrap_pi(target - psi)
    if abs(delta) <= 1e-12:
        return 0, 0.0, target
    return (1 if delta > 0.0 else -1), min(dt, abs(delta) / w), target


@njit(cache=True)
def track_in_conflict(lo: np.ndarray, hi: np.ndarray, region: np.ndarray,
                      track: float) -> bool:
    """Whether ``track`` lies in a band of region :data:`FORCING` or worse (up to NEAR) of the
    bands ``(lo, hi, region)``."""
    t = _wrap_2pi(track)
    for j in range(lo.shape[0]):  # noqa: SIM110 (numba compiles no generator expression)
        if lo[j] <= t <= hi[j] and FORCING <= region[j] <= NEAR:
            return True
    return False


@njit(cache=True)
def _free(r: int) -> bool:
    """A range of the bands that is not a conflict band (NONE, FAR, RECOVERY)."""
    return r >= 0 and not MID <= r <= NEAR


@njit(cache=True)
def alert_command(psi: float, right: float, left: float, lo: np.ndarray, hi: np.ndarray,
                  rg: np.ndarray, coord: np.ndarray, w: float, dt: float,
                  bearing: float) -> tuple[int, float]:
    """The command at an alert of level >= 2: the paper's (:func:`resolution_command`: the
    right-hand resolution when there is one), or, under ``resolution_side =
    "toward-destination"`` with both resolutions finite, the one nearer ``bearing`` (the
    track to the ownship's destination; right on a tie); and under ``saturated =
    "free-band"`` when DAIDALUS gives no resolution either way (both infinite: its search
    stops half a turn away, and at a track a hair left of North it stops at once), a turn
    toward the nearest edge of a range of the bands ``(lo, hi, rg)`` that is not a conflict
    band (MID, NEAR), clockwise on a tie; none: hold the track."""
    if (coord[C_SIDE] > 0.0 and math.isfinite(right) and math.isfinite(left)
            and abs(_wrap_pi(left - bearing)) < abs(_wrap_pi(right - bearing))):
        return _turn_toward(psi, left, -1, w, dt)
    if coord[C_HOME] > 0.0 and math.isnan(right) and math.isnan(left):
        return free_home_command(psi, bearing, lo, hi, rg, w, dt)
    if (coord[C_FREE] <= 0.0 or math.isfinite(right) or math.isfinite(left)
            or math.isnan(right) or math.isnan(left)):
        return resolution_command(psi, right, left, w, dt)
    best, target, side = math.inf, 0.0, 0
    for j in range(lo.shape[0]):
        if not _free(rg[j]):
            continue
        cw = _wrap_2pi(lo[j] - psi)
        if cw < best or (cw == best and side < 0):
            best, target, side = cw, lo[j], 1
        ccw = _wrap_2pi(psi - hi[j])
        if ccw < best:
            best, target, side = ccw, hi[j], -1
    if side == 0:
        return 0, 0.0
    return _turn_toward(psi, target, side, w, dt)


@njit(cache=True)
def free_home_command(psi: float, bearing: float, lo: np.ndarray, hi: np.ndarray,
                      rg: np.ndarray, w: float, dt: float) -> tuple[int, float]:
    """Variant (i): alerted on a track that needs no resolution (DAIDALUS's NaN, where the
    paper holds the track), turn toward ``bearing`` (the destination) without leaving the
    non-conflict range of the bands ``(lo, hi, rg)`` the track is in: the way round inside it
    to the bearing when it lies in that range, else to the range's edge nearer it. The range
    is merged across North; a track in no free range holds."""
    n = lo.shape[0]
    t = _wrap_2pi(psi)
    j = -1
    for q in range(n):
        if lo[q] <= t < hi[q]:
            j = q
    if j < 0 or not _free(rg[j]):
        return 0, 0.0
    start, span = lo[j], hi[j] - lo[j]
    q = j
    for _ in range(n - 1):  # extend clockwise across range boundaries (and North)
        q = (q + 1) % n
        if not _free(rg[q]) or q == j:
            break
        span += hi[q] - lo[q]
    q = j
    for _ in range(n - 1):  # and counter-clockwise
        q = (q - 1) % n
        if not _free(rg[q]) or span >= TWO_PI - 1e-12:
            break
        start -= hi[q] - lo[q]
        span += hi[q] - lo[q]
    if span >= TWO_PI - 1e-12:  # free all round: the shortest way
        d = _wrap_pi(bearing - psi)
        return _turn_toward(psi, bearing, 1 if d > 0.0 else -1, w, dt)
    at, to = _wrap_2pi(t - start), _wrap_2pi(bearing - start)
    if to <= span:
        return _turn_toward(psi, bearing, 1 if to > at else -1, w, dt)
    if _wrap_2pi(bearing - (start + span)) <= _wrap_2pi(start - bearing):
        return _turn_toward(psi, start + span, 1, w, dt)
    return _turn_toward(psi, start, -1, w, dt)


@njit(cache=True)
def traffic_for(rows: np.ndarray, arrived: np.ndarray, i: int, rank: np.ndarray,
                coord: np.ndarray, zone: float) -> tuple[np.ndarray, np.ndarray]:
    """Aircraft ``i``'s traffic (DAA rows in id order, and their ids): every other unarrived
    aircraft, or under the yield rule only those that outrank it and any other closer than
    ``zone`` (m, DTHR) times ``last_resort_dthr`` (the last resort, where the lower-priority
    one has failed to keep clear); with ``last_resort_alongside_deg``, that nearer radius only
    for one whose track is within that angle of ``i``'s, DTHR for the rest."""
    traffic, ids = _traffic_of(rows, arrived, i)
    if coord[C_YIELD] <= 0.0:
        return traffic, ids
    near = zone * coord[C_ZONE]
    keep = np.empty(ids.shape[0], dtype=np.int64)
    m = 0
    for q in range(ids.shape[0]):
        j = ids[q]
        r = zone
        if near < zone:  # the nearer last resort: for every aircraft, or one flying alongside
            dot = rows[i, 2] * rows[j, 2] + rows[i, 3] * rows[j, 3]
            norm = math.hypot(rows[i, 2], rows[i, 3]) * math.hypot(rows[j, 2], rows[j, 3])
            if coord[C_ALONG] <= -1.0 or dot >= coord[C_ALONG] * norm:
                r = near
        if (rank[j] < rank[i]
                or math.hypot(rows[j, 0] - rows[i, 0], rows[j, 1] - rows[i, 1]) < r):
            keep[m] = q
            m += 1
    return traffic[keep[:m]], ids[keep[:m]]


@njit(cache=True)
def outranks_alerting(i: int, rank: np.ndarray, ids: np.ndarray, levels: np.ndarray) -> int:
    """-1 when ``i`` outranks every intruder alerting it at level >= 2, else the id of the
    highest-priority one that outranks it."""
    best = -1
    for q in range(ids.shape[0]):
        j = ids[q]
        if levels[q] >= 2 and rank[j] < rank[i] and (best < 0 or rank[j] < rank[best]):
            best = j
    return best


# --- the log and its mapping --------------------------------------------------------------------


def decode_events(events: np.ndarray, dest_cells: tuple[int, ...]) -> tuple[Event, ...]:
    """A kernel's log as the abstraction's events (``dest_cells``: each aircraft's cell)."""
    out = []
    for t, a, code, arg in events:
        i, kind = int(a), EVENT_CODES[int(code)]
        if kind == "depart":
            out.append(Event(float(t), i, kind, rank=int(arg), dest=dest_cells[i]))
        elif kind == "reorder":
            out.append(Event(float(t), i, kind, rank=int(arg)))
        else:
            out.append(Event(float(t), i, kind))
    return tuple(out)


@dataclass(frozen=True)
class FlightMap:
    """A coordinated flight mapped onto the abstraction: the log's mapping (C1, C3, C4, C6),
    then the distances (A2: the leader closes a cell spacing per cell time outside its forced
    manoeuvres; A3: within ``reach_cells`` of its destination, an uncleared aircraft outside the
    hold boundary unless the abstraction lets it in, ``uncleared = "anywhere"``).
    ``violation`` is the first assumption broken (None: the flight is a run of the
    abstraction)."""

    mapped: Mapped
    violation: str | None

    @property
    def ok(self) -> bool:
        return self.violation is None


def _leader_spans(events: tuple[Event, ...], t_end: float) -> list[tuple[int, float, float]]:
    """``(aircraft, from, until)``: who leads (the highest-priority departed unarrived) when."""
    rank: dict[int, int] = {}
    done: set[int] = set()
    spans: list[tuple[int, float, float]] = []
    cur, since = -1, 0.0
    for e in sorted(events, key=lambda e: e.t):
        if e.kind in ("depart", "reorder") and e.rank is not None:
            rank[e.aircraft] = e.rank
        elif e.kind == "arrive":
            done.add(e.aircraft)
        live = [a for a in rank if a not in done]
        new = min(live, key=lambda a: rank[a]) if live else -1
        if new != cur:
            if cur >= 0:
                spans.append((cur, since, e.t))
            cur, since = new, e.t
    if cur >= 0:
        spans.append((cur, since, t_end))
    return spans


def map_flight(ab: Abstraction, traj: Trajectory, events: tuple[Event, ...],
               spacing_m: float, hold_radius_m: float, on_plan: np.ndarray | None = None,
               plan_eta: np.ndarray | None = None) -> FlightMap:
    """Check that a coordinated flight is a run of the abstraction ``ab`` (see
    :class:`FlightMap`). Distances are read at the decision instants; a cell time is
    ``spacing / v``.

    A recovery set's regular tracking its strategic plan (``on_plan[k, i]``; its plan reaches
    the destination centroid at ``plan_eta[i]``) is measured by its plan instead of its
    distance: ``k`` is the cell times of plan it has left, which fall by one per cell time
    while it stays on plan, so such a leader needs no distance check; A3 then asks that
    measure to be at most ``reach_cells``, and at least ``hold_cells`` while uncleared (unless
    ``uncleared = "anywhere"``)."""
    mapped = map_events(ab, [e for e in events if e.kind in EVENTS])
    if not mapped.ok:
        return FlightMap(mapped, mapped.violation)
    fp: FlightParams = traj.params
    dt, v = fp.decision_period_s, fp.speed_mps
    st = traj.state
    d = np.hypot(st[:, :, 0] - traj.destinations[None, :, 0],
                 st[:, :, 1] - traj.destinations[None, :, 1])  # (K+1, n), NaN when absent
    n = traj.n_aircraft
    ends = traj.end_step
    cleared_at = np.full(n, np.inf)
    for e in events:
        if e.kind == "clear":
            cleared_at[e.aircraft] = min(cleared_at[e.aircraft], e.t)
    reach = ab.reach * spacing_m
    cell_time = spacing_m / v
    plan = np.zeros(d.shape, dtype=bool) if on_plan is None else on_plan[: d.shape[0]]
    if on_plan is not None and plan_eta is not None:
        for i in range(n):
            ks = np.flatnonzero(plan[: ends[i], i])
            left = np.ceil((plan_eta[i] - ks * dt) / cell_time - 1e-9)
            over = left > ab.reach
            under = ((left < ab.hold) & (ks * dt < cleared_at[i]) & ab.sequencing
                     & (not ab.inside))
            for bad, what in ((over, f"more than reach_cells = {ab.reach}"),
                              (under, f"uncleared, fewer than hold_cells = {ab.hold}")):
                if bad.any():
                    j = int(np.argmax(bad))
                    return FlightMap(mapped, f"A3: V{i} on plan at t = {ks[j] * dt:g} s has "
                                             f"{left[j]:g} cell times of plan left, {what}")
    for i in range(n):
        live = np.where(plan[: ends[i], i], np.nan, d[: ends[i], i])
        times = np.arange(live.shape[0]) * dt
        if np.nanmax(live, initial=0.0) >= reach + spacing_m:
            return FlightMap(mapped, f"A3: V{i} is more than reach_cells = {ab.reach} cells "
                                     "from its destination")
        if ab.sequencing and not ab.inside:
            inside = (live < hold_radius_m) & (times < cleared_at[i])
            if inside.any():
                t = float(times[np.argmax(inside)])
                return FlightMap(mapped, f"A3: V{i} is inside the hold boundary uncleared at "
                                         f"t = {t:g} s")
    if not ab.priority_resolutions:
        return FlightMap(mapped, None)
    steps = max(1, int(math.ceil(spacing_m / v / dt - 1e-9)))
    windows: dict[int, list[list[int]]] = {}  # the leader's forced manoeuvres, in instants
    for e in sorted(events, key=lambda e: e.t):
        if e.kind == "forced":
            windows.setdefault(e.aircraft, []).append([int(round(e.t / dt)), st.shape[0]])
        elif e.kind == "resumed" and windows.get(e.aircraft):
            windows[e.aircraft][-1][1] = int(round(e.t / dt))
    for a, spans in windows.items():
        rounds = sum(max(1, math.ceil((min(kb, int(ends[a])) - kf) / steps)) for kf, kb in spans)
        if rounds > ab.stalls:
            return FlightMap(mapped, f"A2: V{a}'s forced manoeuvres as leader last {rounds} "
                                     f"cell times, more than the {ab.stalls} the proof allows")
    short = v * steps * dt - 1e-3  # closing less than this over a cell time is no progress
    for a, t0, t1 in _leader_spans(events, float(st.shape[0] - 1) * dt):
        ks = np.arange(int(round(t0 / dt)), min(int(round(t1 / dt)), int(ends[a])) - steps + 1)
        if ks.size == 0:
            continue
        free = np.ones(st.shape[0], dtype=bool)  # instants outside a forced manoeuvre
        for kf, kb in windows.get(a, []):
            free[kf:kb + 1] = False
        closed = d[ks, a] - d[ks + steps, a]
        # the commands of instants k .. k + steps - 1 fly the cell time from k
        planned = sliding_window_view(plan[:, a], steps)[ks].all(axis=1)
        bad = ks[sliding_window_view(free, steps + 1)[ks].all(axis=1) & ~planned
                 & (closed < short)]
        if bad.size:
            k = int(bad[0])
            return FlightMap(mapped, f"A2: leader V{a} closes {d[k, a] - d[k + steps, a]:.1f} m"
                                     f" in the cell time from t = {k * dt:g} s, less than a "
                                     "cell spacing, outside a forced manoeuvre")
    return FlightMap(mapped, None)


# --- the loop's three calls -------------------------------------------------------------------


@njit(cache=True)
def coordination_state(n: int, k_max: int, coordinated: bool):
    """A flight's state of the rules, for ``n`` aircraft and ``k_max`` decision instants:
    ``(cleared, held, logged, manoeuvre, present, events, count, swaps)`` — ``logged`` 0 not
    departed, 1 departed, 2 arrived (logged); ``manoeuvre`` the leader in a forced manoeuvre;
    the log (``events``, room for every event only when ``coordinated``) and its ``count``
    (written, lost); the reorder fault's pending ``swaps``."""
    return (np.zeros(n, dtype=np.bool_), np.zeros(n, dtype=np.bool_),
            np.zeros(n, dtype=np.int64), np.zeros(n, dtype=np.bool_),
            np.zeros(n, dtype=np.bool_),
            np.empty(((8 * n + 2 * n * k_max) if coordinated else 0, 4)),
            np.zeros(2, dtype=np.int64), np.empty((n, 2), dtype=np.int64))


@njit(cache=True)
def coordination_step(state: np.ndarray, k: int, t: float, dests: np.ndarray,
                      arrived: np.ndarray, rank: np.ndarray, cleared: np.ndarray,
                      held: np.ndarray, logged: np.ndarray, present: np.ndarray,
                      coord: np.ndarray, events: np.ndarray, count: np.ndarray) -> int:
    """At decision instant ``k``, before any command: the departure messages, the clearances
    and holds at the orbit radius (C3), and the leader (the highest-priority present
    aircraft), which this returns."""
    n = rank.shape[0]
    seq, admit_fault = coord[C_SEQ] > 0.0, coord[C_ADMIT_FAULT] > 0.0
    for i in range(n):
        present[i] = not arrived[i]  # a delayed aircraft is flagged arrived until it departs
        if present[i] and logged[i] == 0:
            log_event(events, count, t, i, E_DEPART, rank[i])
            logged[i] = 1
    for i in range(n):
        if present[i] and not cleared[i]:
            d = math.hypot(state[k, i, 0] - dests[i, 0], state[k, i, 1] - dests[i, 1])
            if d <= coord[C_ORBIT_R]:
                if seq and waiting(i, rank, dests, present, cleared, admit_fault):
                    if not held[i]:
                        held[i] = True
                        log_event(events, count, t, i, E_HOLD, 0.0)
                else:
                    cleared[i] = True
                    log_event(events, count, t, i, E_CLEAR, 0.0)
    leader = -1
    for i in range(n):
        if present[i] and (leader < 0 or rank[i] < rank[leader]):
            leader = i
    return leader


@njit(cache=True)
def must_hold(i: int, x: float, y: float, dests: np.ndarray, rank: np.ndarray,
              cleared: np.ndarray, present: np.ndarray, coord: np.ndarray) -> bool:
    """Whether ownship ``i`` at ``(x, y)`` flies the hold orbit now (C3): sequencing, not
    cleared, near its destination's orbit and :func:`waiting`."""
    d = math.hypot(x - dests[i, 0], y - dests[i, 1])
    return (coord[C_SEQ] > 0.0 and not cleared[i]
            and d <= coord[C_ORBIT_R] + 4.0 * coord[C_ORBIT_C]
            and waiting(i, rank, dests, present, cleared, coord[C_ADMIT_FAULT] > 0.0))


@njit(cache=True)
def priority_command(i: int, t: float, psi: float, s: int, tt: float, sr: int, ttr: float,
                     target: float, top: int, levels: np.ndarray, ids: np.ndarray,
                     lo: np.ndarray, hi: np.ndarray, rg: np.ndarray, rank: np.ndarray,
                     coord: np.ndarray, leader: int, last_leader: int, manoeuvre: np.ndarray,
                     swaps: np.ndarray, nswap: int, events: np.ndarray,
                     count: np.ndarray) -> tuple[int, float, int, bool]:
    """Ownship ``i``'s command under the priority rule (C4), given the paper's command for an
    alert (``s, tt``, used when ``top >= 2`` and the rule does not keep the resume command)
    and its resume command ``(sr, ttr)`` toward the track ``target``: ``(s, turn time, pending
    swaps, whether the resume command is flown)``. Logs the leader's forced manoeuvres."""
    pri = coord[C_RES] > 0.0
    keep = top < 2
    if top >= 2 and pri:
        j = outranks_alerting(i, rank, ids, levels)
        if j < 0 and not track_in_conflict(lo, hi, rg, target):
            keep = True
        if j >= 0 and coord[C_REORDER_FAULT] > 0.0 and nswap < swaps.shape[0]:
            swaps[nswap, 0], swaps[nswap, 1] = i, j
            nswap += 1
    if keep:
        s, tt = sr, ttr
    if pri and i == leader:
        became = leader != last_leader
        if became:
            manoeuvre[i] = False
        forced = (top >= 2 and not keep) or (became and sr != 0)
        if forced and not manoeuvre[i]:
            manoeuvre[i] = True
            log_event(events, count, t, i, E_FORCED, 0.0)
        elif (manoeuvre[i] and not forced and keep and sr == 0
              and abs(_wrap_pi(target - psi)) < 1e-9):
            manoeuvre[i] = False
            log_event(events, count, t, i, E_RESUMED, 0.0)
    return s, tt, nswap, keep


@njit(cache=True)
def coordinated_command(i: int, t: float, x: float, y: float, psi: float, dests: np.ndarray,
                        s: int, tt: float, top: int, levels: np.ndarray, ids: np.ndarray,
                        lo: np.ndarray, hi: np.ndarray, rg: np.ndarray, rank: np.ndarray,
                        cleared: np.ndarray, present: np.ndarray, coord: np.ndarray,
                        leader: int, last_leader: int, manoeuvre: np.ndarray,
                        swaps: np.ndarray, nswap: int, events: np.ndarray, count: np.ndarray,
                        v: float, w: float, dt: float) -> tuple[int, float, int]:
    """The ``daa_u`` loop's command under the coordination rules: the hold orbit or the resume
    toward the destination, then :func:`priority_command`. ``(s, turn time, pending swaps)``."""
    dx, dy = dests[i, 0], dests[i, 1]
    if must_hold(i, x, y, dests, rank, cleared, present, coord):
        sr, ttr, target = orbit_command(x, y, psi, dx, dy, coord[C_ORBIT_R], coord[C_ORBIT_C],
                                        w, dt)
    else:
        sr, ttr = _resume_command(x, y, psi, dx, dy, v, w, dt)
        target = math.atan2(dx - x, dy - y)
    s, tt, nswap, _ = priority_command(i, t, psi, s, tt, sr, ttr, target, top, levels, ids, lo,
                                       hi, rg, rank, coord, leader, last_leader, manoeuvre,
                                       swaps, nswap, events, count)
    return s, tt, nswap


@njit(cache=True)
def coordination_arrivals(state: np.ndarray, k: int, t: float, dests: np.ndarray,
                          capture: float, arrived: np.ndarray, end_step: np.ndarray,
                          cleared: np.ndarray, seq: bool, logged: np.ndarray,
                          rank: np.ndarray, swaps: np.ndarray, nswap: int,
                          events: np.ndarray, count: np.ndarray) -> bool:
    """After the flight step to instant ``k``: the seeded reorder fault's swaps, then the
    arrivals (with sequencing only a cleared aircraft arrives, C6) and their messages. True
    when every departed aircraft is done."""
    for q in range(nswap):
        a, b = swaps[q, 0], swaps[q, 1]
        rank[a], rank[b] = rank[b], rank[a]
        log_event(events, count, t, a, E_REORDER, rank[a])
        log_event(events, count, t, b, E_REORDER, rank[b])
    done = True
    for i in range(dests.shape[0]):
        if not arrived[i]:
            ex, ey = state[k, i, 0] - dests[i, 0], state[k, i, 1] - dests[i, 1]
            if (cleared[i] or not seq) and ex * ex + ey * ey <= capture * capture:
                arrived[i] = True
                end_step[i] = k
            else:
                done = False
    for i in range(dests.shape[0]):
        if arrived[i] and logged[i] == 1:
            log_event(events, count, t, i, E_ARRIVE, 0.0)
            logged[i] = 2
    return done
