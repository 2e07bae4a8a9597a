"""The coordination variants flown (aamverify.flight.coordination, docs/coordination.md "Flown"):
the paper's loop unchanged without the table, the rules' effect on the flights the paper's
DAA times out, the log mapped onto the abstraction, and the seeded faults seen in flight."""

from dataclasses import replace
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
import pytest
from committed_rows import assert_flies_the_committed_rows, committed

from aamverify.coordination.mapping import map_events
from aamverify.coordination.vocabulary import EVENTS
from aamverify.errors import InputError
from aamverify.flight import kinds
from aamverify.flight.coordination import (
    FlightMap,
    alert_command,
    coord_array,
    map_flight,
    priority_keys,
    traffic_for,
)
from aamverify.flight.kinematics import resolution_command
from aamverify.model import Coordination, load_model, parse_model

ROOT = Path(__file__).resolve().parents[1]
MODELS = ROOT / "models"
SET = "daa_u1.00nmi"
#: Scenarios the paper's DAA times out in (the committed study's rows say so, checked below).
PAPER_TIMEOUTS = (2205, 3144, 4004, 4682)


def _setup(name: str) -> kinds.FlightSetup:
    return kinds.setup_of(load_model(MODELS / name), SET)


def test_without_the_table_the_rows_are_the_committed_study_bit_for_bit() -> None:
    setup = _setup("paper.toml")
    assert setup.abstraction is None
    ids = (5721, *PAPER_TIMEOUTS)
    assert_flies_the_committed_rows(setup, ids)


def test_both_rules_end_the_paper_timeouts_and_the_flights_map() -> None:
    setup = _setup("coordination.toml")
    assert committed(SET, PAPER_TIMEOUTS)["timeout"].all()
    for sid in PAPER_TIMEOUTS:
        f = kinds.fly_scenario(setup, sid)
        assert not f.metrics.timeout and f.trajectory.arrived.all(), sid
        assert f.mapping is not None and f.mapping.ok, (sid, f.mapping)
        assert f.mapping.mapped.complete
        kinds_seen = [e.kind for e in f.events]
        assert kinds_seen.count("depart") == kinds_seen.count("arrive") == 4
        row = dict(zip(setup.columns, kinds.scenario_row(setup, sid), strict=True))
        assert row["coord_mapped"] == 1 and row["coord_violation"] == ""


def test_sequencing_holds_the_later_aircraft_of_a_shared_destination() -> None:
    f = kinds.fly_scenario(_setup("coordination.toml"), 3144)
    dests = f.scenario.destinations
    holds = [e for e in f.events if e.kind == "hold"]
    assert holds, "scenario 3144 has two aircraft bound for one cell"
    rank = {e.aircraft: e.rank for e in f.events if e.kind == "depart"}
    arrive = {e.aircraft: e.t for e in f.events if e.kind == "arrive"}
    clear = {e.aircraft: e.t for e in f.events if e.kind == "clear"}
    for h in holds:
        ahead = [j for j in rank if j != h.aircraft and dests[j] == dests[h.aircraft]
                 and rank[j] < rank[h.aircraft]]
        assert ahead
        # cleared only once every aircraft ahead of it there has arrived
        assert all(clear[h.aircraft] >= arrive[j] for j in ahead)


def test_the_mapping_finds_a_flight_that_breaks_an_assumption() -> None:
    setup = _setup("coordination.toml")
    f = kinds.fly_scenario(setup, 3144)
    assert f.mapping.ok
    assert {"hold", "forced"} <= {e.kind for e in f.events}
    spacing = setup.model.airspace.cell_spacing_m
    # the log without its first clearance: an arrival that was never cleared in (C6)
    first_clear = next(k for k, e in enumerate(f.events) if e.kind == "clear")
    cut = f.events[:first_clear] + f.events[first_clear + 1:]
    got = map_flight(setup.abstraction, f.trajectory, cut, spacing, spacing)
    assert not got.ok and got.violation.startswith("C6")
    # a hold boundary wider than the orbit: every holder is inside it uncleared (A3)
    got = map_flight(setup.abstraction, f.trajectory, f.events, spacing, 2 * spacing)
    assert not got.ok and got.violation.startswith("A3")
    # no forced manoeuvre allowed at all: the leader's are too many (A2 or C4)
    strict = replace(setup.abstraction, stalls=0)
    got = map_flight(strict, f.trajectory, f.events, spacing, spacing)
    assert not got.ok and got.violation[:2] in ("A2", "C4")


