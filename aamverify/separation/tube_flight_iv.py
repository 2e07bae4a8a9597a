"""A route's tracking tube decided a second way: mpmath interval arithmetic (docs/separation.md,
"The tube over a set's routes").

The same closed loop as :mod:`tube_flight_arb` (the tracker's algorithm is what is proved), an
encoding that shares nothing with it: mpmath's intervals instead of arb's balls; the arcs by
their chord (length ``2r·sin(ωt/2)`` along the mean track ``ψ + sωt/2``) instead of the
difference of cosines; the reference from a table of its pieces' ends computed here; and the
bound between decision instants with the curvature each sub-interval actually has
(``|e''| ≤ v·(|ω_f| + |ω_r|)``: 0 where both fly straight).
"""

from __future__ import annotations

from mpmath import iv

from aamverify.separation.tube_model import Profile, Tracker

__all__ = ["Undecided", "fly_route"]

_PREC = 96
_SUB = 8
_JOIN_M = 1e-9


class Undecided(Exception):
    """A comparison the intervals cannot decide."""


def _less(a, b) -> bool:
    r = a < b
    if r is None:
        raise Undecided(f"cannot decide {a} < {b}")
    return bool(r)


def _up(a) -> float:
    """An upper bound of the interval as a float (rounded up by one part in 10^15)."""
    return float(a.b) * (1.0 + 1e-15) + 1e-300


class _Model:
    """Headings are carried as ``(h, cos h, sin h)``: a turn by a known angle rotates the pair
    (the addition formulas), so the sines and cosines of the tracker's candidate turn times,
    float constants, are computed once (``self._cs``) and a cost needs one new sine and cosine,
    the preview's."""

    def __init__(self, tr: Tracker, profile: Profile) -> None:
        self.tr = tr
        self.V = iv.mpf(tr.v)
        self.W = iv.mpf(tr.w)
        self.R2 = 2 * self.V / self.W
        self.DT = iv.mpf(tr.dt)
        self.LAM = iv.mpf(tr.lam_scale * (tr.v * tr.dt) ** 2)
        self.PI = iv.pi
        self.HALF = iv.mpf(0.5)
        self.TINY = iv.mpf(1e-12)
        self.ZERO = iv.mpf(0)
        self._cs: dict[float, tuple] = {}
        # the reference's pieces: (start time, rate, start x, y, heading)
        self.pieces: list[tuple] = []
        t, x, y = 0.0, iv.mpf(0), iv.mpf(0)
        h = (iv.mpf(0), iv.mpf(1), iv.mpf(0))
        for rate, dur in profile:
            self.pieces.append((t, rate, x, y, h))
            x, y, h = self.move(x, y, h, rate, dur)
            t += dur
        self.pieces.append((t, 0, x, y, h))
        self.end = t

    def half_cs(self, t) -> tuple:
        """``ω·t/2``, its cosine and sine (cached for a float ``t``)."""
        if isinstance(t, float):
            got = self._cs.get(t)
            if got is None:
                half = self.W * iv.mpf(t) * self.HALF
                got = self._cs[t] = (half, *iv.cos_sin(half))
            return got
        half = self.W * t * self.HALF
        return (half, *iv.cos_sin(half))

    @staticmethod
    def rotate(h: tuple, c, s, angle) -> tuple:
        return h[0] + angle, h[1] * c - h[2] * s, h[2] * c + h[1] * s

    def move(self, x, y, h: tuple, rate: int, t):
        """Fly ``t`` s at turn rate ``rate``·ω from ``(x, y)`` on heading ``h``: the chord
        ``2r·sin(ωt/2)`` along the mean heading ``h + rate·ωt/2``."""
        if rate == 0:
            d = self.V * (iv.mpf(t) if isinstance(t, float) else t)
            return x + d * h[2], y + d * h[1], h
        half, c, s = self.half_cs(t)
        if rate < 0:
            half, s = -half, -s
        mean = self.rotate(h, c, s, half)
        chord = self.R2 * (s if rate > 0 else -s)
        return x + chord * mean[2], y + chord * mean[1], self.rotate(mean, c, s, half)

    def reference(self, t: float):
        i = 0
        while i + 1 < len(self.pieces) and self.pieces[i + 1][0] <= t:
            i += 1
        t0, rate, x, y, h = self.pieces[i]
        return self.move(x, y, h, rate, iv.mpf(t) - iv.mpf(t0))

    def rate_at(self, t0: float, t1: float) -> int:
        """The largest |rate| of the reference over ``[t0, t1]``."""
        out = 0
        for i, (ts, rate, *_rest) in enumerate(self.pieces):
            te = self.pieces[i + 1][0] if i + 1 < len(self.pieces) else float("inf")
            if ts <= t1 and te >= t0:
                out = max(out, abs(rate))
        return out

    def period(self, x, y, h: tuple, s: int, tt, tau):
        """``tau`` into a period commanded ``(s, tt)``."""
        if s == 0:
            return self.move(x, y, h, 0, tau)
        if not _less(iv.mpf(tt), iv.mpf(tau)):
            return self.move(x, y, h, s, tau)
        x, y, h = self.move(x, y, h, s, tt)
        return self.move(x, y, h, 0, iv.mpf(tau) - tt)

    def angle(self, a):
        """``a`` in (−π, π], the multiple of 2π certain."""
        k = int(round(float(a.mid) / (2 * float(self.PI.mid))))
        r = a - 2 * k * self.PI
        if not (_less(-self.PI, r) and _less(r, self.PI)):
            raise Undecided(f"angle {a} too near ±π")
        return r

    def cost(self, x, y, h: tuple, s: int, tt: float, r) -> object:
        dt = self.tr.dt
        x1, y1, h1 = self.period(x, y, h, s, tt, dt)
        d = self.angle(r[5][0] - h1[0])
        mag = abs(d)
        if _less(mag, self.TINY):
            x2, y2, h2 = self.move(x1, y1, h1, 0, dt)
        else:
            turn = mag / self.W
            if not _less(turn, self.DT):
                turn = dt
            x2, y2, h2 = self.period(x1, y1, h1, 1 if _less(self.ZERO, d) else -1, turn, dt)
        e = self.angle(h2[0] - r[5][0])
        g = self.tr.gain  # 1 flown; another value a seeded bug aiming g times as far
        ax, ay = (r[0], r[1]) if g == 1.0 else (x + g * (r[0] - x), y + g * (r[1] - y))
        bx, by = (r[3], r[4]) if g == 1.0 else (x + g * (r[3] - x), y + g * (r[4] - y))
        p, q, u, w = x1 - ax, y1 - ay, x2 - bx, y2 - by
        return p * p + q * q + u * u + w * w + self.LAM * e * e

    def choose(self, x, y, h: tuple, r) -> tuple[int, float]:
        tr = self.tr
        dt, grid = tr.dt, tr.grid
        off = (x - r[0]) * r[2][1] - (y - r[1]) * r[2][2]
        if (_less(abs(self.angle(h[0] - r[2][0])), iv.mpf(1e-5))
                and _less(abs(self.angle(r[5][0] - r[2][0])), iv.mpf(1e-12))
                and _less(abs(off), iv.mpf(0.05))):
            return 0, 0.0
        cmd = (0, 0.0)
        least = self.cost(x, y, h, 0, 0.0, r)
        for s in (-1, 1):
            cands = [(dt * q / grid, self.cost(x, y, h, s, dt * q / grid, r))
                     for q in range(1, grid + 1)]
            g_t, g_c = cands[0]
            for tq, cq in cands[1:]:
                if _less(cq, g_c):
                    g_t, g_c = tq, cq
            lo, hi = max(0.0, g_t - dt / grid), min(dt, g_t + dt / grid)
            phi = 0.6180339887498949
            a, b = hi - phi * (hi - lo), lo + phi * (hi - lo)
            fa, fb = self.cost(x, y, h, s, a, r), self.cost(x, y, h, s, b, r)
            for _ in range(16):
                if _less(fa, fb):
                    hi, b, fb = b, a, fa
                    a = hi - phi * (hi - lo)
                    fa = self.cost(x, y, h, s, a, r)
                else:
                    lo, a, fa = a, b, fb
                    b = lo + phi * (hi - lo)
                    fb = self.cost(x, y, h, s, b, r)
            for tq, cq in ((a, fa), (b, fb), (g_t, g_c)):
                if _less(cq, least):
                    least, cmd = cq, (s, tq)
        return cmd


