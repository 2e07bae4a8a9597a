"""The geometric lemma decided by Z3 over the reals (nonlinear real arithmetic).

Encoding: the phase ``s`` is a real; √3 is a real ``r3`` with ``r3² = 3, r3 > 0``, so every
straight piece ``p = u·s`` is exact. An arc piece is cut into sub-arcs of path length at most
``h``; each sub-arc lies in the disc of radius ``h/2`` about its middle point (a chord is no
longer than its arc), whose centre is computed with mpmath at 50 digits and taken as a rational,
the radius enlarged by 10⁻⁹ m. The case "A and B closer than D" is the disjunction, over the
phase slabs where A's and B's pieces are fixed, of those constraints with
``|p_A − p_B|² < D²``: UNSAT proves the pair at least D apart. A SAT answer is checked at its
phase on the exact pieces (mpmath); if the pieces themselves are closer than D it is a
counterexample, else the discs were too coarse and ``h`` is halved (down to ``h_min``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from fractions import Fraction

import mpmath
import z3

from aamverify.separation.relations import Pair
from aamverify.separation.shapes import DIRS, Geometry, Piece, Shape

__all__ = ["PairAnswer", "decide_pair"]

mpmath.mp.dps = 50


@dataclass(frozen=True)
class PairAnswer:
    """``verdict``: "PROVED" (at least ``d`` apart), "COUNTEREXAMPLE" (closer than ``d`` at
    phase ``s``, distance ``found``) or "UNKNOWN"."""

    verdict: str
    s: float | None = None
    found: float | None = None


def _q(x: float | Fraction) -> z3.RatNumRef:
    f = Fraction(x)
    return z3.RealVal(f"{f.numerator}/{f.denominator}")


def _arc_point(p: Piece, radius: float, s: mpmath.mpf) -> tuple[mpmath.mpf, mpmath.mpf]:
    r = mpmath.mpf(radius) * p.turn
    psi0 = mpmath.mpf(p.psi0)
    psi1 = psi0 + p.turn * (s - mpmath.mpf(p.s0)) / mpmath.mpf(radius)
    return (mpmath.mpf(p.x0) + r * (mpmath.cos(psi0) - mpmath.cos(psi1)),
            mpmath.mpf(p.y0) + r * (mpmath.sin(psi1) - mpmath.sin(psi0)))


def _mp(f: Fraction) -> mpmath.mpf:
    return mpmath.mpf(f.numerator) / f.denominator


def exact_point(p: Piece, g: Geometry, s: float) -> tuple[mpmath.mpf, mpmath.mpf]:
    """A piece's position at ``s`` (mpmath, 50 digits)."""
    if p.kind == "line":
        (xr, xs), (yr, ys) = DIRS[p.dir]
        m = mpmath.mpf(s)
        r3 = mpmath.sqrt(3)
        ux = _mp(xr) + _mp(xs) * r3
        uy = _mp(yr) + _mp(ys) * r3
        return ux * m, uy * m
    return _arc_point(p, g.radius, mpmath.mpf(s))


def _cuts(p: Piece, lo: float, hi: float, h: float) -> list[tuple[float, float]]:
    a, b = max(p.s0, lo), min(p.s1, hi)
    if p.kind == "line":
        return [(a, b)]
    n = max(1, int((b - a) / h) + 1)
    return [(a + (b - a) * k / n, a + (b - a) * (k + 1) / n) for k in range(n)]


def _disc(p: Piece, g: Geometry, a: float, b: float) -> tuple[Fraction, Fraction, Fraction]:
    """The disc holding a sub-arc: its centre rounded to the millimetre, the radius enlarged
    by the rounding (at most √2/2 mm) and 1 mm more, rounded up to the millimetre."""
    cx, cy = _arc_point(p, g.radius, (mpmath.mpf(a) + mpmath.mpf(b)) / 2)
    qx, qy = (Fraction(int(mpmath.nint(c * 1000)), 1000) for c in (cx, cy))
    rho = Fraction(math.ceil((Fraction(b) - Fraction(a)) / 2 * 1000) + 2, 1000)
    return qx, qy, rho


def _discs_apart(pa: Piece, pb: Piece, g: Geometry, sa: tuple[float, float],
                 sb: tuple[float, float], d: float) -> bool:
    """Two discs at least ``d`` apart, decided in exact rational arithmetic (no solver: nlsat
    takes 0.15 s for what one comparison decides): ``|c_A − c_B| ≥ d + ρ_A + ρ_B``."""
    ax, ay, ra = _disc(pa, g, *sa)
    bx, by, rb = _disc(pb, g, *sb)
    gap = Fraction(d) + ra + rb
    return (ax - bx) ** 2 + (ay - by - Fraction(g.spacing)) ** 2 >= gap * gap


def _position(p: Piece, g: Geometry, a: float, b: float, s: z3.ArithRef, r3: z3.ArithRef,
              x: z3.ArithRef, y: z3.ArithRef) -> z3.BoolRef:
    if p.kind == "line":
        (xr, xs), (yr, ys) = DIRS[p.dir]
        return z3.And(x == (_q(xr) + _q(xs) * r3) * s, y == (_q(yr) + _q(ys) * r3) * s)
    qx, qy, rho = _disc(p, g, a, b)
    return (x - _q(qx)) ** 2 + (y - _q(qy)) ** 2 <= _q(rho) ** 2


