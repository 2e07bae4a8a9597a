"""The falsifier's properties and their margins: each is negative exactly when violated.

- ``hmd``: exact HMD − 0.66 nmi (m); ``nmac``: exact HMD − 500 ft (m);
- ``timeout``: when every flying aircraft arrived, the timeout minus the last arrival (s); else
  minus the time the farthest aircraft still needed (its distance to go / its airspeed);
- ``excursion``: excursion radius − the largest distance from the centre (m);
- ``cell`` (the cell flights): the contract tolerance minus the largest distance outside a cell
  held by plan (m).

Where an aircraft appears mid-flight (a recovery set's intruder, a late regular), a pair
already within the ``hmd`` (or ``nmac``) threshold at the first instant both are present
counts its separation only from its first separation beyond that threshold: the case is
reported as *appeared in conflict* (:attr:`Outcome.appeared_in_conflict`), not as a violation
of the loop (docs/sim.md, "An intruder appearing on a regular").
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import numpy as np

from aamverify.flight.cells import CONTRACT_TOLERANCE_M
from aamverify.flight.kinds import Case, Flight, fly_case
from aamverify.flight.kinematics import Trajectory
from aamverify.model import Model

__all__ = ["Outcome", "appeared_in_conflict", "evaluate", "outcome_of"]


@dataclass(frozen=True)
class Outcome:
    """A case flown and measured: the margins of every property (negative = violated)."""

    margins: dict[str, float]
    hmd_m: float
    hmd_time_s: float
    timeout: bool
    excursion: bool
    max_radius_m: float
    n_arrived: int
    #: per property (``hmd``, ``nmac``), the pairs that were already within its threshold at
    #: the first instant both were present: ``(aircraft, other, separation then m, closest
    #: while not yet separated m)``; their separation counts from their first separation
    #: beyond the threshold (docs/sim.md)
    appeared_in_conflict: dict[str, tuple[tuple[int, int, float, float], ...]] = field(
        default_factory=dict)

    def violated(self, prop: str) -> bool:
        return self.margins[prop] < 0.0


def outcome_of(flight: Flight) -> Outcome:
    """Every property's margin of a flight (module docstring)."""
    traj, m, setup = flight.trajectory, flight.metrics, flight.setup
    mp = setup.metrics
    present = flight.present
    if (traj.arrived | ~present).all():
        t_margin = setup.flight.timeout_s - float(traj.end_time_s[present].max())
    else:
        last = traj.state[traj.end_step, np.arange(traj.n_aircraft), :2]
        togo = np.hypot(*(last - traj.destinations).T) / traj.speed
        t_margin = -float(togo[~traj.arrived & present].max())
    hmd = m.hmd_m if math.isfinite(m.hmd_m) else 1e9
    margins = {"hmd": hmd - mp.hmd_violation_m, "nmac": hmd - mp.nmac_m, "timeout": t_margin,
               "excursion": mp.excursion_radius_m - m.max_radius_m}
    if flight.contract_excess is not None:
        margins["cell"] = CONTRACT_TOLERANCE_M - float(flight.contract_excess.max())
    out = Outcome(margins, m.hmd_m, m.hmd_time_s, m.timeout, m.excursion, m.max_radius_m,
                  int(m.arrived.sum()))
    if not setup.flight_kind.late_appearance:
        return out
    conflicts = {}
    for prop, thr in (("hmd", mp.hmd_violation_m), ("nmac", mp.nmac_m)):
        counted, found = appeared_in_conflict(traj, m.pair_min_m, thr, mp.substeps)
        if found:
            iu = np.triu_indices(traj.n_aircraft, 1)
            sep = float(counted[iu].min())
            margins[prop] = (sep if math.isfinite(sep) else 1e9) - thr
            conflicts[prop] = found
    if not conflicts:
        return out
    return replace(out, margins=margins, appeared_in_conflict=conflicts)


def evaluate(model: Model, case: Case, mutant: str | None = None) -> Outcome:
    """Fly a case of any set and measure every property's margin."""
    return outcome_of(fly_case(model, case, mutant))


def appeared_in_conflict(traj: Trajectory, pair_min: np.ndarray, threshold_m: float, substeps: int
                         ) -> tuple[np.ndarray, tuple[tuple[int, int, float, float], ...]]:
    """Each pair's separation as a property counts it (``(n, n)``, from ``pair_min``), and the
    pairs that *appeared in conflict*: within ``threshold_m`` at the first instant both were
    present. Such a pair's separation counts only once it has first separated beyond the
    threshold and then stopped opening: its closest re-approach after that (exact between the
    ``substeps`` points as the metrics' minimum is; +inf if it never separates, or separates
    and keeps opening until one of them leaves); each is reported as
    ``(i, j, separation on appearance, closest before separating)``."""
    n = traj.n_aircraft
    counted = pair_min.copy()
    start, end = traj.start_step, traj.end_step
    found = []
    xy = None
    m = substeps
    for i in range(n):
        for j in range(i + 1, n):
            k0 = int(max(start[i], start[j]))
            if k0 > min(end[i], end[j]):
                continue
            d0 = float(np.hypot(*(traj.state[k0, i, :2] - traj.state[k0, j, :2])))
            if not d0 < threshold_m:
                continue
            if xy is None:
                xy = traj.dense(m)[1]
            q1 = int(min(end[i], end[j], traj.turn.shape[0])) * m
            rel = xy[k0 * m: q1 + 1, i] - xy[k0 * m: q1 + 1, j]
            dist = np.hypot(rel[:, 0], rel[:, 1])
            seg = _segment_minima(rel)  # seg[q]: exact minimum between points q and q + 1
            out = np.flatnonzero(dist >= threshold_m)
            if out.size == 0:
                closest, after = float(min(dist.min(), seg.min(initial=math.inf))), math.inf
            else:
                q = int(out[0])  # the first separation beyond the threshold
                closest = float(min(dist[: q + 1].min(), seg[:q].min(initial=math.inf)))
                # then the closest re-approach: from where the separation stops growing on
                # (+inf if it grows until one of them leaves)
                closing = np.flatnonzero(np.diff(dist[q:]) < 0)
                after = math.inf
                if closing.size:
                    r = q + int(closing[0])
                    after = float(min(dist[r:].min(), seg[r:].min(initial=math.inf)))
            counted[i, j] = counted[j, i] = after
            found.append((i, j, d0, closest))
    return counted, tuple(found)


def _segment_minima(rel: np.ndarray) -> np.ndarray:
    """The minimum of ``|rel|`` on each piece between consecutive points of a relative
    position ``(m, 2)``, joined linearly (as :mod:`aamverify.metrics` joins them)."""
    a, b = rel[:-1], rel[1:]
    dv = b - a
    dd = (dv * dv).sum(axis=1)
    with np.errstate(invalid="ignore", divide="ignore"):
        s = np.where(dd > 0, np.clip(-(a * dv).sum(axis=1) / dd, 0.0, 1.0), 0.0)
    p = a + s[:, None] * dv
    return np.hypot(p[:, 0], p[:, 1])
