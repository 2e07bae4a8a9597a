"""The flown pairs of a set and the proof's witness flown past the proved delay
(separation.flown, separation.witness; docs/separation.md, "Where the proof meets the
falsifier")."""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pytest

from aamverify.flight.cells import CellSchedule
from aamverify.flight.kinds import cell_schedules, fly_case, setup_of
from aamverify.model import load_model
from aamverify.separation.delay import TARGET_M, DelayResult, DelayRow
from aamverify.separation.flown import window_pairs
from aamverify.separation.relations import Relation, allowed
from aamverify.separation.routes import set_routes
from aamverify.separation.shapes import all_shapes, geometry_of
from aamverify.separation.witness import delay_crossing

MODEL = load_model(None)
S = MODEL.airspace.cell_spacing_m
T = MODEL.cell_time_s
G = geometry_of(S, MODEL.aircraft.ground_speed_mps, MODEL.aircraft.turn_rate_rad_s,
                MODEL.simulation.decision_period_s)
SHAPES = {s.name: s for s in all_shapes(G)}


def _result(rows: list[DelayRow], survives_s: float, width: float | None = None
            ) -> DelayResult:
    """A delay proof's result as the witness reads it: its rows, the largest proved delay and
    the tube's width (the lemmas are not read)."""
    return DelayResult("collab_u", 40.0, rows, None, SimpleNamespace(width=width),  # type: ignore[arg-type]
                       TARGET_M, survives_s=survives_s)


def _reference_pairs(cent: np.ndarray, scheds, max_slots: int) -> set:
    """The flown pairs by a plain reading of the definition: every two windows of two
    aircraft, their cells one or neighbours, B rotated North by trying the six rotations."""
    def dirn(p, q) -> int:
        d = cent[q] - cent[p]
        return round(math.degrees(math.atan2(d[0], d[1])) / 60.0) % 6

    def wins(s):
        c = s.cells
        return [(c[k], s.times[k], None if k == 0 else dirn(c[k - 1], c[k]),
                 None if k + 1 == len(c) else dirn(c[k], c[k + 1])) for k in range(len(c))]

    def nm(a, b, r) -> str:
        def f(d):
            return "-" if d is None else str((d - r) % 6)
        return f"{f(a)}>{f(b)}"

    out = set()
    fl = [(i, wins(s)) for i, s in enumerate(scheds) if s.appears and len(s.cells) > 1]
    for i, wa in fl:
        for j, wb in fl:
            for ca, ta, ai, ao in wa if i != j else ():
                for cb, tb, bi, bo in wb:
                    m = round((ta - tb) / T)
                    if abs(m) > max_slots:
                        continue
                    if ca == cb:
                        out.add((nm(ai, ao, 0), nm(bi, bo, 0), 0, m, i, j))
                        continue
                    for r in range(6):
                        if math.dist(cent[cb], cent[ca]) < S * 1.01 and dirn(ca, cb) == r:
                            out.add((nm(ai, ao, r), nm(bi, bo, r), 1, m, i, j))
    return out


