"""A route's tracking tube decided in complex balls (docs/separation.md, "The tube over a set's
routes").

The closed loop of :mod:`tube_model` (the tracker's algorithm is what is proved) in an encoding
that shares nothing with :mod:`tube_flight_arb` or :mod:`tube_flight_iv`: the position is the
complex number ``z = x + iy`` and the heading the unit number ``u = sin ψ + i cos ψ`` (no
angle is carried); an arc at turn rate ``sω`` is ``z + (v / sω)·i·u·(e^{−isωt} − 1)``, its end
heading ``u·e^{−isωt}``; a heading difference is the principal argument of ``u_a·conj(u_b)``
(no reduction by multiples of 2π: an argument the balls cannot place away from ±π is
undecided). python-flint's ``acb`` at 128 bits. Between decision instants the distance is
bounded by the ends of eight sub-intervals plus ``|e''|·h²/8`` with the curvature each
sub-interval actually has (``v·ω`` per point that turns in it).
"""

from __future__ import annotations

from contextlib import AbstractContextManager

from flint import acb, arb

from aamverify.separation import balls
from aamverify.separation.tube_model import Profile, Tracker

__all__ = ["SUBSTEPS", "Undecided", "fly_route"]

SUBSTEPS = 8
JOIN_M = 1e-9
_PREC = 128
_PHI = 0.6180339887498949


class Undecided(Exception):
    """A comparison the balls cannot decide."""


def _precision() -> AbstractContextManager[None]:
    return balls.precision(_PREC)  # read at call time: a test narrows it


def _lt(a: arb, b: arb | float) -> bool:
    """``a < b``, decided on the balls."""
    return balls.less(a, b, Undecided)


class _Flight:
    """The tracker's constants and kinematics in complex balls, in the route's frame."""

    def __init__(self, tr: Tracker, profile: Profile) -> None:
        self.tr = tr
        self.v, self.w = arb(tr.v), arb(tr.w)
        self.lam2 = arb(tr.lam_scale * (tr.v * tr.dt) ** 2)
        self.pieces: list[tuple[float, int, acb, acb]] = []
        z, u = acb(0), acb(0, 1)  # at the origin, heading North
        t = 0.0
        for rate, dur in profile:
            self.pieces.append((t, rate, z, u))
            z, u = self.move(z, u, rate, arb(dur))
            t += dur
        self.pieces.append((t, 0, z, u))
        self.end = t

    def move(self, z: acb, u: acb, rate: int, t: arb) -> tuple[acb, acb]:
        """``t`` s at turn rate ``rate``·ω (+1 clockwise)."""
        if rate == 0:
            return z + u * (self.v * t), u
        rot = acb(0, -rate * self.w * t).exp()
        return z + acb(0, 1) * u * (rot - 1) * (self.v / (rate * self.w)), u * rot

    def period(self, z: acb, u: acb, s: int, tt: float | arb, tau: arb) -> tuple[acb, acb]:
        """``tau`` into a period commanded ``(s, tt)``: the arc for ``tt``, then straight."""
        if s == 0:
            return self.move(z, u, 0, tau)
        ta = arb(tt) if isinstance(tt, float) else tt
        if not _lt(ta, tau):
            return self.move(z, u, s, tau)
        z, u = self.move(z, u, s, ta)
        return self.move(z, u, 0, tau - ta)

    def reference(self, t: float) -> tuple[acb, acb]:
        j = len(self.pieces) - 1
        while j > 0 and self.pieces[j][0] > t:
            j -= 1
        t0, rate, z, u = self.pieces[j]
        return self.move(z, u, rate, arb(t) - arb(t0))

    def turn(self, a: acb, b: acb) -> arb:
        """The heading of ``a`` less that of ``b`` (clockwise positive), in (−π, π)."""
        r = b * a.conjugate()  # e^{i(ψ_a − ψ_b)}: u = i·e^{−iψ}
        if not (r.real > 0 or r.imag > 0 or r.imag < 0):  # certainly off the branch cut
            raise Undecided(f"a heading difference too near ±π: {r}")
        return r.arg()

    @staticmethod
    def sq(z: acb) -> arb:
        return z.real * z.real + z.imag * z.imag

    def cost(self, z: acb, u: acb, s: int, tt: float, ref: tuple[acb, ...]) -> arb:
        dt = arb(self.tr.dt)
        z1, u1 = self.period(z, u, s, tt, dt)
        d = self.turn(ref[3], u1)
        ad = abs(d)
        if _lt(ad, 1e-12):
            z2, u2 = self.move(z1, u1, 0, dt)
        else:
            t2 = ad / self.w
            t2 = dt if not _lt(t2, dt) else t2
            z2, u2 = self.period(z1, u1, 1 if _lt(arb(0), d) else -1, t2, dt)
        e = self.turn(u2, ref[3])
        a, b = ref[0], ref[2]
        g = self.tr.gain
        if g != 1.0:  # a seeded bug: aims g times as far as the reference
            a, b = z + (a - z) * g, z + (b - z) * g
        return self.sq(z1 - a) + self.sq(z2 - b) + self.lam2 * e * e

    def command(self, z: acb, u: acb, ref: tuple[acb, ...]) -> tuple[int, float]:
        """The tracker's command (``tube_model.command``), every comparison decided."""
        tr = self.tr
        dt, grid = tr.dt, tr.grid
        cross = (z - ref[0]) * ref[1].conjugate()  # its imaginary part: minus the offset
        if (_lt(abs(self.turn(u, ref[1])), 1e-5) and _lt(abs(self.turn(ref[3], ref[1])), 1e-12)
                and _lt(abs(cross.imag), 0.05)):
            return 0, 0.0
        best = self.cost(z, u, 0, 0.0, ref)
        best_s, best_t = 0, 0.0
        for s in (-1, 1):
            gt = dt / grid
            gb = self.cost(z, u, s, gt, ref)
            for q in range(2, grid + 1):
                tt = dt * q / grid
                c = self.cost(z, u, s, tt, ref)
                if _lt(c, gb):
                    gb, gt = c, tt
            lo, hi = max(0.0, gt - dt / grid), min(dt, gt + dt / grid)
            a, b = hi - _PHI * (hi - lo), lo + _PHI * (hi - lo)
            ca, cb = self.cost(z, u, s, a, ref), self.cost(z, u, s, b, ref)
            for _ in range(16):
                if _lt(ca, cb):
                    hi, b, cb = b, a, ca
                    a = hi - _PHI * (hi - lo)
                    ca = self.cost(z, u, s, a, ref)
                else:
                    lo, a, ca = a, b, cb
                    b = lo + _PHI * (hi - lo)
                    cb = self.cost(z, u, s, b, ref)
            for tt, c in ((a, ca), (b, cb), (gt, gb)):
                if _lt(c, best):
                    best, best_s, best_t = c, s, tt
        return best_s, best_t

    def turning(self, t0: float, t1: float) -> int:
        """Whether the reference turns anywhere in ``[t0, t1]`` (1) or not (0)."""
        for i, (ts, rate, _z, _u) in enumerate(self.pieces):
            te = self.pieces[i + 1][0] if i + 1 < len(self.pieces) else float("inf")
            if rate and ts <= t1 and te >= t0:
                return 1
        return 0