def test_a_leader_that_stops_closing_breaks_a2() -> None:
    setup = _setup("coordination.toml")
    f = kinds.fly_scenario(setup, 29)
    spacing = setup.model.airspace.cell_spacing_m
    tr = f.trajectory
    leader = min((e for e in f.events if e.kind == "depart"), key=lambda e: e.rank).aircraft
    state = tr.state.copy()
    k = 20  # freeze the leader for a cell time early on, outside any forced manoeuvre
    forced = [e.t for e in f.events if e.kind == "forced" and e.aircraft == leader]
    assert not forced or min(forced) > 200
    state[k:k + 200, leader] = state[k, leader]
    frozen = replace(tr, state=state)
    events = tuple(e for e in f.events if not (e.aircraft == leader and e.kind == "forced"))
    got: FlightMap = map_flight(setup.abstraction, frozen, events, spacing, spacing)
    assert not got.ok and got.violation.startswith("A2"), got.violation


@pytest.mark.parametrize("mutant, expect", [
    ("occupied.toml", "timeout"),  # a later aircraft admitted into an occupied destination
    ("reorder.toml", "C1"),  # the order changed at a conflict: flights leave the proof
    ("yield-reorder.toml", "C1"),  # the same fault under the yield rule
    ("toward-reorder.toml", "C1"),  # and under (h)
])
def test_the_seeded_faults_show_in_the_flights(mutant: str, expect: str) -> None:
    setup = kinds.setup_of(load_model(MODELS / "mutants" / "coordination" / mutant), SET)
    flights = [kinds.fly_scenario(setup, sid) for sid in (22, 29, 31, 58)]
    if expect == "timeout":
        assert any(f.metrics.timeout for f in flights)
        # the fault is in the rule, not the log: every admission was into an occupied cell
        # or free, and the proof of exclusivity fails for this file (test_coordination.py)
    else:
        assert all(not f.mapping.ok and f.mapping.violation.startswith(expect)
                   for f in flights)
        assert all(any(e.kind == "reorder" for e in f.events) for f in flights)


def test_the_occupied_fault_of_h_shows_as_c3_in_every_flight() -> None:
    """(h) with ``admission = "on-reaching"``: no timeout in these flights (the DAA keeps the
    two aircraft of a destination apart), but each clears a later aircraft into a destination
    an earlier one has not left: against (h)'s abstraction every log breaks C3, where (h)'s
    own flights map."""
    good = _setup("coordination-yield-toward.toml")
    bad = kinds.setup_of(load_model(MODELS / "mutants" / "coordination" /
                                    "toward-occupied.toml"), SET)
    assert good.abstraction is not None
    for sid in (22, 29, 31, 58):
        f = kinds.fly_scenario(bad, sid)
        got = map_events(good.abstraction, [e for e in f.events if e.kind in EVENTS])
        assert got.violation is not None and got.violation.startswith("C3"), (sid, got)
        own = kinds.fly_scenario(good, sid)
        assert own.mapping is not None and own.mapping.ok, (sid, own.mapping)


def test_yield_ends_the_paper_timeouts_and_the_flights_map() -> None:
    setup = _setup("coordination-yield.toml")
    for sid in PAPER_TIMEOUTS:
        f = kinds.fly_scenario(setup, sid)
        assert not f.metrics.timeout and f.trajectory.arrived.all(), sid
        assert not f.metrics.hmd_violation, sid
        # 4004's holder is pushed inside the hold boundary (A3): counted, not covered
        assert f.mapping is not None
        assert (f.mapping.violation or "")[:2] == ("A3" if sid == 4004 else ""), sid


