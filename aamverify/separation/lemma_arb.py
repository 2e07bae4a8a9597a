"""The geometric lemma decided by interval branch-and-bound with arb balls (python-flint).

Shares no encoding with :mod:`aamverify.separation.lemma_z3`: no discs, no slabs, no solver.
The positions are evaluated directly from each piece's closed form with arb ball arithmetic
(outward-rounded ``sin``/``cos``, √3 as a ball). On a phase interval ``[lo, hi]`` with middle
``m`` the distance is at least ``|p_A(m) − p_B(m)| − (hi − lo)`` (each reference moves one metre
of path per metre of phase, so each is within ``(hi − lo)/2`` of its middle point; 10⁻⁹ m more
covers the pieces' joins, which the shape tests bound by 10⁻¹¹ m). An interval whose lower bound
reaches ``d`` is proved; one whose middle distance is surely below ``d`` is a counterexample;
else it is halved, down to ``min_width`` (then UNKNOWN).
"""

from __future__ import annotations

from flint import arb

from aamverify.separation.lemma_z3 import PairAnswer
from aamverify.separation.relations import Pair
from aamverify.separation.shapes import Geometry, Piece, Shape

__all__ = ["decide_pair"]

_SQRT3 = arb(3).sqrt()
_HALF = arb(1) / 2
_DIRS = ((arb(0), arb(1)), (_SQRT3 * _HALF, _HALF), (_SQRT3 * _HALF, -_HALF),
         (arb(0), arb(-1)), (-_SQRT3 * _HALF, -_HALF), (-_SQRT3 * _HALF, _HALF))
_JOIN = arb("1e-9")


def _pos(p: Piece, radius: arb, s: arb) -> tuple[arb, arb]:
    if p.kind == "line":
        ux, uy = _DIRS[p.dir]
        return ux * s, uy * s
    psi0 = arb(p.psi0)
    psi1 = psi0 + p.turn * (s - arb(p.s0)) / radius
    r = radius * p.turn
    return (arb(p.x0) + r * (psi0.cos() - psi1.cos()),
            arb(p.y0) + r * (psi1.sin() - psi0.sin()))


def _at(shape: Shape, radius: arb, s: float) -> tuple[arb, arb]:
    for p in shape.pieces:
        if p.s0 <= s <= p.s1:
            return _pos(p, radius, arb(s))
    raise ValueError(f"phase {s} outside {shape.name}")


def decide_pair(pair: Pair, g: Geometry, d: float, offset: float = 0.0,
                min_width: float = 1e-4, max_boxes: int = 200000) -> PairAnswer:
    """Whether A (cell at the origin) and B (the cell North of it, or A's own: ``pair.north``;
    phase ``s + offset``) are at least ``d`` apart at every phase of ``pair``."""
    radius = arb(g.radius)
    sy = arb(g.spacing) * pair.north
    dd = arb(d)
    todo = [(pair.lo, pair.hi)]
    boxes = 0
    while todo:
        lo, hi = todo.pop()
        boxes += 1
        if boxes > max_boxes:
            return PairAnswer("UNKNOWN", lo)
        m = 0.5 * (lo + hi)
        xa, ya = _at(pair.a, radius, m)
        xb, yb = _at(pair.b, radius, m + offset)
        dx, dy = xa - xb, ya - yb - sy
        dist = (dx * dx + dy * dy).sqrt()  # not ** 2: arb's pow of a ball holding 0 is nan
        low = dist - (arb(hi) - arb(lo)) - _JOIN
        if low > dd:
            continue
        if not dist.is_finite():
            return PairAnswer("UNKNOWN", m)
        if dist < dd:
            return PairAnswer("COUNTEREXAMPLE", m, float(dist.mid()))
        if hi - lo < min_width:
            return PairAnswer("UNKNOWN", m, float(dist.mid()))
        todo += [(lo, m), (m, hi)]
    return PairAnswer("PROVED")


def contained(shape: Shape, g: Geometry, rho: float, min_width: float = 1e-3) -> bool:
    """Whether every point of ``shape`` is within ``rho`` of its centroid (B&B as above, on
    ``|p(s)| ≤ |p(m)| + (hi − lo)/2``)."""
    radius = arb(g.radius)
    todo = [(shape.lo, shape.hi)]
    while todo:
        lo, hi = todo.pop()
        m = 0.5 * (lo + hi)
        x, y = _at(shape, radius, m)
        up = (x * x + y * y).sqrt() + (arb(hi) - arb(lo)) / 2 + _JOIN
        if up < arb(rho):
            continue
        if hi - lo < min_width:
            return False
        todo += [(lo, m), (m, hi)]
    return True
