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
"""

from __future__ import annotations

from dataclasses import dataclass

from aamverify.airspace import DIRECTIONS
from aamverify.separation.shapes import Shape

__all__ = ["NEIGHBOUR", "Pair", "Relation", "same_phase_pairs"]

#: B's cell relative to A's (axial): one step North.
NEIGHBOUR = DIRECTIONS[0]


@dataclass(frozen=True)
class Relation:
    """A pair relation: ``offset`` is B's phase minus A's (m of path; 0: same phase) and
    ``rules`` whether the cell and edge rules of exclusive schedules are imposed (a mutant
    drops them)."""

    name: str
    offset: float = 0.0
    rules: bool = True


def _add(a: tuple[int, int], b: tuple[int, int], k: int = 1) -> tuple[int, int]:
    return a[0] + k * b[0], a[1] + k * b[1]


def slot_cells(shape: Shape, cell: tuple[int, int]) -> tuple[tuple[int, int] | None, ...]:
    """The cells of the previous, current and next slots (``None``: not in the schedule)."""
    prev = None if shape.din is None else _add(cell, DIRECTIONS[shape.din], -1)
    nxt = None if shape.dout is None else _add(cell, DIRECTIONS[shape.dout])
    return prev, cell, nxt


def allowed(a: Shape, b: Shape, rel: Relation) -> bool:
    """Whether A (at the origin cell) and B (in the cell North of it), at aligned slots, can be
    in these shapes at once under the cell and edge rules."""
    if not rel.rules:
        return True
    ca = slot_cells(a, (0, 0))
    cb = slot_cells(b, NEIGHBOUR)
    for k in range(3):  # same slot, same cell
        if ca[k] is not None and ca[k] == cb[k]:
            return False
    # opposite crossings of one edge at one instant: leaving (slot 0 -> 1) or entering (-1 -> 0)
    if ca[2] == cb[1] and cb[2] == ca[1]:
        return False
    return not (ca[0] == cb[1] and cb[0] == ca[1])


@dataclass(frozen=True)
class Pair:
    """One case of the lemma: A's and B's shapes and the phases ``[lo, hi]`` (of A) at which
    both are present."""

    a: Shape
    b: Shape
    lo: float
    hi: float


def same_phase_pairs(shapes: tuple[Shape, ...], rel: Relation) -> list[Pair]:
    """Every allowed neighbour pair of ``rel``: B's phase is A's plus ``rel.offset``."""
    out = []
    for a in shapes:
        for b in shapes:
            lo = max(a.lo, b.lo - rel.offset)
            hi = min(a.hi, b.hi - rel.offset)
            if lo <= hi and allowed(a, b, rel):
                out.append(Pair(a, b, lo, hi))
    return out