def test_under_yield_an_aircraft_resolves_against_those_above_it_and_the_last_resort() -> None:
    rows = np.array([[0.0, 0.0, 0, 40], [0.0, 3000.0, 0, -40], [1000.0, 0.0, 40, 0],
                     [0.0, -9000.0, 0, 40]])
    rank = np.array([2, 0, 3, 1])
    arrived = np.array([False, False, False, True])
    yld = coord_array(Coordination(resolutions="yield"), 4000.0)
    traffic, ids = traffic_for(rows, arrived, 0, rank, yld, 1852.0)
    # 1 outranks 0; 2 is below it but within DTHR; 3 outranks it but has arrived
    assert list(ids) == [1, 2] and (traffic == rows[[1, 2]]).all()
    assert list(traffic_for(rows, arrived, 1, rank, yld, 1852.0)[1]) == []  # the leader: none
    assert list(traffic_for(rows, arrived, 0, rank, yld, 500.0)[1]) == [1]
    # a nearer last resort (variant (f)): 2 at 1,000 m is kept at 0.9 DTHR, not at 0.5 DTHR
    near = coord_array(Coordination(resolutions="yield", last_resort_dthr=0.5), 4000.0)
    assert list(traffic_for(rows, arrived, 0, rank, near, 1852.0)[1]) == [1]
    near = coord_array(Coordination(resolutions="yield", last_resort_dthr=0.9), 4000.0)
    assert list(traffic_for(rows, arrived, 0, rank, near, 1852.0)[1]) == [1, 2]
    # without the rule: every other unarrived aircraft, as the paper's loop sees them
    both = coord_array(Coordination(resolutions="priority"), 4000.0)
    assert list(traffic_for(rows, arrived, 1, rank, both, 1852.0)[1]) == [0, 2]


def test_the_nearer_last_resort_alongside_only() -> None:
    """Variant (g): 0.9 DTHR for an aircraft flying within 15 degrees of one's track, DTHR
    for the rest; at the default 180 degrees every aircraft gets the nearer radius, as in (f)."""
    rank = np.array([0, 1])
    arrived = np.zeros(2, dtype=bool)

    def seen(deg: float, along: float, dist: float = 1750.0) -> bool:
        psi = np.radians(deg)
        rows = np.array([[0.0, 0.0, 0.0, 44.4],
                         [dist, 0.0, 44.4 * np.sin(psi), 44.4 * np.cos(psi)]])
        c = coord_array(Coordination(resolutions="yield", last_resort_dthr=0.9,
                                     last_resort_alongside_deg=along), 4000.0)
        return list(traffic_for(rows, arrived, 0, rank, c, 1852.0)[1]) == [1]

    assert not seen(0.0, 180.0) and not seen(90.0, 180.0)  # (f): 1,750 m > 0.9 DTHR
    assert not seen(10.0, 15.0) and not seen(-14.9, 15.0)  # alongside: 0.9 DTHR
    assert seen(15.1, 15.0) and seen(60.0, 15.0) and seen(180.0, 15.0)  # the rest: DTHR
    assert not seen(60.0, 15.0, 1853.0)  # beyond DTHR nobody is seen
    assert seen(0.0, 15.0, 1600.0)  # within 0.9 DTHR everybody is


def test_alongside_clears_the_near_rules_recovery_losses() -> None:
    """(f)'s HMD losses at 1.0 nmi in 30,000 ``daa_rec1.00nmi`` flights (a regular that saw the
    crossing intruder only at 0.9 DTHR; 73175 and 222588 are images of 57701 and 201411)."""
    near = kinds.setup_of(load_model(MODELS / "coordination-yield-free-near.toml"),
                          "daa_rec1.00nmi")
    along = kinds.setup_of(load_model(MODELS / "coordination-yield-free-alongside.toml"),
                           "daa_rec1.00nmi")
    for sid in (57701, 170707, 201411):
        before, after = kinds.fly_scenario(near, sid), kinds.fly_scenario(along, sid)
        assert before.metrics.hmd_violation and before.metrics.hmd_m < 1222.32, sid
        assert not after.metrics.hmd_violation and after.metrics.hmd_m > 1222.32, sid


def test_a_last_resort_angle_needs_a_nearer_last_resort() -> None:
    text = ('model = "paper.toml"\n[coordination]\nresolutions = "yield"\n'
            "last_resort_alongside_deg = 15\n")
    with pytest.raises(InputError, match="last_resort_alongside_deg = 15.0 is not allowed here"):
        parse_model(text, str(MODELS / "x.toml"))