@pytest.mark.parametrize("set_name", ["strategic_u", "collab_u"])
def test_flown_pairs_are_the_definitions_and_the_rules_allow_them(set_name) -> None:
    """On scenarios spread over the set the screened pairs are the plain reading's, and
    every one is a pair the cell and edge rules allow at its ruled offset: the discrete
    exclusivity and the extraction agree (a wrong rotation or sign breaks this)."""
    setup = setup_of(MODEL, set_name)
    cent = setup.family.lattice.centroids
    n = 0
    for sid in range(0, setup.family.count, setup.family.count // 25):
        scheds = cell_schedules(setup, sid)[1]
        got = {(*p, i, j) for p, i, j in window_pairs(cent, scheds, S, T, 3)}
        assert got == _reference_pairs(cent, scheds, 3)
        for a, b, north, m, _, _ in got:
            rel = Relation("ruled", float(m * S), ruled_at=float(m * S))
            assert allowed(SHAPES[a], SHAPES[b], rel, S, north), (sid, a, b, north, m)
        n += len(got)
    assert n > 500


def test_a_hand_built_reversal_behind_a_leaver() -> None:
    """A leaves cell X South-West one slot before B enters X from the South and turns back:
    the pair (5>4, 0>3) in one cell, B's window one slot after A's (m = −1), and its mirror."""
    lat = setup_of(MODEL, "collab_u").family.lattice
    cent = lat.centroids
    x = int(np.argmin(np.hypot(*cent.T)))

    def step(c: int, d: int) -> int:
        target = cent[c] + S * np.array([math.sin(math.radians(60 * d)),
                                         math.cos(math.radians(60 * d))])
        return int(np.argmin(np.hypot(*(cent - target).T)))

    a_prev = step(x, 2)  # A arrives on track 300°: from the cell South-East of X
    a = CellSchedule((a_prev, x, step(x, 4)), (0.0, T, 2 * T))
    b = CellSchedule((step(x, 3), x, step(x, 3)), (T, 2 * T, 3 * T))
    got = {(p, i, j) for p, i, j in window_pairs(cent, (a, b), S, T, 3)}
    assert (("5>4", "0>3", 0, -1), 0, 1) in got
    assert (("0>3", "5>4", 0, 1), 1, 0) in got


def test_the_witness_flown_past_the_proved_delay_loses_the_target() -> None:
    """On the scenario that flies collab_u's least-distance flown pair, a proof that held to
    30 s: the witness flown at 31 s loses 0.66 nmi, and its bisected crossing has one flight
    keeping it and one losing it, each re-flown here."""
    setup = setup_of(MODEL, "collab_u")
    routes = set_routes(setup, [91510, 91558], pairs=True)
    assert routes.pairs
    rows = [DelayRow(float(d), 2000.0, None, None) for d in range(41)]
    res = _result(rows, 30.0)
    c = delay_crossing(MODEL, setup, res, G, MODEL.aircraft.ground_speed_mps, routes.pairs)
    assert c is not None and c.delay_s == 31.0 and c.scenario in (91510, 91558)
    assert c.hmd_m < TARGET_M <= c.reference_m + 20.0
    assert 30.0 < c.below_s < c.above_s <= c.below_s + 0.01 < 31.0
    late = fly_case(MODEL, c.case)
    assert late.metrics.hmd_m == c.hmd_above_m < TARGET_M
    vals = c.case.values["delay_s"]
    assert [k for k, d in enumerate(vals) if d] == [c.late]
    below = type(c.case)(c.case.kind, "collab_u", c.scenario, None,
                         {"delay_s": tuple(c.below_s if d else 0.0 for d in vals)})
    assert fly_case(MODEL, below).metrics.hmd_m >= TARGET_M


def test_the_flown_witness_at_the_proved_delay_is_checked_against_the_proof() -> None:
    """At the largest proved delay the flown witness must keep the proof's D there: it does
    with the real bound (arb's 1,245.485 m at 30 s, w 3.806 m), and a proof claiming 200 m
    more than that (a seeded tube of width −100 m) is contradicted by the flight."""
    setup = setup_of(MODEL, "collab_u")
    routes = set_routes(setup, [91510], pairs=True)
    rows = [DelayRow(float(d), 2000.0 if d != 30 else 1245.485, None, None)
            for d in range(41)]
    ok = _result(rows, 30.0, 3.806)
    c = delay_crossing(MODEL, setup, ok, G, MODEL.aircraft.ground_speed_mps, routes.pairs or {})
    assert c is not None and c.proved_hmd_m is not None
    assert c.proved_hmd_m >= 1245.485 - 2 * 3.806
    bad = _result(rows, 30.0, -100.0)
    with pytest.raises(ValueError, match="under the proved D"):
        delay_crossing(MODEL, setup, bad, G, MODEL.aircraft.ground_speed_mps, routes.pairs or {})


def test_no_crossing_where_no_flown_pair_loses_the_target() -> None:
    """A proof said to hold to 40 s leaves no delay to try; one said to hold to 5 s finds no
    flown witness losing 0.66 nmi in the next five delays (they are far from it)."""
    setup = setup_of(MODEL, "collab_u")
    routes = set_routes(setup, [91510], pairs=True)
    rows = [DelayRow(float(d), 2000.0, None, None) for d in range(41)]
    for survives in (40.0, 5.0):
        res = _result(rows, survives)
        assert delay_crossing(MODEL, setup, res, G, MODEL.aircraft.ground_speed_mps,
                              routes.pairs or {}) is None


def test_the_written_crossing_is_replayed_by_export_and_simulate(tmp_path, capsys) -> None:
    """The CLI's delay-crossing.json read by its consumers: ``export --case`` flies it to a
    replay file, ``simulate --replay`` reproduces that bit for bit, and the replayed HMD is
    under 0.66 nmi."""
    import json

    from aamverify.cli import main
    from aamverify.cli.separation import _print_crossing

    setup = setup_of(MODEL, "collab_u")
    routes = set_routes(setup, [91510], pairs=True)
    rows = [DelayRow(float(d), 2000.0, None, None) for d in range(41)]
    res = _result(rows, 30.0)
    c = delay_crossing(MODEL, setup, res, G, MODEL.aircraft.ground_speed_mps,
                       routes.pairs or {})
    assert c is not None
    _print_crossing(res, c, str(tmp_path))
    out = capsys.readouterr().out
    assert "scenario 91510" in out and "delay-crossing.json" in out
    replay = tmp_path / "replay.json"
    assert main(["export", "--case", str(tmp_path / "delay-crossing.json"), "--format",
                 "json", "--out", str(replay)]) == 0
    capsys.readouterr()
    assert main(["simulate", "--replay", str(replay), "--json"]) == 0
    got = json.loads(capsys.readouterr().out)
    assert got["identical"] is True and got["hmd_m"] == c.hmd_above_m < TARGET_M
