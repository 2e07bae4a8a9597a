"""A route's tracking tube decided by a validated flight in arb balls (docs/separation.md,
"The tube over a set's routes").

The real-arithmetic closed loop of the tracker (:mod:`tube_model`'s algorithm: the grid, the
golden-section refinement, the preview cost) is flown from its exact start (on the reference,
error 0) with every quantity a ball (python-flint, outward rounding, 128 bits). The tracker's
candidate turn times depend on its comparisons only, so they are the float constants the flown
tracker uses; every comparison of costs is decided on the balls, and one the balls cannot
decide stops the flight undecided (:class:`Undecided`) instead of guessing. Between decision
instants the distance to the reference is bounded by the sub-interval ends plus
``2vω·h²/8`` (both points move at speed v and turn at most at ω: ``|e''| ≤ 2vω``).
"""

from __future__ import annotations

import math
from contextlib import AbstractContextManager

from flint import arb

from aamverify.separation import balls
from aamverify.separation.tube_model import Profile, Tracker

__all__ = ["SUBSTEPS", "Undecided", "fly_route"]

#: Sub-intervals per period for the between-instants bound.
SUBSTEPS = 8
#: Slack for the reference's joins (the float corner meets the next leg to ~1e-11 m).
JOIN_M = 1e-9
_PREC = 128


class Undecided(Exception):
    """A comparison the balls cannot decide (the real tracker's branch is not known)."""


def _precision() -> AbstractContextManager[None]:
    return balls.precision(_PREC)  # read at call time: a test narrows it


def _lt(a: arb, b: arb | float) -> bool:
    """``a < b``, decided on the balls."""
    return balls.less(a, b, Undecided)


class _Loop:
    """The tracker's constants as balls and its step, in the route's frame (x East, y North,
    heading clockwise from North, unreduced)."""

    def __init__(self, tr: Tracker, profile: Profile) -> None:
        self.tr = tr
        self._trig: dict[int, tuple[arb, arb, arb]] = {}
        self.v, self.w, self.dt = arb(tr.v), arb(tr.w), arb(tr.dt)
        self.lam2 = arb(tr.lam_scale * (tr.v * tr.dt) ** 2)
        self.pi = arb.pi()
        self.two_pi = 2 * self.pi
        starts = []
        x = y = p = arb(0)
        t = 0.0
        for rate, dur in profile:
            starts.append((t, rate, x, y, p))
            x, y, p = self.arc(x, y, p, rate, arb(dur))
            t += dur
        starts.append((t, 0, x, y, p))
        self.starts = starts
        self.total = t

    def trig(self, p: arb) -> tuple[arb, arb]:
        """``(cos p, sin p)``, kept for the headings in use: a state's heading starts every
        candidate command's flight, and an arc's end heading starts the leg after it. The
        cache holds the ball itself, so an entry is only ever that ball's."""
        hit = self._trig.get(id(p))
        if hit is not None and hit[0] is p:
            return hit[1], hit[2]
        if len(self._trig) > 256:
            self._trig.clear()
        c, sn = p.cos(), p.sin()
        self._trig[id(p)] = (p, c, sn)
        return c, sn

    def arc(self, x: arb, y: arb, p: arb, s: int, t: arb) -> tuple[arb, arb, arb]:
        c, sn = self.trig(p)
        if s == 0:
            vt = self.v * t
            return x + vt * sn, y + vt * c, p
        p1 = p + s * self.w * t
        r = self.v / (s * self.w)
        c1, s1 = self.trig(p1)
        return x + r * (c - c1), y + r * (s1 - sn), p1

    def ref(self, t: float) -> tuple[arb, arb, arb]:
        """The reference at time ``t`` (straight on past the profile's end)."""
        j = len(self.starts) - 1
        while j > 0 and self.starts[j][0] > t:
            j -= 1
        t0, rate, x, y, p = self.starts[j]
        return self.arc(x, y, p, rate, arb(t) - arb(t0))

    def fly(self, x: arb, y: arb, p: arb, s: int, tt: float | arb, tau: arb
            ) -> tuple[arb, arb, arb]:
        """``tau`` into a period commanded ``(s, tt)``: the arc, then straight."""
        if s == 0:
            return self.arc(x, y, p, 0, tau)
        ta = arb(tt)
        if not _lt(ta, tau):  # tau within the arc
            return self.arc(x, y, p, s, tau)
        x, y, p = self.arc(x, y, p, s, ta)
        return self.arc(x, y, p, 0, tau - ta)

    def wrap(self, a: arb) -> arb:
        """``a`` reduced to (−π, π]; the multiple of 2π must be certain."""
        k = round(float(a.mid()) / (2 * math.pi))
        r = a - k * self.two_pi
        if not (r > -self.pi and r < self.pi):
            raise Undecided(f"angle {a} too near ±π")
        return r

    def cost(self, x: arb, y: arb, p: arb, s: int, tt: float, ref: tuple[arb, ...]) -> arb:
        dt = self.dt
        x1, y1, p1 = self.fly(x, y, p, s, tt, dt)
        d = self.wrap(ref[5] - p1)
        ad = abs(d)
        s2 = 0 if _lt(ad, 1e-12) else (1 if d > 0 else -1)
        if s2 == 0:
            x2, y2, p2 = self.arc(x1, y1, p1, 0, dt)
        else:
            t2 = ad / self.w
            t2 = dt if not _lt(t2, dt) else t2
            x2, y2, p2 = self.fly(x1, y1, p1, s2, t2, dt)
        dp = self.wrap(p2 - ref[5])
        r0, r1, r3, r4 = ref[0], ref[1], ref[3], ref[4]
        if self.tr.gain != 1.0:  # a seeded bug: aims gain times as far as the reference
            g = self.tr.gain
            r0, r1, r3, r4 = x + g * (r0 - x), y + g * (r1 - y), x + g * (r3 - x), y + g * (r4 - y)
        return ((x1 - r0) ** 2 + (y1 - r1) ** 2 + (x2 - r3) ** 2 + (y2 - r4) ** 2
                + self.lam2 * dp * dp)

    def command(self, x: arb, y: arb, p: arb, ref: tuple[arb, ...]) -> tuple[int, float]:
        tr = self.tr
        dt = tr.dt
        cross = (x - ref[0]) * ref[2].cos() - (y - ref[1]) * ref[2].sin()
        if (_lt(abs(self.wrap(p - ref[2])), 1e-5) and _lt(abs(self.wrap(ref[5] - ref[2])), 1e-12)
                and _lt(abs(cross), 0.05)):
            return 0, 0.0
        best = self.cost(x, y, p, 0, 0.0, ref)
        best_s, best_t = 0, 0.0
        for s in (-1, 1):
            gb: arb | None = None
            gt = 0.0
            for q in range(1, tr.grid + 1):
                tt = dt * q / tr.grid
                c = self.cost(x, y, p, s, tt, ref)
                if gb is None or _lt(c, gb):
                    gb, gt = c, tt
            assert gb is not None
            lo = max(0.0, gt - dt / tr.grid)
            hi = min(dt, gt + dt / tr.grid)
            phi = 0.6180339887498949
            a = hi - phi * (hi - lo)
            b = lo + phi * (hi - lo)
            ca = self.cost(x, y, p, s, a, ref)
            cb = self.cost(x, y, p, s, b, ref)
            for _ in range(16):
                if _lt(ca, cb):
                    hi, b, cb = b, a, ca
                    a = hi - phi * (hi - lo)
                    ca = self.cost(x, y, p, s, a, ref)
                else:
                    lo, a, ca = a, b, cb
                    b = lo + phi * (hi - lo)
                    cb = self.cost(x, y, p, s, b, ref)
            for tt, c in ((a, ca), (b, cb), (gt, gb)):
                if _lt(c, best):
                    best, best_s, best_t = c, s, tt
        return best_s, best_t


