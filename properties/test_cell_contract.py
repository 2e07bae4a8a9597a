"""The cell methods flown continuously honour the discrete contract.

Aircraft ``i`` holds the ``k``-th cell of its schedule over ``[t_k − T/2, t_k + T/2]`` (from its
appearance at the origin centroid, to its arrival at the destination centroid). At every metric
point (4 per second, exact closed-form positions) the aircraft must be inside a cell it holds,
or within the stated tolerance (``CONTRACT_TOLERANCE_M``, docs/sim.md) of it. The oracle here is
independent of :func:`aamverify.flight.cells.contract_excess`: the lattice's point → cell map, and
the distance to the held hexagon's six edges (point-to-segment).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from aamverify.flight.cells import CONTRACT_TOLERANCE_M, CellSchedule, fly_schedules
from aamverify.flight.kinds import cell_schedules, setup_of
from aamverify.flight.kinematics import flight_params
from aamverify.model import load_model
from aamverify.scenarios import family_of

MODEL = load_model(None)
LATTICE = family_of(MODEL, "strategic_u").lattice
FP = flight_params(MODEL)
T = MODEL.cell_time_s


def _distance_outside(p: np.ndarray, cell: int) -> float:
    """0 inside the cell's hexagon, else the distance to its boundary."""
    if LATTICE.cell_of_point(float(p[0]), float(p[1])) == cell:
        return 0.0
    poly = LATTICE.polygon(cell)
    best = math.inf
    for a, b in zip(poly, np.roll(poly, -1, axis=0), strict=True):
        ab, ap = b - a, p - a
        s = min(1.0, max(0.0, float(ap @ ab) / float(ab @ ab)))
        best = min(best, float(np.hypot(*(ap - s * ab))))
    return best


def _worst_outside(schedules: tuple[CellSchedule, ...]) -> tuple[float, float]:
    """(largest distance outside the held cell at any metric point, tracking error)."""
    flight = fly_schedules(LATTICE, schedules, FP)
    times, xy = flight.trajectory.dense(4)
    worst = 0.0
    for i, s in enumerate(schedules):
        t_c = np.asarray(s.times)
        lo = t_c - T / 2
        lo[0] = t_c[0]
        hi = t_c + T / 2
        for q in np.flatnonzero(np.isfinite(xy[:, i, 0])):
            held = [s.cells[k] for k in range(len(s.cells))
                    if lo[k] - 1e-6 <= times[q] <= hi[k] + 1e-6]
            assert held, f"V{i} present at {times[q]} s outside its schedule"
            worst = max(worst, min(_distance_outside(xy[q, i], c) for c in held))
    return worst, flight.track_error_m


@st.composite
def walks(draw) -> CellSchedule:
    """A random walk over neighbouring cells (any turn, reversals included), 2–7 moves, from a
    random start time on the decision grid or off it."""
    cell = draw(st.integers(0, LATTICE.n_cells - 1))
    cells = [cell]
    for _ in range(draw(st.integers(2, 7))):
        cells.append(draw(st.sampled_from(LATTICE.neighbours(cells[-1]))))
    t0 = draw(st.sampled_from([0.0, 30.0, 70.0, draw(st.floats(0.0, 120.0))]))
    return CellSchedule(tuple(cells), tuple(t0 + k * T for k in range(len(cells))))


@settings(max_examples=25, deadline=None)
@given(walks())
def test_any_cell_walk_is_flown_inside_its_cells(schedule):
    worst, err = _worst_outside((schedule,))
    assert worst <= CONTRACT_TOLERANCE_M
    assert err <= CONTRACT_TOLERANCE_M


@settings(max_examples=8, deadline=None)
@given(st.sampled_from(["strategic_u", "collab_u", "collab_rec"]), st.integers(0, 10**9))
def test_the_methods_schedules_are_flown_inside_their_cells(set_name, seed):
    setup = setup_of(MODEL, set_name)
    sid = seed % setup.family.count
    status, schedules = cell_schedules(setup, sid, None)
    assert status == "ok"  # the safe protocol never gets stuck
    worst, _ = _worst_outside(schedules)
    assert worst <= CONTRACT_TOLERANCE_M


@pytest.mark.slow
@settings(max_examples=400, deadline=None)
@given(walks())
def test_many_cell_walks_are_flown_inside_their_cells(schedule):
    """The long profile of the first property (``-m slow``)."""
    worst, err = _worst_outside((schedule,))
    assert worst <= CONTRACT_TOLERANCE_M and err <= CONTRACT_TOLERANCE_M
