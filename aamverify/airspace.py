"""Hexagonal-cell airspace: the lattice every method, model and simulator shares.

Cells sit on the vertices of a triangular lattice with centroid spacing ``S``; neighbours lie
at tracks 0°, 60°, …, 300° (track clockwise from North, x East, y North). Cell ids run in
concentric rings: id 0 is the centre, ring ``r ≥ 1`` holds ids ``3r(r−1)+1 … 3r(r+1)``, its first
cell due North of the centre, continuing clockwise.

Axial coordinates ``(a, b)`` use the basis ``A`` = one step North and ``B`` = one step at track 60°,
so the six neighbour steps in clockwise order from North are
``(1,0), (0,1), (−1,1), (−1,0), (0,−1), (1,−1)`` and hex distance is ``(|a| + |b| + |a+b|) / 2``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property

import networkx as nx
import numpy as np

from aamverify.errors import InputError

__all__ = [
    "DIRECTIONS",
    "HexLattice",
    "axial_distance",
    "axial_to_ring_index",
    "ring_index_to_axial",
    "ring_of_id",
    "ring_start",
]

#: Neighbour steps in axial coordinates, clockwise from North (track 0°, 60°, …, 300°).
DIRECTIONS: tuple[tuple[int, int], ...] = ((1, 0), (0, 1), (-1, 1), (-1, 0), (0, -1), (1, -1))

_SQRT3 = math.sqrt(3.0)


def axial_distance(a: int, b: int) -> int:
    """Hex distance of axial ``(a, b)`` from the origin."""
    return (abs(a) + abs(b) + abs(a + b)) // 2


def ring_start(ring: int) -> int:
    """First cell id of ``ring``."""
    return 0 if ring == 0 else 3 * ring * (ring - 1) + 1


def ring_of_id(cell: int) -> int:
    """Ring of a cell id, by closed form (no search)."""
    if cell == 0:
        return 0
    return (3 + math.isqrt(12 * cell - 3)) // 6


def ring_index_to_axial(ring: int, index: int) -> tuple[int, int]:
    """Axial coordinates of the ``index``-th cell of ``ring`` (clockwise from the northern one).

    The ring is six sides; side ``j`` starts at the corner ``ring · DIRECTIONS[j]`` and walks
    along ``DIRECTIONS[j + 2]``.
    """
    if ring == 0:
        return (0, 0)
    side, step = divmod(index, ring)
    ca, cb = DIRECTIONS[side]
    da, db = DIRECTIONS[(side + 2) % 6]
    return (ring * ca + step * da, ring * cb + step * db)


def axial_to_ring_index(a: int, b: int) -> tuple[int, int]:
    """Inverse of :func:`ring_index_to_axial`: at most six constant-time side tests."""
    ring = axial_distance(a, b)
    if ring == 0:
        return (0, 0)
    for side in range(6):
        ca, cb = DIRECTIONS[side]
        da, db = DIRECTIONS[(side + 2) % 6]
        ra, rb = a - ring * ca, b - ring * cb
        step = axial_distance(ra, rb)  # (ra, rb) must be step · (da, db), 0 ≤ step < ring
        if 0 <= step < ring and (ra, rb) == (step * da, step * db):
            return (ring, side * ring + step)
    raise AssertionError(f"axial ({a}, {b}) lies on no side of ring {ring}")


@dataclass(frozen=True)
class HexLattice:
    """The cells of a hexagonal airspace of ``radius`` rings with centroid ``spacing`` metres."""

    radius: int = 2
    spacing: float = 4000.0
    excursion_factor: float | None = None  # default R + 0.6: 2.6 for the paper's R = 2

    def __post_init__(self) -> None:
        if self.excursion_factor is None:
            object.__setattr__(self, "excursion_factor", self.radius + 0.6)
        if not isinstance(self.radius, int) or isinstance(self.radius, bool) or self.radius < 1:
            raise InputError(f"lattice radius = {self.radius!r}: allowed an integer >= 1")
        if not (isinstance(self.spacing, (int, float)) and math.isfinite(self.spacing)
                and self.spacing > 0):
            raise InputError(f"lattice spacing = {self.spacing!r}: allowed a finite number > 0 (m)")
        if not self.excursion_factor > self.radius:  # type: ignore[operator]  # set above
            raise InputError(
                f"excursion_factor = {self.excursion_factor!r}: allowed > radius ({self.radius})"
            )

    # --- ids, rings, axial ----------------------------------------------------------------

    @property
    def n_cells(self) -> int:
        """Number of cells: ``3R(R+1) + 1``."""
        return 3 * self.radius * (self.radius + 1) + 1

    def check_cell(self, cell: int) -> int:
        """Return ``cell`` if it is a cell id of this lattice, else raise InputError."""
        if isinstance(cell, bool) or not isinstance(cell, (int, np.integer)) or not (
            0 <= cell < self.n_cells
        ):
            raise InputError(
                f"cell {cell!r} is not in the lattice: allowed ids 0..{self.n_cells - 1}"
            )
        return int(cell)

    def ring_index(self, cell: int) -> tuple[int, int]:
        """``(ring, index)`` of a cell id, by closed form."""
        self.check_cell(cell)
        ring = ring_of_id(cell)
        return (ring, cell - ring_start(ring))

    def cell_id(self, ring: int, index: int) -> int:
        """Cell id of ``(ring, index)``."""
        if not (0 <= ring <= self.radius) or not (0 <= index < max(1, 6 * ring)):
            raise InputError(
                f"(ring {ring}, index {index}) is not in the lattice: allowed ring 0..{self.radius}"
                f" and index 0..{max(1, 6 * ring) - 1}"
            )
        return ring_start(ring) + index

    def axial(self, cell: int) -> tuple[int, int]:
        """Axial coordinates of a cell id."""
        return ring_index_to_axial(*self.ring_index(cell))

    def cell_at_axial(self, a: int, b: int) -> int | None:
        """Cell id at axial ``(a, b)``, or None outside the lattice."""
        if axial_distance(a, b) > self.radius:
            return None
        return ring_start(axial_distance(a, b)) + axial_to_ring_index(a, b)[1]

    # --- tables (computed once per lattice) -----------------------------------------------

    @cached_property
    def axial_table(self) -> np.ndarray:
        """``(n_cells, 2)`` int array of axial coordinates, indexed by id."""
        return np.array([self.axial(c) for c in range(self.n_cells)], dtype=np.int64)

    @cached_property
    def centroids(self) -> np.ndarray:
        """``(n_cells, 2)`` float array of centroids in metres (x East, y North)."""
        a, b = self.axial_table[:, 0], self.axial_table[:, 1]
        x = b * self.spacing * _SQRT3 / 2.0
        y = (a + b / 2.0) * self.spacing
        return np.column_stack([x, y])

    @cached_property
    def neighbour_table(self) -> np.ndarray:
        """``(n_cells, 6)`` int array: the neighbour at track ``60k°`` or −1 beyond the edge."""
        table = np.full((self.n_cells, 6), -1, dtype=np.int64)
        for c, (a, b) in enumerate(self.axial_table.tolist()):
            for k, (da, db) in enumerate(DIRECTIONS):
                n = self.cell_at_axial(a + da, b + db)
                if n is not None:
                    table[c, k] = n
        return table

    @cached_property
    def distance_table(self) -> np.ndarray:
        """``(n_cells, n_cells)`` int array of hex distances."""
        ax = self.axial_table
        da = ax[:, None, 0] - ax[None, :, 0]
        db = ax[:, None, 1] - ax[None, :, 1]
        return (np.abs(da) + np.abs(db) + np.abs(da + db)) // 2

    # --- queries ----------------------------------------------------------------------------

    def centroid(self, cell: int) -> tuple[float, float]:
        """Centroid of a cell in metres."""
        x, y = self.centroids[self.check_cell(cell)]
        return (float(x), float(y))

    def neighbours(self, cell: int) -> tuple[int, ...]:
        """Neighbours of a cell inside the lattice, clockwise from the northern one."""
        return tuple(int(n) for n in self.neighbour_table[self.check_cell(cell)] if n >= 0)

    def are_neighbours(self, c1: int, c2: int) -> bool:
        """True when two cells share an edge."""
        return self.distance(c1, c2) == 1

    def distance(self, c1: int, c2: int) -> int:
        """Hex distance between two cells (the number of cell moves on a shortest path)."""
        return int(self.distance_table[self.check_cell(c1), self.check_cell(c2)])

    @property
    def outer_cells(self) -> tuple[int, ...]:
        """The cells of the outer ring, in id order."""
        return tuple(range(ring_start(self.radius), self.n_cells))

    @property
    def excursion_radius(self) -> float:
        """Radius in metres of the airspace disc beyond which an aircraft has made an excursion.

        ``(R + 0.6)·S`` by default: a disc that covers every cell (their far corners reach
        ``(R + 1/√3)·S``) "and a little more", as the paper's 2.6·S does for R = 2.
        """
        factor = self.excursion_factor
        assert factor is not None  # set by __post_init__
        return factor * self.spacing

    def cell_of_points(self, points: np.ndarray) -> np.ndarray:
        """Cell id of each point of a ``(..., 2)`` array in metres; −1 outside the lattice."""
        pts = np.asarray(points, dtype=float)
        b = 2.0 * pts[..., 0] / (self.spacing * _SQRT3)
        a = pts[..., 1] / self.spacing - b / 2.0
        c = -a - b
        ra, rb, rc = np.rint(a), np.rint(b), np.rint(c)
        da, db, dc = np.abs(ra - a), np.abs(rb - b), np.abs(rc - c)
        fix_a = (da > db) & (da > dc)
        fix_b = ~fix_a & (db > dc)
        ra = np.where(fix_a, -rb - rc, ra)
        rb = np.where(fix_b, -ra - rc, rb)
        ai, bi = ra.astype(np.int64), rb.astype(np.int64)
        ring = (np.abs(ai) + np.abs(bi) + np.abs(ai + bi)) // 2
        inside = ring <= self.radius
        lookup = self._axial_grid
        off = self.radius
        ids = np.full(ai.shape, -1, dtype=np.int64)
        ids[inside] = lookup[ai[inside] + off, bi[inside] + off]
        return ids

    def cell_of_point(self, x: float, y: float) -> int | None:
        """Cell containing the point ``(x, y)`` in metres, or None outside the lattice."""
        c = int(self.cell_of_points(np.array([x, y])))
        return None if c < 0 else c

    @cached_property
    def _axial_grid(self) -> np.ndarray:
        size = 2 * self.radius + 1
        grid = np.full((size, size), -1, dtype=np.int64)
        for c, (a, b) in enumerate(self.axial_table.tolist()):
            grid[a + self.radius, b + self.radius] = c
        return grid

    def polygon(self, cell: int) -> np.ndarray:
        """``(6, 2)`` vertices of a cell's hexagon, clockwise from track 30°.

        The vertices lie between neighbour directions, at circumradius ``S/√3`` (inradius S/2).
        """
        cx, cy = self.centroid(cell)
        r = self.spacing / _SQRT3
        ang = np.radians(30.0 + 60.0 * np.arange(6))
        return np.column_stack([cx + r * np.sin(ang), cy + r * np.cos(ang)])

    def rotate(self, cell: int, steps: int = 1) -> int:
        """The cell reached by rotating the lattice ``steps`` × 60° clockwise about the centre."""
        ring, index = self.ring_index(cell)
        if ring == 0:
            return 0
        return ring_start(ring) + (index + steps * ring) % (6 * ring)

    def reflect(self, cell: int) -> int:
        """The cell mirrored about the North–South axis through the centre (x → −x)."""
        ring, index = self.ring_index(cell)
        return 0 if ring == 0 else ring_start(ring) + (-index) % (6 * ring)

    @cached_property
    def symmetry_table(self) -> np.ndarray:
        """``(12, n_cells)`` int array: the lattice's dihedral symmetries as cell maps.

        Rows 0–5 rotate by ``k`` × 60° clockwise; rows 6–11 reflect first, then rotate by
        ``k − 6``. Rotations alone keep a clockwise bias; reflections do not.
        """
        cells = range(self.n_cells)
        rows = [[self.rotate(c, k) for c in cells] for k in range(6)]
        rows += [[self.rotate(self.reflect(c), k) for c in cells] for k in range(6)]
        return np.array(rows, dtype=np.int64)

    @cached_property
    def graph(self) -> nx.Graph:
        """The cell adjacency graph; nodes carry ``ring``, ``index``, ``axial`` and ``pos``."""
        g = nx.Graph()
        for c in range(self.n_cells):
            ring, index = self.ring_index(c)
            g.add_node(c, ring=ring, index=index, axial=self.axial(c), pos=self.centroid(c))
        for c in range(self.n_cells):
            for n in self.neighbour_table[c]:
                if n > c:
                    g.add_edge(c, int(n))
        return g
