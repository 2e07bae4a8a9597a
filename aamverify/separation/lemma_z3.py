"""The geometric lemma decided by Z3 over the reals (nonlinear real arithmetic).

Encoding: the phase ``s`` is a real and positions are in scaled coordinates
``(X, Y) = (x/√3, y)`` (the distance² is ``3ΔX² + ΔY²``), so every straight piece ``p = u·s``
is exact with rational coefficients (no algebraic number for nlsat). An arc piece is cut into
sub-arcs of path length at most ``h``; each sub-arc lies in the disc of radius ``h/2`` about its
middle point (a chord is no longer than its arc), the centre computed with mpmath at 50 digits
and rounded to the millimetre, the radius enlarged to cover the rounding. Per phase slab (A's and
B's pieces or sub-arcs fixed) the formula "some point of each is closer than D" is
``3ΔX(s)² + ΔY(s)² < (D + ρ_A + ρ_B)²`` with ``s`` in the slab: UNSAT on every slab proves the
pair at least D apart. A SAT answer is checked at its phase on the exact pieces (mpmath); if
the pieces themselves are closer than D it is a counterexample, else the discs were too coarse
and the slab is cut finer (``h`` halved, down to ``h_min``; then UNKNOWN).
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
    """The disc holding a sub-arc, in the scaled coordinates ``(X, Y) = (x/√3, y)``: its
    centre ``(x_c/√3, y_c)`` rounded to the millimetre (an error of at most
    √(3·0.5² + 0.5²) = 1 mm in the plane), the radius enlarged by 2 mm and rounded up to the
    millimetre."""
    cx, cy = _arc_point(p, g.radius, (mpmath.mpf(a) + mpmath.mpf(b)) / 2)
    qx, qy = (Fraction(int(mpmath.nint(c * 1000)), 1000) for c in (cx / mpmath.sqrt(3), cy))
    rho = Fraction(math.ceil((Fraction(b) - Fraction(a)) / 2 * 1000) + 2, 1000)
    return qx, qy, rho


def _position(p: Piece, g: Geometry, a: float, b: float, s: z3.ArithRef
              ) -> tuple[z3.ArithRef, z3.ArithRef, Fraction]:
    """The scaled position of a piece on ``[a, b]`` at phase ``s`` as ``(X, Y, ρ)``: on a line
    the exact point (``X = (u_x/√3)·s``, rational since ``u_x`` is 0 or ±√3/2) and ρ = 0; on
    an arc the centre of the disc holding the sub-arc and its radius ρ."""
    if p.kind == "line":
        (xr, xs), (yr, ys) = DIRS[p.dir]
        assert xr == 0 and ys == 0
        return _q(xs) * s, _q(yr) * s, Fraction(0)
    qx, qy, rho = _disc(p, g, a, b)
    return _q(qx), _q(qy), rho


def _cases(pair: Pair, g: Geometry, offset: float, d: float, h: float,
           s: z3.ArithRef) -> list[tuple[z3.BoolRef, float, float]]:
    """One formula per phase slab (A's and B's pieces, or sub-arcs, fixed): some point of A's
    piece (or disc) and some point of B's are closer than ``d`` at one phase. Two discs of radii
    ρ_A, ρ_B about points c_A, c_B hold points closer than d iff ``|c_A − c_B| < d + ρ_A + ρ_B``
    (so no variable but ``s`` is needed: a univariate polynomial, or a ground formula)."""
    cases = []
    by = _q(g.spacing * pair.north)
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
                    x1, y1, r1 = _position(pa, g, a0, a1, s)
                    x2, y2, r2 = _position(pb, g, b0, b1, s + _q(offset))
                    reach = _q(Fraction(d) + r1 + r2)
                    cases.append((z3.And(  # the slab rounded outward to 1/1024 m
                        s >= _q(Fraction(math.floor(lo2 * 1024), 1024)),
                        s <= _q(Fraction(math.ceil(hi2 * 1024), 1024)),
                        3 * (x1 - x2) ** 2 + (y1 - y2 - by) ** 2 < reach * reach),
                        lo2, hi2))
    return cases


def decide_pair(pair: Pair, g: Geometry, d: float, offset: float = 0.0, h: float = 400.0,
                h_min: float = 6.25, timeout_ms: int = 20000) -> PairAnswer:
    """Whether A (cell at the origin) and B (the cell North of it, or A's own: ``pair.north``;
    phase ``s + offset``) are at least ``d`` apart at every phase of ``pair``."""
    s = z3.Real("s")
    solver = z3.SolverFor("QF_NRA")
    solver.set("timeout", timeout_ms)
    todo = [(c, h) for c in _cases(pair, g, offset, d, h, s)]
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
        sub = Pair(pair.a, pair.b, lo, hi, pair.north)
        todo += [(c, hc / 2) for c in _cases(sub, g, offset, d, hc / 2, s)]
    return PairAnswer("PROVED")


def exact_distance(pair: Pair, g: Geometry, s: float, offset: float = 0.0) -> float:
    """Distance of the exact pieces at phase ``s`` (mpmath)."""
    def at(shape, t: float):
        t = min(max(t, shape.lo), shape.hi)  # a model of the outward-rounded slab
        for p in shape.pieces:
            if p.s0 <= t <= p.s1:
                return exact_point(p, g, t)
        raise ValueError(f"phase {t} outside {shape.name}")
    xa, ya = at(pair.a, s)
    xb, yb = at(pair.b, s + offset)
    return float(mpmath.sqrt((xa - xb) ** 2 + (ya - yb - g.spacing * pair.north) ** 2))


def contained(shape: Shape, g: Geometry, rho: float, h: float = 100.0) -> bool:
    """Whether every point of ``shape`` is within ``rho`` of its centroid: per slab (a line, or
    a sub-arc's disc) ``|p(s)| + ρ_p > ρ`` must be UNSAT."""
    s = z3.Real("s")
    for p in shape.pieces:
        for a, b in _cuts(p, shape.lo, shape.hi, h):
            px, py, rc = _position(p, g, a, b, s)
            if rc > Fraction(rho):
                return False
            solver = z3.SolverFor("QF_NRA")
            solver.add(s >= _q(a), s <= _q(b),
                       3 * px * px + py * py > _q(Fraction(rho) - rc) ** 2)
            if solver.check() != z3.unsat:
                return False
    return True


def decide_offsets(a: Shape, b: Shape, g: Geometry, d: float, offsets: list[float],
                   h: float = 400.0, h_min: float = 6.25, timeout_ms: int = 20000,
                   north: int = 1) -> PairAnswer:
    """Whether A (cell at the origin) and B (the cell North of it, or A's own with ``north``
    0; phase ``s + δ``) are at
    least ``d`` apart at every phase both are present, for every offset δ of ``offsets`` (the
    ones the rules allow for this pair): one formula per pair of slabs, δ a variable equal to
    one of the offsets that reach the slabs (the case split is Z3's)."""
    s, delta = z3.Real("s"), z3.Real("delta")
    by = _q(g.spacing * north)
    solver = z3.SolverFor("QF_NRA")
    solver.set("timeout", timeout_ms)
    todo: list[tuple[Piece, float, float, Piece, float, float, float]] = []
    for pa in a.pieces:
        for pb in b.pieces:
            todo.append((pa, max(pa.s0, a.lo), min(pa.s1, a.hi),
                         pb, max(pb.s0, b.lo), min(pb.s1, b.hi), h))
    while todo:
        pa, a0, a1, pb, b0, b1, hc = todo.pop()
        if a0 > a1 or b0 > b1:
            continue
        for c0, c1 in _cuts(pa, a0, a1, hc):
            for e0, e1 in _cuts(pb, b0, b1, hc):
                near = [o for o in offsets if e0 - c1 <= o <= e1 - c0]
                if not near:
                    continue
                x1, y1, r1 = _position(pa, g, c0, c1, s)
                x2, y2, r2 = _position(pb, g, e0, e1, s + delta)
                reach = _q(Fraction(d) + r1 + r2)
                solver.push()
                solver.add(s >= _q(Fraction(math.floor(c0 * 1024), 1024)),
                           s <= _q(Fraction(math.ceil(c1 * 1024), 1024)),
                           s + delta >= _q(Fraction(math.floor(e0 * 1024), 1024)),
                           s + delta <= _q(Fraction(math.ceil(e1 * 1024), 1024)),
                           z3.Or([delta == _q(o) for o in near]),
                           3 * (x1 - x2) ** 2 + (y1 - y2 - by) ** 2 < reach * reach)
                res = solver.check()
                model = solver.model() if res == z3.sat else None
                solver.pop()
                if res == z3.unsat:
                    continue
                if model is None:
                    return PairAnswer("UNKNOWN")
                sv = model.eval(s, model_completion=True)
                dv = model.eval(delta, model_completion=True)
                sf = float(sv.as_fraction()) if z3.is_rational_value(sv) else float(
                    sv.approx(20).as_fraction())
                df = float(dv.as_fraction())
                dist = exact_distance(Pair(a, b, a.lo, a.hi, north), g, sf, df)
                if dist < d:
                    return PairAnswer("COUNTEREXAMPLE", sf, dist)
                if hc / 2 < h_min or (pa.kind == "line" and pb.kind == "line"):
                    return PairAnswer("UNKNOWN", sf, dist)
                todo.append((pa, c0, c1, pb, e0, e1, hc / 2))
    return PairAnswer("PROVED")
