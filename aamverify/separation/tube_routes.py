"""The tracking tube over a set's own routes, decided by validated flights (docs/separation.md,
"The tube over a set's routes").

Every route of the set (:mod:`routes`) is flown by an engine that bounds the real-arithmetic
closed loop rigorously (:mod:`tube_flight_arb`, :mod:`tube_flight_acb`,
:mod:`tube_flight_iv`); routes sharing their
first turns share the flight up to the border after the last shared turn (the state there is
saved and resumed: the reference up to two periods past a border does not depend on the next
turn). The width of a set is the largest route's bound; a route an engine cannot decide leaves
that engine's width undecided.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from types import ModuleType

from aamverify.execution.pool import pool_map
from aamverify.flight.cells import corner
from aamverify.separation import tube_flight_acb, tube_flight_arb, tube_flight_iv
from aamverify.separation.routes import Route, SetRoutes
from aamverify.separation.tube import route_profile
from aamverify.separation.tube_model import Tracker, fly_profile
from aamverify.verdict import MIN_ENGINES, Verdict

__all__ = ["DEFAULT_ENGINES", "ENGINES", "EngineTube", "SetTube", "border_instants",
           "prove_set_tube", "shares_prefixes", "tube_of_routes"]

#: The tube's engines, sharing no encoding (docs/separation.md); the first two are the default.
ENGINES: dict[str, ModuleType] = {"arb": tube_flight_arb, "acb": tube_flight_acb,
                                  "iv": tube_flight_iv}
DEFAULT_ENGINES = ("arb", "acb")


@dataclass
class EngineTube:
    """One engine's answer over a set of routes: the bound per route (m), the routes it could
    not decide (with why), the worst route, the flights flown (trie nodes) and the time."""

    engine: str
    bounds: dict[Route, float] = field(default_factory=dict)
    undecided: dict[Route, str] = field(default_factory=dict)
    nodes: int = 0
    seconds: float = 0.0

    @property
    def width(self) -> float | None:
        """The width over every route, None if a route is undecided."""
        if self.undecided or not self.bounds:
            return None
        return max(self.bounds.values())

    @property
    def worst(self) -> Route | None:
        return max(self.bounds, key=self.bounds.__getitem__) if self.bounds else None


def border_instants(route: Route, spacing: float, tr: Tracker) -> list[int]:
    """The decision instant (index, from the appearance) just before each border of the route:
    border ``j`` lies between cell ``j`` and ``j + 1`` (its flight depends on ``turns[:j]``)."""
    phase, turns = route
    cell_s = spacing / tr.v
    return [math.floor(((j + 0.5) * cell_s - phase) / tr.dt) for j in range(len(turns) + 1)]


def shares_prefixes(tr: Tracker, spacing: float) -> bool:
    """Whether a border's state is its prefix's: the tracker looks two periods ahead from the
    instant before a border, and the next corner's arcs begin ``a`` before the next centroid,
    so sharing is sound when the widest corner (the reversal) starts more than three periods'
    flight past the border (the paper's constants: 566 m)."""
    widest = corner(math.pi, tr.v / tr.w).a
    return spacing / 2 - widest > 3 * tr.v * tr.dt


def tube_of_routes(routes: Iterable[Route], engine: ModuleType, name: str,
                   tr: Tracker, spacing: float) -> EngineTube:
    """Fly every route with ``engine`` (a module with ``fly_route`` and ``Undecided``),
    sharing flights of common prefixes where :func:`shares_prefixes` says it is sound."""
    t0 = time.perf_counter()
    out = EngineTube(name)
    saved: dict[Route, tuple[tuple, float]] = {}  # prefix -> (state at its border, bound so far)
    share = shares_prefixes(tr, spacing)
    for route in sorted(routes):
        phase, turns = route
        marks = border_instants(route, spacing, tr)
        start, so_far, first = None, 0.0, 0
        for j in range(len(turns), -1, -1) if share else ():
            hit = saved.get((phase, turns[:j]))
            if hit is not None:
                start, so_far = hit
                first = j + 1
                break
        profile = route_profile(turns, phase, spacing, tr)
        try:
            bound, states = engine.fly_route(tr, profile, tuple(marks[first:]), start)
        except engine.Undecided as exc:
            out.undecided[route] = str(exc)
            continue
        for j, (st, b) in zip(range(first, len(turns) + 1), states, strict=True):
            saved.setdefault((phase, turns[:j]), (st, max(so_far, b)))
        out.bounds[route] = max(so_far, bound)
        out.nodes += len(turns) + 1 - first + (1 if first == 0 else 0)
    out.seconds = time.perf_counter() - t0
    return out


@dataclass
class SetTube:
    """The tube over a set's routes: each engine's answer, the width claimed (None: the
    engines' own bound), the verdict and why, and the float flight of the worst route (the
    falsifier's figure: how far the flown tracker gets on it)."""

    routes: SetRoutes
    engines: dict[str, EngineTube]
    verdict: Verdict
    width: float | None
    reason: str
    flown_m: float | None = None
    worst: Route | None = None
    seconds: float = 0.0


def _fly_group(item: tuple[str, list[Route], Tracker, float]) -> EngineTube:
    name, group, tr, spacing = item
    return tube_of_routes(group, ENGINES[name], name, tr, spacing)


def _merge(name: str, parts: Iterable[EngineTube]) -> EngineTube:
    out = EngineTube(name)
    for p in parts:
        out.bounds.update(p.bounds)
        out.undecided.update(p.undecided)
        out.nodes += p.nodes
        out.seconds += p.seconds
    return out


def prove_set_tube(routes: SetRoutes, tr: Tracker, spacing: float,
                   engines: tuple[str, ...] = DEFAULT_ENGINES, width: float | None = None,
                   workers: int = 1, progress: Callable[[int], None] | None = None) -> SetTube:
    """"Every flight of the set stays within ``w`` of its reference at every instant":
    PROVED when at least two engines bound every route (``w`` the larger bound, or the
    claimed ``width`` if it covers it); COUNTEREXAMPLE when a claimed width is below the
    float flight of a route; UNKNOWN otherwise (a route undecided, one engine only, a play
    that stopped short). Routes are shared out among ``workers`` in groups of their first
    two turns (a group shares its prefixes' flights); ``progress`` gets each finished group's
    route count (each route counts once per engine)."""
    t0 = time.perf_counter()
    groups: dict[tuple, list[Route]] = {}
    for r in routes.routes:
        groups.setdefault((r[0], r[1][:2]), []).append(r)
    items = [(name, g, tr, spacing) for name in engines for g in groups.values()]
    items.sort(key=lambda it: -sum(len(r[1]) + 1 for r in it[1]))
    done: dict[str, list[EngineTube]] = {name: [] for name in engines}
    for res in pool_map(_fly_group, items, workers, chunksize=1, ordered=False):
        done[res.engine].append(res)
        if progress is not None:
            progress(len(res.bounds) + len(res.undecided))
    answers = {name: _merge(name, done[name]) for name in engines}
    bounds = [e.width for e in answers.values() if e.width is not None]
    worst = answers[engines[0]].worst
    flown = None
    if worst is not None:
        flown = fly_profile(tr, route_profile(worst[1], worst[0], spacing, tr)).worst_m
    need = max(bounds) if bounds else None
    out = SetTube(routes, answers, Verdict.UNKNOWN, width, "", flown, worst)
    if width is not None and flown is not None and flown > width:
        out.verdict = Verdict.COUNTEREXAMPLE
        out.reason = (f"route {list(worst[1]) if worst else []} is flown {flown:.3f} m from "
                      f"its reference > w = {width} m")
    elif routes.failed:
        out.reason = (f"{len(routes.failed)} plays stopped short (first: scenario "
                      f"{routes.failed[0]}): no separation is claimed for them")
    elif len(bounds) < MIN_ENGINES:
        short = [f"{n}: {len(e.undecided)} routes undecided" for n, e in answers.items()
                 if e.width is None]
        out.reason = (f"decided by {len(bounds)} engine(s) of {len(engines)}, at least "
                      f"{MIN_ENGINES} needed" + "".join(f"; {x}" for x in short))
    elif width is not None and need is not None and need > width:
        out.reason = (f"the engines bound the routes by {need:.3f} m > w = {width} m, and "
                      f"the float flights stay within w: neither proved nor refuted")
    else:
        assert need is not None
        out.verdict = Verdict.PROVED
        out.width = width if width is not None else math.ceil(need * 1000.0) / 1000.0
        out.reason = f"every route bounded by {need:.3f} m by {', '.join(answers)}"
    out.seconds = time.perf_counter() - t0
    return out
