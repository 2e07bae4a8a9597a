"""Timeout chains classified as in the paper's Appendix A: linear, loop, other.

The paper names two kinds of manoeuvre chains that run to the timeout: *linear* — "two or more
aircraft flying far out the cellular airspace" (its Fig. 12: a pair avoiding each other side by
side, each turning back toward its destination and away again, until the timeout) — and
*loop* — chains "of various shapes" that circle (its Fig. 13). Written down exactly here (the
paper gives no rule):

- ``linear``: at least two aircraft that have not arrived by the timeout have been outside the
  excursion disc (10,400 m from the centre) — at the timeout or on an out-and-back leg;
- ``loop``: not linear, and some aircraft that has not arrived has turned through a full circle
  or more, net (the sum of its signed track changes over the flight, ``|Σ s·ω·t_turn| ≥ 2π``);
- ``other``: any other timeout;
- ``none``: no timeout.
"""

from __future__ import annotations

import math

import numpy as np

from aamverify.flight.kinematics import Trajectory

__all__ = ["CHAIN_KINDS", "classify_chain", "net_turn_rad"]

CHAIN_KINDS = ("none", "linear", "loop", "other")


def net_turn_rad(traj: Trajectory) -> np.ndarray:
    """Each aircraft's net signed track change (rad, clockwise positive) over its flight."""
    w = traj.params.turn_rate_rad_s
    k = np.arange(traj.turn.shape[0])[:, None]
    present = k < traj.end_step[None, :]
    return (traj.turn * traj.turn_time * w * present).sum(axis=0)


def classify_chain(traj: Trajectory, excursion_radius_m: float,
                   centre: tuple[float, float] = (0.0, 0.0)) -> str:
    """``none``, ``linear``, ``loop`` or ``other`` (module docstring). Only aircraft still
    flying at the timeout count (not those that left early, e.g. a stuck cell play's)."""
    k_max = traj.turn.shape[0]
    flying = np.flatnonzero(~traj.arrived & (traj.end_step >= k_max))
    if not len(flying) or k_max < traj.params.n_steps:
        return "none"
    xy = traj.state[:, flying, :2]  # present to the timeout: every decision instant
    radius = np.nanmax(np.hypot(xy[..., 0] - centre[0], xy[..., 1] - centre[1]), axis=0)
    if int((radius > excursion_radius_m).sum()) >= 2:
        return "linear"
    if (np.abs(net_turn_rad(traj)[flying]) >= 2 * math.pi - 1e-9).any():
        return "loop"
    return "other"
