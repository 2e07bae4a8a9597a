"""The local shapes of the cell methods' reference paths (docs/separation.md, "Shapes").

Within the window of one cell (the half cell time before and after its centroid time) the
reference path of :mod:`aamverify.flight.cells` is fixed by two lattice directions: the direction
it came in on and the one it leaves on (``None``: it appears at, or leaves from, the centroid).
Time is measured as flown path length ``s`` (m) from the centroid time, ``s ∈ [−S/2, S/2]``
(``s = v·τ``, the speed is constant), the cell's centroid at the origin. A shape is a list of
pieces, each a straight line ``p = u·s`` on a centroid-to-centroid line or a circular arc of
radius ``R = v/ω`` (the three-arc equal-length corner of :func:`aamverify.flight.cells.corner`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from fractions import Fraction

import mpmath

from aamverify.flight.cells import corner

__all__ = ["DIRS", "Geometry", "Piece", "Shape", "all_shapes", "geometry_of", "point",
           "by_ends", "rotated", "rotation_slack", "shape_name"]

#: Lattice directions, clockwise from North: index k is track 60°·k. Exact unit vectors are
#: ``(a + b·√3, c + d·√3)`` with the rational pairs below (x East, y North).
DIRS: tuple[tuple[tuple[Fraction, Fraction], tuple[Fraction, Fraction]], ...] = tuple(
    ((Fraction(0), Fraction(bx, 2)), (Fraction(cy, 2), Fraction(0)))
    for bx, cy in ((0, 2), (1, 1), (1, -1), (0, -2), (-1, -1), (-1, 1)))


def unit(k: int) -> tuple[float, float]:
    """Float unit vector of direction ``k``."""
    a = math.radians(60.0 * k)
    return math.sin(a), math.cos(a)


@dataclass(frozen=True)
class Geometry:
    """What the shapes depend on: cell spacing ``S`` (m), turn radius ``R`` (m), and how far past
    the destination centroid a leaving aircraft may still be present (``tail``, m)."""

    spacing: float
    radius: float
    tail: float


def geometry_of(spacing_m: float, speed_mps: float, turn_rate_rad_s: float,
                decision_period_s: float) -> Geometry:
    """The geometry of a model: an arriving aircraft is taken away at the first decision
    instant within ``v·Δt`` of its centroid (:mod:`aamverify.flight.kinematics`), so it is
    present at most two periods' flight past it on the reference (``tail = 2·v·Δt``)."""
    return Geometry(spacing_m, speed_mps / turn_rate_rad_s, 2.0 * speed_mps * decision_period_s)


@dataclass(frozen=True)
class Piece:
    """Part of a shape over ``s ∈ [s0, s1]``. ``kind == "line"``: ``p = u·s`` with ``u`` the
    direction ``dir``. ``kind == "arc"``: from ``(x0, y0)`` at track ``psi0`` turning ``turn``
    (+1 clockwise, −1 counter-clockwise) at radius ``R``."""

    kind: str
    s0: float
    s1: float
    dir: int = 0
    x0: float = 0.0
    y0: float = 0.0
    psi0: float = 0.0
    turn: int = 0


@dataclass(frozen=True)
class Shape:
    """The reference in one cell window: in-direction ``din`` (the track it arrives on; ``None``
    at its origin) and out-direction ``dout`` (``None`` at its destination or where it leaves),
    its pieces, and the phases ``[lo, hi]`` at which the aircraft is present."""

    din: int | None
    dout: int | None
    pieces: tuple[Piece, ...]
    lo: float
    hi: float

    @property
    def name(self) -> str:
        return shape_name(self.din, self.dout)


def shape_name(din: int | None, dout: int | None) -> str:
    """A shape's name, ``din>dout`` (``-`` for none): how pairs name their shapes."""
    def f(d: int | None) -> str:
        return "-" if d is None else str(d)
    return f"{f(din)}>{f(dout)}"


def _arc_end(x: float, y: float, psi: float, turn: int, radius: float,
             length: float) -> tuple[float, float, float]:
    psi1 = psi + turn * length / radius
    r = radius * turn
    return x + r * (math.cos(psi) - math.cos(psi1)), y + r * (math.sin(psi1) - math.sin(psi)), psi1


