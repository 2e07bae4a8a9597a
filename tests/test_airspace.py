"""Lattice invariants across radii (Hypothesis) and the paper's concrete geometry."""

import math

import networkx as nx
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from aamverify.airspace import HexLattice
from aamverify.errors import InputError

radii = st.integers(min_value=1, max_value=6)


@st.composite
def lattice_and_cell(draw):
    lat = HexLattice(draw(radii))
    return lat, draw(st.integers(0, lat.n_cells - 1))


def test_paper_lattice_numbers():
    lat = HexLattice(2, 4000.0)
    assert lat.n_cells == 19
    assert lat.outer_cells == tuple(range(7, 19))
    assert lat.excursion_radius == pytest.approx(10_400.0)
    assert lat.centroid(1) == pytest.approx((0.0, 4000.0))  # first cell of ring 1 due North
    assert lat.centroid(2)[0] > 0 and lat.centroid(2)[1] > 0  # clockwise: next is NE
    assert lat.neighbours(0) == (1, 2, 3, 4, 5, 6)
    assert lat.are_neighbours(7, 8) and not lat.are_neighbours(7, 9)
    assert lat.graph.number_of_nodes() == 19 and lat.graph.number_of_edges() == 42


@given(lattice_and_cell())
def test_id_ring_index_axial_round_trip(lc):
    lat, cell = lc
    ring, index = lat.ring_index(cell)
    assert lat.cell_id(ring, index) == cell
    assert lat.cell_at_axial(*lat.axial(cell)) == cell
    assert lat.distance(0, cell) == ring


@given(lattice_and_cell())
def test_neighbours_are_one_spacing_away_at_sixty_degree_tracks(lc):
    lat, cell = lc
    cx, cy = lat.centroid(cell)
    for k, n in enumerate(lat.neighbour_table[cell]):
        if n < 0:
            continue
        nx_, ny_ = lat.centroid(int(n))
        assert math.hypot(nx_ - cx, ny_ - cy) == pytest.approx(lat.spacing)
        track = math.degrees(math.atan2(nx_ - cx, ny_ - cy)) % 360
        assert track == pytest.approx(60 * k, abs=1e-9) or track == pytest.approx(
            60 * k - 360, abs=1e-9)
    inner = lat.ring_index(cell)[0] < lat.radius
    assert (len(lat.neighbours(cell)) == 6) if inner else (3 <= len(lat.neighbours(cell)) <= 4)


@settings(max_examples=30)
@given(radii)
def test_hex_distance_is_graph_distance(radius):
    lat = HexLattice(radius)
    bfs = dict(nx.all_pairs_shortest_path_length(lat.graph))
    for a in lat.graph.nodes:
        for b in lat.graph.nodes:
            assert lat.distance(a, b) == bfs[a][b]


@given(lattice_and_cell(), st.floats(0, 0.999), st.floats(0, 2 * math.pi))
def test_point_to_cell_inside_the_inscribed_circle(lc, frac, angle):
    lat, cell = lc
    cx, cy = lat.centroid(cell)
    r = frac * lat.spacing / 2
    assert lat.cell_of_point(cx + r * math.sin(angle), cy + r * math.cos(angle)) == cell


@given(lattice_and_cell())
def test_polygon_vertices_and_outside_points(lc):
    lat, cell = lc
    poly = lat.polygon(cell)
    centre = np.array(lat.centroid(cell))
    assert np.allclose(np.hypot(*(poly - centre).T), lat.spacing / math.sqrt(3))
    far = lat.spacing * (lat.radius + 1.5)
    assert lat.cell_of_point(far, 0.0) is None and lat.cell_of_point(0.0, -far) is None


@given(lattice_and_cell(), lattice_and_cell())
def test_symmetries_preserve_distance_and_compose(lc1, lc2):
    lat, a = lc1
    b = lc2[1] % lat.n_cells
    table = lat.symmetry_table
    assert (table[0] == np.arange(lat.n_cells)).all()
    for g in range(12):
        assert sorted(table[g].tolist()) == list(range(lat.n_cells))  # a permutation
        assert lat.distance(int(table[g, a]), int(table[g, b])) == lat.distance(a, b)
    assert lat.rotate(lat.rotate(a, 2), 4) == a
    assert lat.reflect(lat.reflect(a)) == a
    x, y = lat.centroid(a)
    assert lat.centroid(lat.reflect(a)) == pytest.approx((-x, y))


def test_bad_cells_and_lattices_raise_one_clear_error():
    lat = HexLattice(2)
    with pytest.raises(InputError, match=r"allowed ids 0\.\.18"):
        lat.neighbours(19)
    with pytest.raises(InputError, match="allowed ring"):
        lat.cell_id(3, 0)
    with pytest.raises(InputError, match="radius"):
        HexLattice(0)
    with pytest.raises(InputError, match="spacing"):
        HexLattice(2, -1.0)
