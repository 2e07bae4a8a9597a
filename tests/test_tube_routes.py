"""The tube over a set's routes (docs/separation.md, "The tube over a set's routes"): a route
stands for its flights, both engines bound the float flight tightly and agree, prefixes are
shared soundly, and the seeded bugs are caught; UNKNOWN is never PROVED."""

from __future__ import annotations

import math

import pytest

from aamverify.flight.cells import fly_schedules
from aamverify.flight.kinds import cell_schedules, setup_of
from aamverify.model import load_model
from aamverify.separation import tube_flight_acb, tube_flight_arb, tube_flight_iv
from aamverify.separation.routes import SetRoutes, route_of, set_routes
from aamverify.separation.tube import route_profile
from aamverify.separation.tube_model import Tracker, fly_profile
from aamverify.separation.tube_routes import prove_set_tube, shares_prefixes, tube_of_routes
from aamverify.verdict import Verdict

V, W = 44.4, math.radians(6.5)
TR = Tracker(V, W, 1.0)
S = 4000.0


def _routes(*routes) -> SetRoutes:
    return SetRoutes("test", frozenset(routes), len(routes), len(routes), ())


def test_a_route_stands_for_its_flights() -> None:
    """Every aircraft of sampled ``collab_rec`` scenarios (the intruder appearing at its
    attempt times included) flown by the simulator has the error of its route's profile."""
    setup = setup_of(load_model(), "collab_rec")
    lat, fp = setup.family.lattice, setup.flight
    seen = 0
    for sid in range(0, setup.family.count, 9341):
        _, scheds = cell_schedules(setup, sid)
        for sc in scheds:
            if not sc.appears or len(sc.cells) < 2:
                continue
            phase, turns = route_of(lat.centroids, sc, fp.decision_period_s)
            flown = fly_schedules(lat, (sc,), fp).track_error_m
            mine = fly_profile(TR, route_profile(turns, phase, S, TR)).instant_m
            assert abs(flown - mine) < 1e-6, (sid, turns)
            seen += 1
    assert seen > 100


@pytest.mark.parametrize("eng", [tube_flight_arb, tube_flight_acb, tube_flight_iv])
def test_engines_bound_the_float_flight_tightly(eng) -> None:
    for turns in ((1,), (2, -1), (0, 3)):
        prof = route_profile(turns, 0.0, S, TR)
        flown = fly_profile(TR, prof, substeps=50).worst_m
        bound, _ = eng.fly_route(TR, prof)
        assert flown <= bound <= flown + 0.03, turns


def test_engines_agree() -> None:
    prof = route_profile((-2, 1), 0.0, S, TR)
    a, _ = tube_flight_arb.fly_route(TR, prof)
    for eng in (tube_flight_acb, tube_flight_iv):
        b, _ = eng.fly_route(TR, prof)
        assert abs(a - b) < 1e-6, eng.__name__


@pytest.mark.parametrize("eng", [tube_flight_acb, tube_flight_iv])
def test_shared_prefixes_resume_in_each_engine(eng) -> None:
    """A route resumed from its prefix's saved border state gets the bound it gets alone
    (each engine saves its own state)."""
    routes = [(0.0, (1,)), (0.0, (1, -2))]
    shared = tube_of_routes(routes, eng, eng.__name__, TR, S)
    alone, _ = eng.fly_route(TR, route_profile((1, -2), 0.0, S, TR))
    assert abs(shared.bounds[(0.0, (1, -2))] - alone) < 1e-9
    assert shared.nodes < sum(len(r[1]) + 2 for r in routes)  # each alone: len + 2


def test_shared_prefixes_give_each_route_its_own_bound() -> None:
    """Routes flown with their prefixes shared get the bounds they get flown alone."""
    routes = [(0.0, t) for t in ((1,), (1, 0), (1, 2), (1, 2, -1), (-1,), ())]
    shared = tube_of_routes(routes, tube_flight_arb, "arb", TR, S)
    for r in routes:
        alone, _ = tube_flight_arb.fly_route(TR, route_profile(r[1], r[0], S, TR))
        assert abs(shared.bounds[r] - alone) < 1e-9, r
    assert shared.nodes < sum(len(r[1]) + 1 for r in routes)


def test_no_sharing_where_a_corner_reaches_the_border() -> None:
    """A turn rate so low (4.8 deg/s: the reversal spans 1,944 m of each leg) that the next
    corner starts within three periods of a border: it shows in the tracker's look-ahead
    there, so no prefix is shared."""
    slow = Tracker(V, math.radians(4.8), 1.0)
    assert shares_prefixes(TR, S) and not shares_prefixes(slow, S)
    routes = [(0.0, (1,)), (0.0, (1, 0))]
    res = tube_of_routes(routes, tube_flight_arb, "arb", slow, S)
    assert res.nodes == sum(len(r[1]) + 2 for r in routes)


def test_seeded_overshooting_gain_is_caught() -> None:
    """A tracker aiming three times as far as its reference: a wider tube, which the float
    flight confirms (a bound the falsifier reaches, not a loose one)."""
    bad = Tracker(V, W, 1.0, gain=3.0)
    prof = route_profile((1,), 0.0, S, bad)
    nominal, _ = tube_flight_arb.fly_route(TR, prof)
    for eng in (tube_flight_arb, tube_flight_acb, tube_flight_iv):
        bound, _ = eng.fly_route(bad, prof)
        assert bound > nominal + 1.0
        assert fly_profile(bad, prof, substeps=50).worst_m > bound - 0.03


def test_undecided_comparison_is_unknown_not_proved(monkeypatch) -> None:
    """Balls too wide to decide the tracker's comparisons: the route is undecided and the
    tube UNKNOWN, whatever the other engine says."""
    monkeypatch.setattr(tube_flight_arb, "_PREC", 12)
    r = prove_set_tube(_routes((0.0, (1,))), TR, S)
    assert r.verdict is Verdict.UNKNOWN and r.engines["arb"].undecided
    assert r.engines["acb"].width is not None and "1 routes undecided" in r.reason
    monkeypatch.setattr(tube_flight_arb, "_PREC", 128)
    monkeypatch.setattr(tube_flight_acb, "_PREC", 12)
    r = prove_set_tube(_routes((0.0, (1,))), TR, S)
    assert r.verdict is Verdict.UNKNOWN and r.engines["acb"].undecided


def test_one_engine_is_unknown_and_a_low_width_is_refuted() -> None:
    one = prove_set_tube(_routes((0.0, (1,))), TR, S, engines=("arb",))
    assert one.verdict is Verdict.UNKNOWN and "1 engine(s) of 1, at least 2" in one.reason
    low = prove_set_tube(_routes((0.0, (1,)), (0.0, (2,))), TR, S, width=1.0)
    assert low.verdict is Verdict.COUNTEREXAMPLE and low.flown_m is not None
    both = prove_set_tube(_routes((0.0, (1,)), (0.0, (2,))), TR, S)
    assert both.verdict is Verdict.PROVED and both.width is not None
    assert both.width >= max(both.engines["arb"].bounds.values())
    wide = prove_set_tube(_routes((0.0, (1,))), TR, S, width=both.width + 1.0)
    assert wide.verdict is Verdict.PROVED and wide.width == both.width + 1.0


def test_set_routes_in_parallel_are_the_same() -> None:
    setup = setup_of(load_model(), "collab_u")
    ids = range(0, 120)
    one, two = set_routes(setup, ids), set_routes(setup, ids, workers=2)
    assert one.routes == two.routes and one.flights == two.flights == 480