def test_under_yield_the_leader_keeps_its_path_where_the_others_give_way() -> None:
    """Scenario 4004 (a paper timeout): the leader's DAA sees no traffic beyond DTHR, so it
    is never alerted there; in the paper's loop the same aircraft is."""
    setup = _setup("coordination-yield.toml")
    f = kinds.fly_scenario(setup, 4004)
    leader = min((e for e in f.events if e.kind == "depart"), key=lambda e: e.rank).aircraft
    paper = kinds.fly_scenario(_setup("paper.toml"), 4004)
    for flight, alerted in ((f, False), (paper, True)):
        tr = flight.trajectory
        alone = _alone(tr, leader, 1852.0)
        assert alone.sum() > 100
        assert (tr.alert[:len(alone)][alone, leader] > 0).any() == alerted


def _alone(tr, i: int, dthr: float) -> np.ndarray:
    """The instants at which every other present aircraft is farther than ``dthr`` from
    ``i``."""
    end = int(tr.end_step[i])
    out = np.ones(end, dtype=bool)
    for j in range(tr.state.shape[1]):
        if j == i:
            continue
        k = np.arange(end)
        d = np.hypot(*(tr.state[:end, j, :2] - tr.state[:end, i, :2]).T)
        present = (k < tr.end_step[j]) & ~np.isnan(d)
        out &= ~present | (d >= dthr)
    return out


def test_free_band_turns_to_the_nearest_non_conflict_range_where_daidalus_offers_none() -> None:
    """Scenario 4705's lower aircraft: its track a hair left of North, DAIDALUS's ranges MID
    across North and NEAR on the right, no resolution either way (indexOf picks the range
    right of North; the left search stops there, the right one half a turn away)."""
    deg = np.radians
    psi = 2 * np.pi - 5e-14
    lo = deg(np.array([0.0, 13.0, 193.0, 338.0]))
    hi = deg(np.array([13.0, 193.0, 338.0, 360.0]))
    rg = np.array([2, 3, 0, 2])  # MID, NEAR, NONE, MID
    w, dt = deg(6.5), 1.0
    free = coord_array(Coordination(resolutions="yield", saturated="free-band"), 4000.0)
    held = coord_array(Coordination(resolutions="yield"), 4000.0)
    assert alert_command(psi, np.inf, -np.inf, lo, hi, rg, held, w, dt, 0.0) == (0, 0.0)
    assert alert_command(psi, np.inf, -np.inf, lo, hi, rg, free, w, dt, 0.0) == (-1, 1.0)
    # the nearest edge either way, clockwise on a tie; no free range: hold
    assert alert_command(deg(100.0), np.inf, -np.inf, lo, hi, rg, free, w, dt, 0.0)[0] == 1
    assert alert_command(deg(265.5), np.inf, -np.inf, lo[[1, 3]], hi[[1, 3]],
                         np.array([3, 3]), free, w, dt, 0.0) == (0, 0.0)
    tie = (deg(np.array([0.0, 90.0, 270.0])), deg(np.array([90.0, 270.0, 360.0])),
           np.array([0, 3, 0]))
    assert alert_command(deg(180.0), np.inf, -np.inf, *tie, free, w, dt, 0.0)[0] == 1
    # a resolution DAIDALUS gives, or none needed (NaN): the paper's command, either file
    for right, left in ((deg(20.0), -np.inf), (np.inf, deg(300.0)), (np.nan, np.nan)):
        for c in (free, held):
            assert (alert_command(psi, right, left, lo, hi, rg, c, w, dt, 0.0)
                    == resolution_command(psi, right, left, w, dt))