def fly_route(tr: Tracker, profile: Profile, checkpoints: tuple[int, ...] = (),
              start: tuple | None = None) -> tuple[float, list[tuple]]:
    """As :func:`tube_flight_arb.fly_route`: the bound (m) on the distance to the reference
    at every instant, and ``(state, bound so far)`` at the decision instants (indices)
    ``checkpoints``."""
    old = iv.prec
    iv.prec = _PREC
    try:
        m = _Model(tr, profile)
        dt = tr.dt
        if start is None:
            k, (x, y, h) = 0, m.reference(0.0)  # h: (heading, cos, sin)
        else:
            k, x, y, h = start
        want = set(checkpoints)
        out: list[tuple] = []
        bound = 0.0
        while (k + 2) * dt <= m.end + 1e-9:
            if k in want:
                out.append(((k, x, y, h), bound + _JOIN_M))
            t = k * dt
            r = m.reference(t + dt) + m.reference(t + 2 * dt)
            s, tt = m.choose(x, y, h, r)
            # both straight all period: the error is linear in time, its ends bound it
            n = 1 if s == 0 and m.rate_at(t, t + dt) == 0 else _SUB
            sub = dt / n
            ends = []
            for j in range(n + 1):
                xf, yf, _ = m.period(x, y, h, s, tt, sub * j)
                xr, yr, _ = m.reference(t + sub * j)
                ends.append(_up(iv.sqrt((xf - xr) ** 2 + (yf - yr) ** 2)))
            for j in range(n):
                a0, a1 = sub * j, sub * (j + 1)
                own = 0 if s == 0 or tt <= a0 else 1
                curv = tr.v * tr.w * (own + m.rate_at(t + a0, t + a1))
                bound = max(bound, max(ends[j], ends[j + 1]) + curv * sub * sub / 8.0)
            x, y, h = m.period(x, y, h, s, tt, dt)
            k += 1
        if k in want:
            out.append(((k, x, y, h), bound + _JOIN_M))
        return bound + _JOIN_M, out
    finally:
        iv.prec = old