def _cases(pair: Pair, g: Geometry, offset: float, d: float, h: float,
           vars_: tuple) -> list[tuple[z3.BoolRef, float, float]]:
    """One conjunction per phase slab (A's and B's pieces, or sub-arcs, fixed)."""
    s, r3, xa, ya, xb, yb = vars_
    cases = []
    for pa in pair.a.pieces:
        for pb in pair.b.pieces:
            lo = max(pa.s0, pb.s0 - offset, pair.lo)
            hi = min(pa.s1, pb.s1 - offset, pair.hi)
            if lo > hi:
                continue
            for a0, a1 in _cuts(pa, lo, hi, h):
                for b0, b1 in _cuts(pb, a0 + offset, a1 + offset, h):
                    lo2, hi2 = max(a0, b0 - offset), min(a1, b1 - offset)
                    if lo2 > hi2:
                        continue
                    if pa.kind == "arc" and pb.kind == "arc" and _discs_apart(
                            pa, pb, g, (a0, a1), (b0, b1), d):
                        continue
                    cases.append((z3.And(  # the slab rounded outward to 1/1024 m
                        s >= _q(Fraction(math.floor(lo2 * 1024), 1024)),
                        s <= _q(Fraction(math.ceil(hi2 * 1024), 1024)),
                        _position(pa, g, a0, a1, s, r3, xa, ya),
                        _position(pb, g, b0, b1, s + _q(offset), r3, xb, yb)), lo2, hi2))
    return cases


def decide_pair(pair: Pair, g: Geometry, d: float, offset: float = 0.0, h: float = 400.0,
                h_min: float = 6.25, timeout_ms: int = 20000) -> PairAnswer:
    """Whether A (cell at the origin) and B (the cell North of it, phase ``s + offset``) are at
    least ``d`` apart at every phase of ``pair``."""
    names = ("s", "r3", "xa", "ya", "xb", "yb")
    vars_ = tuple(z3.Real(n) for n in names)
    s, r3, xa, ya, xb, yb = vars_
    solver = z3.SolverFor("QF_NRA")
    solver.set("timeout", timeout_ms)
    solver.add(r3 * r3 == 3, r3 > 0,
               (xa - xb) ** 2 + (ya - yb - _q(g.spacing)) ** 2 < _q(d) ** 2)
    todo = [(c, h) for c in _cases(pair, g, offset, d, h, vars_)]
    while todo:
        (case, lo, hi), hc = todo.pop()
        solver.push()
        solver.add(case)
        res = solver.check()
        model = solver.model() if res == z3.sat else None
        solver.pop()
        if res == z3.unsat:
            continue
        if model is None:
            return PairAnswer("UNKNOWN")
        sv = model.eval(s, model_completion=True)
        sf = float(sv.as_fraction()) if z3.is_rational_value(sv) else float(
            sv.approx(20).as_fraction())
        dist = exact_distance(pair, g, sf, offset)
        if dist < d:
            return PairAnswer("COUNTEREXAMPLE", sf, dist)
        if hc / 2 < h_min:
            return PairAnswer("UNKNOWN", sf, dist)
        sub = Pair(pair.a, pair.b, lo, hi)
        todo += [(c, hc / 2) for c in _cases(sub, g, offset, d, hc / 2, vars_)]
    return PairAnswer("PROVED")


def exact_distance(pair: Pair, g: Geometry, s: float, offset: float = 0.0) -> float:
    """Distance of the exact pieces at phase ``s`` (mpmath)."""
    def at(shape, t: float):
        for p in shape.pieces:
            if p.s0 <= t <= p.s1:
                return exact_point(p, g, t)
        raise ValueError(f"phase {t} outside {shape.name}")
    xa, ya = at(pair.a, s)
    xb, yb = at(pair.b, s + offset)
    return float(mpmath.sqrt((xa - xb) ** 2 + (ya - yb - g.spacing) ** 2))


def contained(shape: Shape, g: Geometry, rho: float, h: float = 100.0) -> bool:
    """Whether every point of ``shape`` is within ``rho`` of its centroid: a line piece by Z3
    (``|u·s| > ρ`` UNSAT on its slab), a sub-arc by its disc (``|c| + ρ_c ≤ ρ``, exact
    rationals)."""
    s, r3, x, y = (z3.Real(n) for n in ("s", "r3", "x", "y"))
    for p in shape.pieces:
        for a, b in _cuts(p, shape.lo, shape.hi, h):
            if p.kind == "arc":
                cx, cy, rc = _disc(p, g, a, b)
                if not (rc <= Fraction(rho) and cx * cx + cy * cy <= (Fraction(rho) - rc) ** 2):
                    return False
                continue
            solver = z3.SolverFor("QF_NRA")
            solver.add(r3 * r3 == 3, r3 > 0, s >= _q(a), s <= _q(b),
                       _position(p, g, a, b, s, r3, x, y), x * x + y * y > _q(rho) ** 2)
            if solver.check() != z3.unsat:
                return False
    return True