def fly_route(tr: Tracker, profile: Profile, checkpoints: tuple[int, ...] = (),
              start: tuple | None = None) -> tuple[float, list[tuple]]:
    """Fly ``profile`` from ``start`` (a state saved at a checkpoint: ``(k, x, y, p)`` balls
    at decision instant ``k·Δt``; default on the reference at 0, error 0) to the profile's end.
    Returns an upper bound (m) on the distance between the flown aircraft and its reference at
    every instant flown, and ``(state, bound so far)`` at the decision instants (indices)
    ``checkpoints``, to resume a longer route sharing a prefix. Raises :class:`Undecided`
    where a comparison cannot be decided."""
    with _precision():
        loop = _Loop(tr, profile)
        dt = tr.dt
        if start is None:
            k = 0
            x, y, p = loop.ref(0.0)
        else:
            k, x, y, p = start
        marks = set(checkpoints)
        saved: list[tuple] = []
        end = loop.total
        h = dt / SUBSTEPS
        slack = 2.0 * tr.v * tr.w * h * h / 8.0 + JOIN_M
        worst = 0.0
        while (k + 2) * dt <= end + 1e-9:
            if k in marks:
                saved.append(((k, x, y, p), worst + slack))
            t = k * dt
            ref = loop.ref(t + dt) + loop.ref(t + 2 * dt)
            s, tt = loop.command(x, y, p, ref)
            for j in range(1, SUBSTEPS + 1):
                u = arb(h * j)
                xf, yf, _ = loop.fly(x, y, p, s, tt, u)
                xr, yr, _ = loop.ref(t + h * j)
                e = ((xf - xr) ** 2 + (yf - yr) ** 2).sqrt()
                worst = max(worst, float(e.upper()))
            x, y, p = loop.fly(x, y, p, s, tt, loop.dt)
            k += 1
        if k in marks:
            saved.append(((k, x, y, p), worst + slack))
        return worst + slack, saved
