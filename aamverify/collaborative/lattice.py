"""The lattice tables every Collaborative semantics reads: candidate next cells under the
protocol's rule, the track of each move, hex distances, the airspace, bearings.

Derived from :mod:`aamverify.airspace` (the shared lattice) for the airspace plus one ring, so
that leaving the airspace is expressible (the ``leave-lattice`` mutant). Shared data, not
shared semantics: no rule of the protocol is decided here.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cache

import numpy as np

from aamverify.airspace import HexLattice

__all__ = ["Tables", "bearing", "bearing_table", "tables"]


@dataclass(frozen=True)
class Tables:
    """Lattice tables: the lattice plus one ring, so leaving it is expressible."""

    radius: int
    candidates: np.ndarray  # (cells, K) candidate next cells, -1 padded
    headings: np.ndarray  # (cells, K) track in degrees of the move to each candidate
    distance: np.ndarray  # (cells, cells) hex distance
    inside: np.ndarray  # (cells,) 1 when the cell belongs to the airspace
    centroids: np.ndarray  # (cells, 2)


@cache
def tables(radius: int, candidates: str = "neighbours") -> Tables:
    """Tables for a lattice of ``radius`` rings; ``candidates`` is the protocol's rule."""
    big = HexLattice(radius + 1)
    n = big.n_cells
    inside = np.array([big.ring_index(c)[0] <= radius for c in range(n)], dtype=np.int64)
    dist = big.distance_table.astype(np.int64)
    reach = 1 if candidates == "neighbours" else 2
    rows, heads = [], []
    for c in range(n):
        if reach == 1:
            cells = [int(x) for x in big.neighbour_table[c]]
            hs = [60.0 * d for d in range(6)]
        else:
            cells = [x for x in range(n) if 1 <= dist[c, x] <= 2]
            hs = [bearing(big.centroids[c], big.centroids[x]) for x in cells]
        rows.append(cells)
        heads.append(hs)
    k = max(len(r) for r in rows)
    cand = np.full((n, k), -1, dtype=np.int64)
    head = np.zeros((n, k), dtype=np.float64)
    for c, (r, h) in enumerate(zip(rows, heads, strict=True)):
        cand[c, :len(r)] = r
        head[c, :len(h)] = h
    return Tables(radius, cand, head, dist, inside, big.centroids.copy())


def bearing(a: np.ndarray, b: np.ndarray) -> float:
    """Track from ``a`` to ``b`` in degrees [0, 360), rounded to 1e-6° so that rotated
    configurations compare exactly."""
    deg = math.degrees(math.atan2(b[0] - a[0], b[1] - a[1])) % 360.0
    return round(deg, 6) % 360.0


def bearing_table(tb: Tables) -> np.ndarray:
    """(cells, cells) bearing between every two cells' centroids (0 on the diagonal)."""
    n = tb.centroids.shape[0]
    return np.array([[bearing(tb.centroids[a], tb.centroids[b]) if a != b else 0.0
                      for b in range(n)] for a in range(n)], dtype=np.float64)