def make_shape(din: int | None, dout: int | None, g: Geometry) -> Shape:
    """The shape of a cell window entered on ``din`` and left on ``dout``."""
    half = g.spacing / 2
    if din is None and dout is None:
        raise ValueError("a shape needs a way in or a way out")
    if din is None:
        assert dout is not None
        return Shape(din, dout, (Piece("line", 0.0, half, dout),), 0.0, half)
    if dout is None:
        return Shape(din, dout, (Piece("line", -half, g.tail, din),), -half, g.tail)
    k = (dout - din) % 6
    if k == 0:
        return Shape(din, dout, (Piece("line", -half, half, din),), -half, half)
    theta = math.radians(60.0 * (k if k <= 3 else 6 - k))
    sigma = 1 if k <= 3 else -1  # a reversal (k = 3) loops clockwise, as flight.cells does
    c = corner(theta, g.radius)
    a, r = c.a, g.radius
    ux, uy = unit(din)
    pieces = [Piece("line", -half, -a, din)]
    x, y, psi, s = -a * ux, -a * uy, math.radians(60.0 * din), -a
    for turn, ang in ((-sigma, c.beta), (sigma, c.theta + 2 * c.beta), (-sigma, c.beta)):
        length = r * ang
        pieces.append(Piece("arc", s, s + length, x0=x, y0=y, psi0=psi, turn=turn))
        x, y, psi = _arc_end(x, y, psi, turn, r, length)
        s += length
    pieces[-1] = Piece("arc", pieces[-1].s0, a, x0=pieces[-1].x0, y0=pieces[-1].y0,
                       psi0=pieces[-1].psi0, turn=pieces[-1].turn)
    pieces.append(Piece("line", a, half, dout))
    return Shape(din, dout, tuple(pieces), -half, half)


def all_shapes(g: Geometry) -> tuple[Shape, ...]:
    """Every shape: 6·6 through-shapes, 6 origins, 6 destinations."""
    ends: list[tuple[int | None, int | None]] = [(i, j) for i in range(6) for j in range(6)]
    ends += [(None, j) for j in range(6)] + [(i, None) for i in range(6)]
    return tuple(make_shape(i, j, g) for i, j in ends)


def point(shape: Shape, s: float, g: Geometry) -> tuple[float, float]:
    """Float position at phase ``s`` (for tests and counterexamples; the proofs do not use it)."""
    for p in shape.pieces:
        if p.s0 - 1e-9 <= s <= p.s1 + 1e-9:
            if p.kind == "line":
                ux, uy = unit(p.dir)
                return ux * s, uy * s
            x, y, _ = _arc_end(p.x0, p.y0, p.psi0, p.turn, g.radius, s - p.s0)
            return x, y
    raise ValueError(f"phase {s} outside shape {shape.name}")


def by_ends(shapes: tuple[Shape, ...]) -> dict[tuple[int | None, int | None], Shape]:
    """The shapes by their ends ``(din, dout)``."""
    return {(sh.din, sh.dout): sh for sh in shapes}


def rotated(din: int | None, dout: int | None) -> tuple[int | None, int | None]:
    """The ends of a shape turned half a turn about its centroid (a reversal still loops
    clockwise: a rotation keeps the sense of every turn, which is why it, and not a mirror,
    is a symmetry of the shapes)."""
    def turn(d: int | None) -> int | None:
        return None if d is None else (d + 3) % 6
    return turn(din), turn(dout)


def rotation_slack(shapes: tuple[Shape, ...], g: Geometry) -> float:
    """An upper bound (m) on how far any point of a shape's half-turn image lies from the same
    phase of the shape built for the rotated ends (:func:`make_shape` works in floats in each
    frame, so the two agree to rounding). Lines are exact (``DIRS[k + 3] = −DIRS[k]``, the
    same phases); on an arc from ``(x0, y0)`` at track ``ψ0`` each coordinate moves by at most
    the start's offset plus ``2R·|e|`` for a start-track error ``e``, so the distance by at most
    ``|Δx0| + |Δy0| + 4R·|e|`` (50-digit mpmath, rounded up). Raises ValueError when a shape's
    rotated ends build pieces of another kind or phase: then it is no symmetry."""
    ends = by_ends(shapes)
    worst = mpmath.mpf(0)
    with mpmath.workdps(50):
        for sh in shapes:
            img = ends.get(rotated(sh.din, sh.dout))
            if img is None or len(img.pieces) != len(sh.pieces) or (img.lo, img.hi) != (
                    sh.lo, sh.hi):
                raise ValueError(f"shape {sh.name}: no half-turn image among the shapes")
            for p, q in zip(sh.pieces, img.pieces, strict=True):
                if (p.kind, p.s0, p.s1, p.turn) != (q.kind, q.s0, q.s1, q.turn):
                    raise ValueError(f"shape {sh.name}: its image's pieces differ")
                if p.kind == "line":
                    if q.dir != (p.dir + 3) % 6:
                        raise ValueError(f"shape {sh.name}: its image's line differs")
                    continue
                e = mpmath.mpf(q.psi0) - mpmath.mpf(p.psi0) - mpmath.pi
                e -= 2 * mpmath.pi * mpmath.nint(e / (2 * mpmath.pi))
                bound = (abs(mpmath.mpf(q.x0) + mpmath.mpf(p.x0))
                         + abs(mpmath.mpf(q.y0) + mpmath.mpf(p.y0))
                         + 4 * mpmath.mpf(g.radius) * abs(e))
                worst = max(worst, bound)
        return float(worst * (1 + mpmath.mpf("1e-6")) + mpmath.mpf("1e-15"))