def fly_route(tr: Tracker, profile: Profile, checkpoints: tuple[int, ...] = (),
              start: tuple | None = None) -> tuple[float, list[tuple]]:
    """As :func:`tube_flight_arb.fly_route`: the bound (m) on the distance to the reference
    at every instant, and ``(state, bound so far)`` at the decision instants (indices)
    ``checkpoints``; a state is ``(k, z, u)``."""
    with _precision():
        f = _Flight(tr, profile)
        dt = tr.dt
        if start is None:
            k, (z, u) = 0, f.reference(0.0)
        else:
            k, z, u = start
        want = set(checkpoints)
        out: list[tuple] = []
        bound = 0.0
        h = dt / SUBSTEPS
        while (k + 2) * dt <= f.end + 1e-9:
            if k in want:
                out.append(((k, z, u), bound + JOIN_M))
            t = k * dt
            ref = f.reference(t + dt) + f.reference(t + 2 * dt)
            s, tt = f.command(z, u, ref)
            ends = []
            for j in range(SUBSTEPS + 1):
                zf, _ = f.period(z, u, s, tt, arb(h * j))
                zr, _ = f.reference(t + h * j)
                ends.append(float(abs(zf - zr).upper()))
            for j in range(SUBSTEPS):
                own = 0 if s == 0 or tt <= h * j else 1
                curv = tr.v * tr.w * (own + f.turning(t + h * j, t + h * (j + 1)))
                bound = max(bound, max(ends[j], ends[j + 1]) + curv * h * h / 8.0)
            z, u = f.period(z, u, s, tt, arb(dt))
            k += 1
        if k in want:
            out.append(((k, z, u), bound + JOIN_M))
        return bound + JOIN_M, out
