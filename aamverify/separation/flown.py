"""The pair windows a set's schedules actually fly (docs/separation.md, "Where the proof
meets the falsifier").

The lemma (:mod:`relations`) covers every pair that exclusive schedules *allow*; a set's
schedules fly a subset of them. A flown pair is the lemma's case as a schedule pair gives it:
A's shape in one cell window, B's shape in a window of the same or a neighbouring cell, B's
cell rotated North of A's (the lemma's normal form), and ``m``, how many slots B's window is
planned before A's (the ruled offset ``m·S``). Knowing which scenario flies a pair turns the
lemma's least-distance witness into a flight that can be flown and measured. The proof itself
never narrows to flown pairs: its bound holds for any exclusive schedules.
"""

from __future__ import annotations

import math
from collections.abc import Iterator, Sequence

import numpy as np

from aamverify.flight.cells import CellSchedule, _track
from aamverify.separation.relations import Relation
from aamverify.separation.shapes import shape_name

__all__ = ["FlownPair", "flown_key", "keep_first", "pair_of", "window_pairs"]

#: ``(A's shape, B's shape, north, m)``: shapes by name (``din>dout``), ``north`` 1 for B's
#: cell North of A's, 0 for A's own, ``m`` B's window planned ``m`` slots before A's.
FlownPair = tuple[str, str, int, int]


def _direction(dx: float, dy: float) -> int:
    """The lattice direction (60° units clockwise from North) of a centroid step."""
    q = math.degrees(_track(dx, dy)) / 60.0
    k = round(q)
    if abs(q - k) > 1e-6:
        raise ValueError(f"step of track {60 * q:.3f} degrees: not a lattice direction")
    return k % 6


def _windows(centroids: np.ndarray, s: CellSchedule) -> list[tuple[int, float, int | None,
                                                                 int | None]]:
    """Each cell window of a schedule: ``(cell, centroid time, din, dout)``."""
    c = s.cells
    out = []
    for k, cell in enumerate(c):
        din = None if k == 0 else _direction(*(centroids[cell] - centroids[c[k - 1]]))
        dout = None if k == len(c) - 1 else _direction(*(centroids[c[k + 1]] - centroids[cell]))
        out.append((cell, s.times[k], din, dout))
    return out


def _name(din: int | None, dout: int | None, turn: int) -> str:
    """The shape's name with the lattice turned back by ``turn`` directions."""
    def back(d: int | None) -> int | None:
        return None if d is None else (d - turn) % 6
    return shape_name(back(din), back(dout))


def flown_key(a: str, b: str, north: int, rel: Relation, spacing: float) -> FlownPair:
    """The flown pair a lemma case (A's and B's shape names, B's cell) of ``rel`` stands
    for: its ruled offset in whole slots."""
    ruled = rel.offset if rel.ruled_at is None else rel.ruled_at
    return a, b, north, round(ruled / spacing)


def pair_of(a: tuple, b: tuple, centroids: np.ndarray, spacing: float, cell_time_s: float
            ) -> FlownPair | None:
    """The flown pair of A's window ``a`` and B's window ``b`` (:func:`_windows` rows), None
    when their cells are neither one nor neighbours, or their centroid times are not a whole
    number of slots apart (not the same-phase relation: ``collab_rec``'s intruder)."""
    (ca, ta, ai, ao), (cb, tb, bi, bo) = a, b
    q = (ta - tb) / cell_time_s
    m = round(q)
    if abs(q - m) > 1e-6:
        return None
    dx, dy = centroids[cb] - centroids[ca]
    dist = math.hypot(dx, dy)
    if dist < 1e-6 * spacing:
        return _name(ai, ao, 0), _name(bi, bo, 0), 0, m
    if abs(dist - spacing) > 1e-6 * spacing:
        return None
    r = _direction(dx, dy)  # rotate B's cell to North
    return _name(ai, ao, r), _name(bi, bo, r), 1, m


def window_pairs(centroids: np.ndarray, schedules: Sequence[CellSchedule], spacing: float,
                 cell_time_s: float, max_slots: int) -> Iterator[tuple[FlownPair, int, int]]:
    """Every flown pair of one scenario's schedules with ``|m| ≤ max_slots``, with the
    aircraft that fly it as A and B (both orders). The windows are screened in numpy (one
    cell or neighbours, times within the slots); :func:`pair_of` names the few that pass."""
    rows = [(i, w) for i, s in enumerate(schedules) if s.appears and len(s.cells) > 1
            for w in _windows(centroids, s)]
    if not rows:
        return
    who = np.array([i for i, _ in rows])
    xy = centroids[[w[0] for _, w in rows]]
    t = np.array([w[1] for _, w in rows])
    near = np.hypot(*(xy[:, None, :] - xy[None, :, :]).transpose(2, 0, 1)) < spacing * 1.01
    close = np.abs(t[:, None] - t[None, :]) <= (max_slots + 0.5) * cell_time_s
    for ka, kb in zip(*np.nonzero(near & close & (who[:, None] != who[None, :])), strict=True):
        p = pair_of(rows[ka][1], rows[kb][1], centroids, spacing, cell_time_s)
        if p is not None:
            yield p, int(who[ka]), int(who[kb])


def keep_first(into: dict[FlownPair, tuple[int, int, int]], pair: FlownPair,
               where: tuple[int, int, int]) -> None:
    """Record ``where`` (scenario, A, B) for ``pair`` unless a lower scenario flies it."""
    if pair not in into or where[0] < into[pair][0]:
        into[pair] = where
