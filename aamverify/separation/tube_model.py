"""The tracker of the cell flights in the reference's own frame (docs/separation.md, "Tube").

A pure-Python mirror of :func:`aamverify.flight.cells._track_command` and its cost (the same
operations in the same order, so the same floats: ``tests/test_tube.py`` checks it against the
compiled tracker), with the knobs a seeded bug turns (``gain``, ``lam_scale``). Calm air, the
nominal speed. The reference over the next periods is a *rate profile*: pieces ``(rate,
duration)`` with rate in {−1, 0, +1} (times ω), the local shapes of :mod:`shapes` as time
functions (a straight leg, the three-arc corner of each turn angle).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from aamverify.flight.cells import _GRID, LAM_SCALE, corner

__all__ = ["Tracker", "corner_profile", "fly_profile", "ref_state", "step"]

TWO_PI = 2.0 * math.pi
Profile = tuple[tuple[int, float], ...]


@dataclass(frozen=True)
class Tracker:
    """The tracker's constants: speed ``v`` (m/s), turn rate ``w`` (rad/s), period ``dt`` (s),
    the track-error weight ``lam_scale`` and grid size ``grid`` of ``flight.cells``. ``gain``:
    1 is the flown tracker; another value aims ``gain`` times as far as the reference (> 1
    overshoots: a seeded bug)."""

    v: float
    w: float
    dt: float
    lam_scale: float = LAM_SCALE
    grid: int = _GRID
    gain: float = 1.0


def _wrap_pi(a: float) -> float:
    a = a % TWO_PI
    a = a if a >= 0.0 else a + TWO_PI
    return a - TWO_PI if a > math.pi else a


def arc_end(x: float, y: float, psi: float, s: int, v: float, w: float,
            t: float) -> tuple[float, float, float]:
    """As :func:`aamverify.flight.kinematics.arc_end`."""
    if s == 0 or t <= 0.0:
        return x + v * t * math.sin(psi), y + v * t * math.cos(psi), psi
    psi1 = psi + s * w * t
    r = v / (s * w)
    p = psi1 % TWO_PI
    return (x + r * (math.cos(psi) - math.cos(psi1)), y + r * (math.sin(psi1) - math.sin(psi)),
            p if p >= 0.0 else p + TWO_PI)


def fly(x: float, y: float, psi: float, s: int, tt: float, v: float, w: float,
        tau: float) -> tuple[float, float, float]:
    """State ``tau`` s into a period commanded ``(s, tt)``: the arc, then straight."""
    ta = min(tau, tt) if s != 0 else 0.0
    x1, y1, p1 = arc_end(x, y, psi, s, v, w, ta)
    if tau > ta:
        x1, y1, p1 = arc_end(x1, y1, p1, 0, v, w, tau - ta)
    return x1, y1, p1


def _cost(tr: Tracker, x: float, y: float, psi: float, s: int, tt: float,
          ref: tuple[float, ...], lam2: float) -> float:
    v, w, dt = tr.v, tr.w, tr.dt
    x1, y1, p1 = fly(x, y, psi, s, tt, v, w, dt)
    d = _wrap_pi(ref[5] - p1)
    s2 = 0 if abs(d) < 1e-12 else (1 if d > 0 else -1)
    x2, y2, p2 = fly(x1, y1, p1, s2, min(dt, abs(d) / w), v, w, dt)
    dp = _wrap_pi(p2 - ref[5])
    r0, r1, r3, r4 = ref[0], ref[1], ref[3], ref[4]
    if tr.gain != 1.0:
        g = tr.gain
        r0, r1 = x + g * (r0 - x), y + g * (r1 - y)
        r3, r4 = x + g * (r3 - x), y + g * (r4 - y)
    return (x1 - r0) ** 2 + (y1 - r1) ** 2 + (x2 - r3) ** 2 + (y2 - r4) ** 2 + lam2 * dp * dp


def command(tr: Tracker, x: float, y: float, psi: float,
            ref: tuple[float, ...]) -> tuple[int, float]:
    """The command ``(s, turn time)`` of least cost (``_track_command``, calm air)."""
    v, dt = tr.v, tr.dt
    lam2 = tr.lam_scale * (v * dt) ** 2
    best_s, best_t = 0, 0.0
    cross = (x - ref[0]) * math.cos(ref[2]) - (y - ref[1]) * math.sin(ref[2])
    if (abs(_wrap_pi(psi - ref[2])) < 1e-5 and abs(_wrap_pi(ref[5] - ref[2])) < 1e-12
            and abs(cross) < 0.05):
        return 0, 0.0
    best = _cost(tr, x, y, psi, 0, 0.0, ref, lam2)
    for s in (-1, 1):
        gb, gt = math.inf, 0.0
        for q in range(1, tr.grid + 1):
            tt = dt * q / tr.grid
            c = _cost(tr, x, y, psi, s, tt, ref, lam2)
            if c < gb:
                gb, gt = c, tt
        lo = max(0.0, gt - dt / tr.grid)
        hi = min(dt, gt + dt / tr.grid)
        phi = 0.6180339887498949
        a = hi - phi * (hi - lo)
        b = lo + phi * (hi - lo)
        ca = _cost(tr, x, y, psi, s, a, ref, lam2)
        cb = _cost(tr, x, y, psi, s, b, ref, lam2)
        for _ in range(16):
            if ca < cb:
                hi, b, cb = b, a, ca
                a = hi - phi * (hi - lo)
                ca = _cost(tr, x, y, psi, s, a, ref, lam2)
            else:
                lo, a, ca = a, b, cb
                b = lo + phi * (hi - lo)
                cb = _cost(tr, x, y, psi, s, b, ref, lam2)
        for tt, c in ((a, ca), (b, cb), (gt, gb)):
            if c < best:
                best, best_s, best_t = c, s, tt
    return best_s, best_t


def ref_state(profile: Profile, t: float, v: float, w: float) -> tuple[float, float, float]:
    """The reference at time ``t`` of a profile flown from the origin on track 0 (North);
    past its end it goes straight on."""
    x = y = psi = 0.0
    t0 = 0.0
    for rate, dur in profile:
        if t <= t0 + dur:
            return arc_end(x, y, psi, rate, v, w, t - t0)
        x, y, psi = arc_end(x, y, psi, rate, v, w, dur)
        t0 += dur
    return arc_end(x, y, psi, 0, v, w, t - t0)


def corner_profile(theta_deg: float, sigma: int, radius: float, w: float,
                   lead_s: float, tail_s: float = 40.0) -> Profile:
    """A straight lead of ``lead_s`` s, the three-arc corner of ``theta_deg`` (turn ``sigma``:
    +1 clockwise), a straight tail: as ``flight.cells.reference_segments`` flies it."""
    c = corner(math.radians(theta_deg), radius)
    return ((0, lead_s), (-sigma, c.beta / w), (sigma, (c.theta + 2 * c.beta) / w),
            (-sigma, c.beta / w), (0, tail_s))


def step(tr: Tracker, state: tuple[float, float, float], profile: Profile,
         t: float) -> tuple[int, float]:
    """The tracker's command at decision time ``t`` from ``state`` on ``profile``."""
    a = ref_state(profile, t + tr.dt, tr.v, tr.w)
    b = ref_state(profile, t + 2 * tr.dt, tr.v, tr.w)
    return command(tr, state[0], state[1], state[2], a + b)