def test_toward_destination_takes_the_resolution_nearer_the_destination() -> None:
    """Variant (h): of DAIDALUS's two resolutions, the one nearer the bearing to the ownship's
    destination (right on a tie); one resolution or none: the paper's command."""
    deg = np.radians
    w, dt = deg(6.5), 1.0
    lo, hi, rg = deg(np.array([0.0])), deg(np.array([360.0])), np.array([0])
    side = coord_array(Coordination(resolutions="yield", resolution_side="toward-destination"),
                       4000.0)
    paper = coord_array(Coordination(resolutions="yield"), 4000.0)
    psi, right, left = deg(90.0), deg(130.0), deg(40.0)
    for bearing, want in ((deg(0.0), -1), (deg(60.0), -1), (deg(100.0), 1), (deg(180.0), 1),
                          (deg(265.0), 1), (deg(85.0), 1)):  # 85: 45 either way, a tie
        assert alert_command(psi, right, left, lo, hi, rg, side, w, dt, bearing)[0] == want
        assert (alert_command(psi, right, left, lo, hi, rg, paper, w, dt, bearing)
                == resolution_command(psi, right, left, w, dt))
    for r, lf in ((right, -np.inf), (np.inf, left), (np.nan, np.nan)):
        assert (alert_command(psi, r, lf, lo, hi, rg, side, w, dt, deg(0.0))
                == resolution_command(psi, r, lf, w, dt))


def test_free_track_turns_home_inside_its_free_range() -> None:
    """Variant (i): alerted with no resolution needed (NaN), turn toward the destination the
    way that stays in the free range the track is in (merged across North), or to its edge
    nearest the destination; the paper's and (h)'s command holds the track."""
    deg = np.radians
    w, dt = deg(6.5), 1.0
    home = coord_array(Coordination(resolutions="yield", free_track="toward-destination"),
                       4000.0)
    paper = coord_array(Coordination(resolutions="yield"), 4000.0)
    # a conflict band 20..100 deg (MID); free from 100 round to 20 across North (two ranges)
    lo, hi = deg(np.array([0.0, 20.0, 100.0])), deg(np.array([20.0, 100.0, 360.0]))
    rg = np.array([0, 2, 0])
    psi = deg(110.0)

    def cmd(bearing: float, c=home, track: float = psi) -> tuple[int, float]:
        return alert_command(track, np.nan, np.nan, lo, hi, rg, c, w, dt, deg(bearing))

    assert cmd(0.0) == (1, 1.0)  # home at North: clockwise, the long way, never the band
    assert cmd(10.0)[0] == 1  # across North, in the merged range
    assert cmd(80.0)[0] == -1  # inside the band: to the nearer edge (100, counter-clockwise)
    assert cmd(60.0)[0] == 1  # both edges 40 deg away: clockwise
    assert cmd(30.0)[0] == 1  # nearer the band's other edge (20): clockwise round
    assert cmd(110.0) == (0, 0.0)  # already there
    s, tt = cmd(112.0)
    assert s == 1 and tt == pytest.approx(deg(2.0) / w)  # nearly there: a part step
    assert cmd(0.0, paper) == (0, 0.0)  # the paper: hold
    assert cmd(0.0, home, deg(50.0)) == (0, 0.0)  # a track in the band: hold (no free range)
    free = (deg(np.array([0.0])), deg(np.array([360.0])), np.array([0]))
    assert alert_command(psi, np.nan, np.nan, *free, home, w, dt, deg(60.0))[0] == -1


def test_free_track_needs_a_priority_or_yield_rule() -> None:
    text = 'model = "paper.toml"\n[coordination]\nfree_track = "toward-destination"\n'
    with pytest.raises(InputError, match='free_track = "toward-destination" is not allowed'):
        parse_model(text, str(MODELS / "x.toml"))


def test_toward_destination_needs_a_priority_or_yield_rule() -> None:
    text = 'model = "paper.toml"\n[coordination]\nresolution_side = "toward-destination"\n'
    with pytest.raises(InputError, match='resolution_side = "toward-destination" is not'):
        parse_model(text, str(MODELS / "x.toml"))


def test_free_band_keeps_the_yield_losses_and_timeout_clear() -> None:
    """(d)'s two HMD losses at 1.0 nmi (4705: 1,109.5 m; 29852: 984.6 m) and its full-set
    timeout 6449 (a strict xfail of properties/test_coordinated_daa.py), flown under (e)."""
    yld, free = _setup("coordination-yield.toml"), _setup("coordination-yield-free.toml")
    for sid in (4705, 29852, 6449):
        before, after = kinds.fly_scenario(yld, sid), kinds.fly_scenario(free, sid)
        assert before.metrics.hmd_violation or before.metrics.timeout, sid
        assert not after.metrics.hmd_violation and not after.metrics.timeout, sid
        assert after.metrics.hmd_m > 1800.0, sid


