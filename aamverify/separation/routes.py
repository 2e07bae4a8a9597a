"""The routes a cell set flies, as the tube needs them (docs/separation.md, "The tube over a
set's routes").

Calm air, nominal speed: the tracker's error depends on its reference only up to a rotation
and a translation, so a flight's error is fixed by its turn sequence (60° units at the inner
centroids, +3 the clockwise reversal) and its appearance's phase against the decision instants.
The set's routes are taken from the discrete schedules themselves (Strategic plans,
Collaborative plays: :func:`aamverify.flight.kinds.cell_schedules`), every scenario of the set.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable
from dataclasses import dataclass

import numpy as np

from aamverify.errors import InputError
from aamverify.execution.pool import pool_map
from aamverify.flight.cells import CellSchedule, _track
from aamverify.flight.kinds import FlightSetup, cell_schedules
from aamverify.flight.kinematics import _wrap_pi
from aamverify.scenarios import UniformFamily
from aamverify.separation.flown import FlownPair, keep_first, window_pairs

__all__ = ["FLOWN_SLOTS", "Route", "SetRoutes", "route_of", "set_routes"]

Route = tuple[float, tuple[int, ...]]

#: The flown pairs are kept for windows up to this many slots apart: a delay up to the
#: vocabulary's 120 s (5.3 km of path) puts B's window at most 3 slots from A's.
FLOWN_SLOTS = 3


@dataclass(frozen=True)
class SetRoutes:
    """A set's distinct routes ``(phase, turns)``, the flights they stand for, and the plays
    that did not end ``ok`` (their schedules stop short: no separation is claimed for them).
    ``pairs``, when asked for: every flown pair (:mod:`flown`) with the first scenario that
    flies it and its aircraft A and B."""

    set_name: str
    routes: frozenset[Route]
    flights: int
    scenarios: int
    failed: tuple[int, ...]
    pairs: dict[FlownPair, tuple[int, int, int]] | None = None


def route_of(centroids: np.ndarray, sched: CellSchedule, dt: float) -> Route:
    """A schedule's ``(phase, turns)``: the time from its origin's centroid time to its first
    decision instant, and the turns at the inner centroids (as
    ``flight.cells.reference_segments`` turns them)."""
    pts = centroids[list(sched.cells)]
    tracks = [_track(*(pts[k + 1] - pts[k])) for k in range(len(pts) - 1)]
    turns = []
    for k in range(1, len(tracks)):
        q = math.degrees(_wrap_pi(tracks[k] - tracks[k - 1])) / 60.0
        n = round(q)
        if abs(q - n) > 1e-6:
            raise ValueError(f"turn of {60 * q:.3f} degrees: not a lattice turn")
        turns.append(3 if abs(n) == 3 else n)
    phase = -sched.times[0] % dt  # from its origin's centroid time to its first instant
    return (0.0 if phase < 1e-9 or dt - phase < 1e-9 else phase, tuple(turns))


_SETUP: list[tuple[FlightSetup, bool]] = []


def _init(setup: FlightSetup, pairs: bool) -> None:
    _SETUP[:] = [(setup, pairs)]


def _chunk(ids: list[int]) -> tuple[set[Route], int, list[int], int,
                                    dict[FlownPair, tuple[int, int, int]]]:
    setup, want_pairs = _SETUP[0]
    lat = setup.family.lattice
    cent = lat.centroids
    dt = setup.flight.decision_period_s
    cell_s = lat.spacing / setup.flight.speed_mps
    seen: set[Route] = set()
    known: dict[tuple[tuple[int, ...], float], Route] = {}
    failed: list[int] = []
    pairs: dict[FlownPair, tuple[int, int, int]] = {}
    flights = 0
    for sid in ids:
        status, scheds = cell_schedules(setup, int(sid))
        if status != "ok":
            failed.append(int(sid))
        for sc in scheds:
            if sc.appears and len(sc.cells) > 1:
                key = (sc.cells, -sc.times[0] % dt)  # route_of reads only these
                route = known.get(key)
                if route is None:
                    route = known[key] = route_of(cent, sc, dt)
                seen.add(route)
                flights += 1
        if want_pairs:
            for p, i, j in window_pairs(cent, scheds, lat.spacing, cell_s, FLOWN_SLOTS):
                keep_first(pairs, p, (int(sid), i, j))
    return seen, flights, failed, len(ids), pairs


def set_routes(setup: FlightSetup, ids: Iterable[int] | None = None, workers: int = 1,
               progress: Callable[[int], None] | None = None, pairs: bool = False
               ) -> SetRoutes:
    """The routes of every scenario of ``setup``'s set (or of ``ids``); with ``pairs``, its
    flown pairs too (they take longer: about 40 s more on ``collab_u``)."""
    if setup.kind != "cells":
        raise InputError(f"set {setup.set_name!r} is not a cell set: allowed strategic_u, "
                         "collab_u, collab_rec")
    todo = list(range(setup.family.count) if ids is None else ids)
    fam = setup.family
    if setup.method == "strategic" and isinstance(fam, UniformFamily) and len(todo) > 2000:
        # a plan is solved once per symmetry orbit and process: keep an orbit in one chunk
        rep, _ = fam.orbit_table(fam.lattice.symmetry_table, np.array(todo, dtype=np.int64))
        todo = [todo[k] for k in np.argsort(rep, kind="stable")]
    chunks = [todo[i:i + 2000] for i in range(0, len(todo), 2000)]
    seen: set[Route] = set()
    failed: list[int] = []
    flights = 0
    flown: dict[FlownPair, tuple[int, int, int]] = {}
    for part, n, bad, done, fp in pool_map(_chunk, chunks, workers, _init, (setup, pairs),
                                           chunksize=1):
        seen |= part
        flights += n
        failed += bad
        for p, where in fp.items():
            keep_first(flown, p, where)
        if progress is not None:
            progress(done)
    return SetRoutes(setup.set_name, frozenset(seen), flights, len(todo), tuple(sorted(failed)),
                     flown if pairs else None)
