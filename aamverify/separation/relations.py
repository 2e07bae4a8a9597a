"""The pair relations that exclusive schedules allow (docs/separation.md, "Relations").

Two aircraft present at the same instant are each in the window of one cell of their schedule
(the half cell time before and after its centroid time: the hold of the discrete models, R1 of
``docs/protocols/collaborative.md``). The discrete proofs give, for aircraft whose centroid
times are aligned (the *same-phase* relation: every ``strategic_u`` and ``collab_u`` aircraft,
and ``collab_rec``'s regulars):

- *cells*: in each slot the two hold distinct cells (``check_plan``'s ``shared-cell``; the
  Collaborative exclusivity, W-res);
- *edges*: they never cross one edge in opposite directions at one instant (``swap``; W-edge).

So a pair is: A in cell X (the origin) with shape (in, out), B in a cell at hex distance ≥ 1,
the same phase, and the cells of their previous, current and next slots satisfying the two
rules. By the lattice's rotations a neighbour pair is, without loss, B's cell North of A's.
Schedules exclusive at one phase and flown at another (a departure delay) can also put B in
A's own cell (A entering the cell a late B has not left): those pairs are enumerated too, and
the rules exclude them wherever the flown phase is the ruled one.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from aamverify.airspace import DIRECTIONS
from aamverify.separation.shapes import Shape, rotated

__all__ = ["NEIGHBOUR", "Pair", "Relation", "intruder_offsets", "mirror", "same_phase_pairs"]

#: B's cell relative to A's (axial): one step North.
NEIGHBOUR = DIRECTIONS[0]


@dataclass(frozen=True)
class Relation:
    """A pair relation: ``offset`` is B's phase minus A's as flown (m of path; 0: same phase),
    ``rules`` whether the cell and edge rules of exclusive schedules are imposed (a mutant
    drops them), ``ruled_at`` the offset the schedules were exclusive at (``None``: the flown
    one; a mutant flies a schedule exclusive at 0 with another offset)."""

    name: str
    offset: float = 0.0
    rules: bool = True
    ruled_at: float | None = None


def _add(a: tuple[int, int], b: tuple[int, int], k: int = 1) -> tuple[int, int]:
    return a[0] + k * b[0], a[1] + k * b[1]


def slot_cells(shape: Shape, cell: tuple[int, int]) -> tuple[tuple[int, int] | None, ...]:
    """The cells of the previous, current and next slots (``None``: not in the schedule)."""
    prev = None if shape.din is None else _add(cell, DIRECTIONS[shape.din], -1)
    nxt = None if shape.dout is None else _add(cell, DIRECTIONS[shape.dout])
    return prev, cell, nxt


def allowed(a: Shape, b: Shape, rel: Relation, spacing: float = 4000.0, north: int = 1) -> bool:
    """Whether A (at the origin cell) and B (in the cell North of it, or with ``north`` 0 in
    A's own cell; its phase ``rel.offset`` metres after A's) can be in these shapes at once
    under the cell and edge rules, applied at the ruled phase ``rel.ruled_at``.

    With B's phase ``δ`` after A's, A's slot-k window and B's slot-l window (each ``S`` long)
    share an interior iff ``δ ∈ (2(l−k−1)·S/2, 2(l−k+1)·S/2)``: a shared cell there is
    excluded. Ruled a whole number ``m`` of slots apart, A's slot k and B's slot ``k + m``
    are one slot, so two of their slot changes are one instant: opposite crossings of one edge
    there are excluded (W-edge, ``swap``)."""
    if not rel.rules:
        return True
    ca = slot_cells(a, (0, 0))
    cb = slot_cells(b, NEIGHBOUR if north else (0, 0))
    h = spacing / 2
    delta = rel.offset if rel.ruled_at is None else rel.ruled_at
    for k in range(3):
        for j in range(3):
            if ca[k] is not None and ca[k] == cb[j]:
                lo, hi = 2 * (j - k - 1) * h, 2 * (j - k + 1) * h
                if lo < delta < hi:
                    return False
    m = round(delta / spacing)
    if abs(delta - m * spacing) > 1e-9 * spacing:
        return True
    # ruled m whole slots apart (A's slot k with B's k + m): no opposite crossings of one edge
    # at one slot change (A from ca[k] to ca[k+1] while B goes the other way)
    for k in range(2):
        j = k + m
        if 0 <= j <= 1:
            p, q, u, w = ca[k], ca[k + 1], cb[j], cb[j + 1]
            if None not in (p, q, u, w) and p == w and q == u:
                return False
    return True


def intruder_offsets(cell_time_s: float, speed_mps: float, appear_s: float, wait_s: float,
                     horizon_cells: int) -> tuple[float, ...]:
    """B's phase after A's (m) for an intruder against a regular, every way round: the
    intruder's centroid times are an attempt time ``appear + k·wait`` plus whole cell times
    (flight.schedules), the regulars' whole cell times; its attempts stop within the horizon
    (R9), so ``k·wait ≤ H·T``. Each phase φ gives ``±φ·v`` and ``±(φ − T)·v``."""
    out: set[float] = set()
    k = 0
    while k * wait_s <= horizon_cells * cell_time_s:
        phi = math.fmod(appear_s + k * wait_s, cell_time_s) * speed_mps
        out |= {phi, -phi, phi - cell_time_s * speed_mps, cell_time_s * speed_mps - phi}
        k += 1
        if wait_s <= 0:
            break
    return tuple(sorted(out))


@dataclass(frozen=True)
class Pair:
    """One case of the lemma: A's and B's shapes, the phases ``[lo, hi]`` (of A) at which
    both are present, and B's cell: ``north`` 1 the cell North of A's, 0 A's own."""

    a: Shape
    b: Shape
    lo: float
    hi: float
    north: int = 1


def same_phase_pairs(shapes: tuple[Shape, ...], rel: Relation,
                     spacing: float = 4000.0) -> list[Pair]:
    """Every allowed pair of ``rel`` with B in the cell North of A's or in A's own: B's phase
    is A's plus ``rel.offset``."""
    out = []
    for north in (1, 0):
        for a in shapes:
            for b in shapes:
                lo, hi = _present(a, b, rel.offset)
                if lo <= hi and allowed(a, b, rel, spacing, north):
                    out.append(Pair(a, b, lo, hi, north))
    return out


def mirror(pair: Pair, offset: float, ends: dict[tuple[int | None, int | None], Shape]
           ) -> tuple[Pair, float]:
    """The same case seen from B: B at the origin and A a phase ``offset`` before it. With B
    North of A, A is South of B, so the half-turn about B's centroid puts A North again:
    ``(rot b, rot a, −δ)``; in one cell, ``(b, a, −δ)``. The distance at A's phase ``s`` is the
    new pair's at ``s + δ`` (up to :func:`~aamverify.separation.shapes.rotation_slack`), and its
    phases are the old ones shifted by δ."""
    if pair.north:
        a, b = ends[rotated(pair.b.din, pair.b.dout)], ends[rotated(pair.a.din, pair.a.dout)]
    else:
        a, b = pair.b, pair.a
    back = -offset
    return Pair(a, b, *_present(a, b, back), pair.north), back


def _present(a: Shape, b: Shape, offset: float) -> tuple[float, float]:
    """A's phases ``[lo, hi]`` at which both are present, B ``offset`` metres after A
    (``lo > hi``: never)."""
    return max(a.lo, b.lo - offset), min(a.hi, b.hi - offset)