@pytest.mark.parametrize("table", ['resolutions = "daidalus"\nsequencing = "priority"', ""])
def test_free_band_needs_a_priority_or_yield_rule(table: str) -> None:
    text = f'model = "paper.toml"\n[coordination]\n{table}\nsaturated = "free-band"\n'
    with pytest.raises(InputError, match='saturated = "free-band" is not allowed here'):
        parse_model(text, str(MODELS / "x.toml"))


def test_a_last_resort_radius_needs_the_yield_rule() -> None:
    text = ('model = "paper.toml"\n[coordination]\nresolutions = "priority"\n'
            "last_resort_dthr = 0.9\n")
    with pytest.raises(InputError, match="last_resort_dthr = 0.9 is not allowed here"):
        parse_model(text, str(MODELS / "x.toml"))


def test_holders_anywhere_fly_the_near_rows_and_map_their_pushed_holders() -> None:
    """``uncleared = "anywhere"`` changes the abstraction, not the flight: (f)'s committed
    rows in which a holder was pushed inside the hold boundary (A3) fly again to the same
    values in every column but the mapping's, and now map."""
    folder = ROOT / "reports" / "coordination" / "yield-free-near-daa_u1.00nmi"
    rows = pq.read_table(folder / "scenarios.parquet").to_pandas().set_index("scenario")
    pushed = rows.index[rows["coord_violation"].str.contains("inside the hold boundary")]
    setup = _setup("coordination-yield-free-near-anywhere.toml")
    assert setup.abstraction is not None and setup.abstraction.inside
    for sid in pushed[:3]:
        row = dict(zip(setup.columns, kinds.scenario_row(setup, int(sid)), strict=True))
        assert row["coord_mapped"] == 1 and row["coord_violation"] == "", sid
        for col, value in row.items():
            if col not in ("scenario", "coord_mapped", "coord_violation"):
                assert repr(value) == repr(type(value)(rows.loc[sid, col])), (sid, col)


def test_holders_anywhere_needs_sequencing() -> None:
    text = 'model = "paper.toml"\n[coordination]\nresolutions = "yield"\nuncleared = "anywhere"\n'
    with pytest.raises(InputError, match='uncleared = "anywhere" is not allowed here'):
        parse_model(text, str(MODELS / "x.toml"))


def test_priority_keys_are_one_strict_order() -> None:
    o = np.array([[0.0, 0.0], [0.0, 0.0], [1000.0, 0.0]])
    d = np.array([[0.0, 8000.0], [0.0, 4000.0], [1000.0, 4000.0]])
    eta = priority_keys(Coordination(), o, d, np.zeros(3), np.full(3, 40.0), 1.0, 7)
    assert list(eta) == [2, 0, 1]  # nearest first, ties by id
    late = priority_keys(Coordination(), o, d, np.array([0.0, 300.0, 0.0]), np.full(3, 40.0),
                         1.0, 7)
    assert list(late) == [1, 2, 0]  # a departure 300 s late counts in its key
    ids = priority_keys(Coordination(priority="id"), o, d, np.zeros(3), np.full(3, 40.0), 1.0, 7)
    assert list(ids) == [0, 1, 2]
    rnd = [tuple(priority_keys(Coordination(priority="random-at-departure"), o, d,
                               np.zeros(3), np.full(3, 40.0), 1.0, s)) for s in range(20)]
    assert all(sorted(r) == [0, 1, 2] for r in rnd) and len(set(rnd)) > 1


def test_coordination_needs_the_stateful_bands(tmp_path: Path) -> None:
    base = (MODELS / "paper.toml").read_text()
    model = tmp_path / "m.toml"
    model.write_text(base.replace("bands_hysteresis = true", "bands_hysteresis = false")
                     + '\n[coordination]\nresolutions = "priority"\n')
    assert "bands_hysteresis = false" in model.read_text()
    with pytest.raises(InputError, match="bands_hysteresis = true"):
        kinds.setup_of(load_model(model), SET)