@dataclass(frozen=True)
class Flown:
    """The largest time-synchronised distance to the reference (m), where (time, s), and the
    largest distance (m), along-track, cross-track (m) and track (rad) errors at the decision
    instants."""

    worst_m: float
    at_s: float
    instant_m: float
    along_m: float
    cross_m: float
    track_rad: float


def fly_profile(tr: Tracker, profile: Profile, substeps: int = 10,
                start: tuple[float, float, float] | None = None) -> Flown:
    """Fly a profile from on the reference (an aircraft appears on it, error 0), at every
    decision instant the tracker's command; distance to the reference at ``substeps`` points
    per period."""
    v, w, dt = tr.v, tr.w, tr.dt
    total = sum(d for _, d in profile)
    x, y, psi = start or ref_state(profile, 0.0, v, w)
    worst, at, ei, ea, ec, eh = 0.0, 0.0, 0.0, 0.0, 0.0, 0.0
    k = 0
    while (k + 2) * dt <= total:
        t = k * dt
        s, tt = step(tr, (x, y, psi), profile, t)
        for j in range(1, substeps + 1):
            u = dt * j / substeps
            xf, yf, _ = fly(x, y, psi, s, tt, v, w, u)
            xr, yr, _ = ref_state(profile, t + u, v, w)
            d = math.hypot(xf - xr, yf - yr)
            if d > worst:
                worst, at = d, t + u
        x, y, psi = fly(x, y, psi, s, tt, v, w, dt)
        xr, yr, pr = ref_state(profile, t + dt, v, w)
        dx, dy = x - xr, y - yr
        ei = max(ei, math.hypot(dx, dy))
        ea = max(ea, abs(dx * math.sin(pr) + dy * math.cos(pr)))
        ec = max(ec, abs(dx * math.cos(pr) - dy * math.sin(pr)))
        eh = max(eh, abs(_wrap_pi(psi - pr)))
        k += 1
    return Flown(worst, at, ei, ea, ec, eh)
