"""The DAA recovery sets (docs/sim.md, "daa_rec choices"): the intruder's late appearance, the
regulars on their plans, assumptions 1-5 on when alerts are obeyed, the three resume
criteria, outputs and bad input. Hand-made flights isolate one rule each."""

import json
import math

import numpy as np
import pytest

from aamverify.cli import main
from aamverify.errors import InputError
from aamverify.flight.cells import CellSchedule, fly_schedules
from aamverify.flight.kinds import fly_scenario, scenario_row, setup_of
from aamverify.flight.recovery import (
    MODE_ABSENT,
    MODE_DAA,
    MODE_DESTINATION,
    MODE_NEIGHBOUR,
    MODE_PATH,
    MODE_PLAN,
    RecoveryRules,
    _cell_of,
    _choose_resume,
    fly_recovery,
)
from aamverify.flight.schedules import recovery_schedules
from aamverify.model import load_model

MODEL = load_model(None)
SETUP = setup_of(MODEL, "daa_rec1.00nmi")


def fly_rec_scenario(setup, sid):
    """``(scenario, recovery flight, metrics)`` of the campaign's flight of a scenario."""
    f = fly_scenario(setup, sid)
    return f.scenario, f.recovery, f.metrics
FAM = SETUP.family
LAT = FAM.lattice
FP = SETUP.flight
T = LAT.spacing / FP.speed_mps
C = LAT.centroids
FAR = ((60_000.0, 60_000.0), (120_000.0, 120_000.0))  # an intruder no one ever meets
NB = np.ascontiguousarray(LAT.neighbour_table)
HALF = LAT.spacing / 2


def sched(*cells):
    return CellSchedule(tuple(cells), tuple(k * T for k in range(len(cells))))


def fly(schedules, intruder, **rules):
    return fly_recovery(LAT, tuple(schedules), intruder, FP, SETUP.daa_params,
                        RecoveryRules(**rules))


def same_as_plan(flight, plan, i):
    """Aircraft ``i`` of a recovery flight flew bit for bit what ``fly_schedules`` flies."""
    a, b = flight.trajectory, plan.trajectory
    e = int(b.end_step[i])
    return (a.end_step[i] == e and a.arrived[i] == b.arrived[i]
            and np.array_equal(a.state[: e + 1, i], b.state[: e + 1, i])
            and np.array_equal(a.turn[:e, i], b.turn[:e, i])
            and np.array_equal(a.turn_time[:e, i], b.turn_time[:e, i]))


def deviated_at(flight):
    """``(K+1, n)``: regular j had obeyed an alert before instant k (oracle of choice 5)."""
    dev = flight.mode == MODE_DAA
    before = np.zeros_like(dev)
    before[1:] = np.cumsum(dev, axis=0)[:-1] > 0
    before[:, -1] = False  # the intruder is never "deviated"
    return before


def present(flight):
    tr = flight.trajectory
    k = np.arange(tr.state.shape[0])[:, None]
    return (k >= tr.start_step[None, :]) & (k < tr.end_step[None, :])


# --- the intruder's appearance and the regulars' plans ----------------------------------------


def test_intruder_absent_before_30_s_then_at_its_origin_heading_for_its_destination():
    scenario, flight, m = fly_rec_scenario(SETUP, 5)
    tr = flight.trajectory
    mission = scenario.missions[-1]
    assert np.isnan(tr.state[:30, 3]).all() and (flight.mode[:30, 3] == MODE_ABSENT).all()
    assert tr.state[30, 3, :2] == pytest.approx(C[mission.origin])
    d = C[mission.destination] - C[mission.origin]
    assert tr.state[30, 3, 2] == pytest.approx(math.atan2(d[0], d[1]) % (2 * math.pi))
    assert tr.start_step[3] == 30 and flight.start_s.tolist() == [0, 0, 0, 30]
    # its flight time counts from its appearance, its CPA only from then
    assert m.flight_time_s[3] == tr.end_time_s[3] - 30
    assert m.cpa[3].time_s >= 30
    # nobody's DAA saw it before: the regulars fly their plans up to 30 s
    plan = fly_schedules(LAT, flight.schedules, FP)
    assert np.array_equal(tr.state[:31, :3], plan.trajectory.state[:31, :3])
    assert not flight.obey[:30].any()


def test_appearance_rounds_up_to_a_decision_instant():
    flight = fly([sched(7, 1, 0, 4, 13)], FAR, appear_time_s=30.2)
    assert flight.trajectory.start_step[1] == 31


def test_regulars_without_a_conflict_fly_exactly_their_strategic_plan():
    """Triple 1 meets no alert; with an intruder present but never near, every regular flies
    bit for bit its strategic flight (same reference, same tracking commands)."""
    sch = recovery_schedules(FAM, 27, T)
    flight = fly(sch, FAR)
    plan = fly_schedules(LAT, sch, FP)
    assert flight.obey[30:, :3][present(flight)[30:, :3]].all()  # alerts would be obeyed
    assert not flight.deviated.any() and (flight.trajectory.alert[:, :3] < 2).all()
    assert all(same_as_plan(flight, plan, i) for i in range(3))
    assert flight.track_error_m == pytest.approx(plan.track_error_m)


@pytest.mark.parametrize("sid", [0, 1000, 123456, 373679])
def test_a_regular_that_never_deviates_flies_its_plan_in_real_scenarios(sid):
    _, flight, _ = fly_rec_scenario(SETUP, sid)
    plan = fly_schedules(LAT, flight.schedules, FP)
    for i in range(3):
        assert flight.deviated[i] == (flight.mode[:, i] == MODE_DAA).any()
        if not flight.deviated[i]:
            assert same_as_plan(flight, plan, i)
        else:  # one that obeyed has left its reference
            assert not same_as_plan(flight, plan, i)


def test_the_regulars_plans_are_their_triples_proved_plans():
    from aamverify.flight.schedules import strategic_plan

    scenario = FAM.unrank(1000)
    plan = strategic_plan(FAM.regular, 1000 // 27)
    sch = recovery_schedules(FAM, 1000, T)
    assert tuple(s.cells for s in sch) == tuple(tuple(p) for p in plan.paths)
    assert [s.cells[0] for s in sch] == [m.origin for m in scenario.missions[:3]]
    assert all(s.times == tuple(k * T for k in range(len(s.cells))) for s in sch)


# --- assumptions 1-5: when alerts are obeyed -------------------------------------------------


def test_assumption_1_alerts_between_regulars_on_plan_are_ignored():
    """Triple 0's regulars raise corrective alerts against each other on their plans; while
    no intruder is present (it appears only at 990 s) they are shown and ignored."""
    sch = recovery_schedules(FAM, 0, T)
    flight = fly(sch, FAR, appear_time_s=990.0)
    assert (flight.trajectory.alert[:, :3] >= 2).any()  # DAA is active and alerts
    assert not flight.obey[:990].any() and not flight.deviated.any()
    plan = fly_schedules(LAT, sch, FP)
    assert all(same_as_plan(flight, plan, i) for i in range(3))


def test_assumption_5_with_an_intruder_anywhere_every_alert_is_obeyed():
    """The same regulars with the intruder present (far away, meeting no one): the central
    system has announced it, so the regulars obey the alerts they raise against each other
    ("global" rule); the "pairwise" variant, which obeys only alerts involving the intruder or
    a deviated regular, leaves them on their plans."""
    sch = recovery_schedules(FAM, 0, T)
    glob = fly(sch, FAR)
    pair = fly(sch, FAR, obey="pairwise")
    assert (glob.trajectory.alert[:, 3] < 2).all()  # the intruder alerts no one
    assert glob.deviated[:3].any()
    assert not pair.deviated.any()
    plan = fly_schedules(LAT, sch, FP)
    assert all(same_as_plan(pair, plan, i) for i in range(3))


def test_assumption_3_a_regular_obeys_an_alert_against_the_intruder():
    """One regular flying 7 -> 13 through the centre, the intruder head-on from 13: the regular
    avoids it (even under the pairwise rule, which ignores nothing that involves the
    intruder), and both keep more than DTHR·0.9 apart."""
    for obey in ("global", "pairwise"):
        flight = fly([sched(7, 1, 0, 4, 13)], (C[13], C[7]), obey=obey)
        assert flight.deviated[0] and (flight.mode[:, 1] == MODE_DAA).any()
        first = int(np.argmax(flight.mode[:, 0] == MODE_DAA))
        assert first > 30 and flight.trajectory.alert[first, 0] >= 2
        assert flight.trajectory.arrived.all()


def test_assumption_4_deviated_regulars_keep_alerts_obeyed_after_the_intruder_left():
    """The global rule, as an oracle over whole flights: an aircraft obeys at instant k iff
    the intruder is present or a regular that deviated before k is still flying; once the
    intruder has arrived this is assumption 4 alone, and when the deviated regulars have
    arrived too, the regulars still on plan ignore alerts again."""
    seen_after_intruder = seen_ignored_again = 0
    for sid in (0, 1000, 84871, 111962):
        _, flight, _ = fly_rec_scenario(SETUP, sid)
        pres = present(flight)
        dev = deviated_at(flight) & pres
        want = pres[:, 3:4] | dev.any(axis=1, keepdims=True)
        assert np.array_equal(flight.obey[pres], np.broadcast_to(want, pres.shape)[pres])
        gone = np.arange(len(pres)) >= flight.trajectory.end_step[3]
        seen_after_intruder += int((gone[:, None] & pres & flight.obey).sum())
        seen_ignored_again += int((gone[:, None] & pres & ~flight.obey).sum())
    assert seen_after_intruder > 0 and seen_ignored_again > 0


def test_pairwise_rule_oracle():
    for sid in (0, 1000):
        scenario = FAM.unrank(sid)
        sch = recovery_schedules(FAM, sid, T)
        intr = (C[scenario.missions[3].origin], C[scenario.missions[3].destination])
        flight = fly(sch, intr, obey="pairwise")
        pres = present(flight)
        dev = deviated_at(flight) & pres
        for k in range(pres.shape[0]):
            for i in np.flatnonzero(pres[k]):
                others = [j for j in np.flatnonzero(pres[k]) if j != i]
                want = i == 3 or dev[k, i] or any(j == 3 or dev[k, j] for j in others)
                assert flight.obey[k, i] == want


def test_assumption_2_after_a_central_failure_every_alert_is_obeyed_for_good():
    sch = recovery_schedules(FAM, 0, T)
    flight = fly(sch, FAR, appear_time_s=990.0, central_failure_s=10.0)
    pres = present(flight)
    assert not flight.obey[:10].any()
    assert flight.obey[10:][pres[10:]].all()
    assert flight.deviated[:3].any()  # the alerts ignored without the failure now count


def test_an_intruder_outside_the_lattice_is_avoided_before_it_enters():
    """A regular along the outer ring (7 8 9 10 11) and the intruder coming from beyond the
    excursion disc: the regular starts its avoidance while the intruder is still outside every
    cell (the paper's protective measure)."""
    flight = fly([sched(7, 8, 9, 10, 11)], ((16_000.0, 4_000.0), (-20_000.0, 4_000.0)))
    tr = flight.trajectory
    first = int(np.argmax(flight.mode[:, 0] == MODE_DAA))
    assert flight.deviated[0] and first > 0
    assert LAT.cell_of_point(*tr.state[first, 1, :2]) is None


# --- the three resume criteria ---------------------------------------------------------------

PATH = np.array([7, 1, 0, 4, 13], dtype=np.int64)


def choose(x, y, track_deg, prog=0, path=PATH):
    return _choose_resume(x, y, math.radians(track_deg), prog, path, len(path),
                          np.ascontiguousarray(C), NB, HALF)


def test_criterion_1_in_a_path_cell_continue_to_the_next_centroid():
    x, y = C[0] + (800.0, 300.0)  # in cell 0, any heading
    assert choose(x, y, 200.0, prog=1) == (MODE_PATH, 3, 2)
    assert choose(*C[13], 90.0, prog=2) == (MODE_PATH, 4, 4)  # the destination cell
    # a path cell behind the progress is no continuation: cell 1 with progress at cell 4
    x1, y1 = C[1] + (100.0, 0.0)
    assert choose(x1, y1, 180.0, prog=3)[0] != MODE_PATH


def test_criterion_2_a_neighbour_on_the_path_ahead_furthest_along():
    x, y = C[3] + (-900.0, 0.0)  # cell 3: off the path, neighbour of 0 and 4
    assert _cell_of(x, y, np.ascontiguousarray(C), HALF) == 3
    assert choose(x, y, 270.0, prog=1) == (MODE_NEIGHBOUR, 3, 1)  # 0 and 4 ahead: 4 is further
    assert choose(x, y, 350.0, prog=1) == (MODE_NEIGHBOUR, 2, 1)  # only 0 ahead (at 308°)


def test_criterion_3_otherwise_straight_to_the_destination():
    x, y = C[3] + (-900.0, 0.0)
    assert choose(x, y, 90.0, prog=1) == (MODE_DESTINATION, 4, 1)  # 0 and 4 behind it
    x, y = C[10]  # no path cell near
    assert choose(x, y, 270.0, prog=1)[0] == MODE_DESTINATION
    assert choose(20_000.0, 0.0, 270.0, prog=1)[0] == MODE_DESTINATION  # outside the lattice


def test_a_flown_resume_rejoins_the_path_through_its_centroids():
    """The head-on case: after avoiding, the regular resumes by criterion 1 and passes (within
    the capture radius) every later centroid of its path in order, then arrives."""
    flight = fly([sched(7, 1, 0, 4, 13)], (C[13], C[7]), obey="pairwise")
    tr = flight.trajectory
    assert flight.resumes[0, 0] >= 1 and tr.arrived[0]
    last_resume = int(np.flatnonzero(flight.mode[:, 0] == MODE_DAA)[-1]) + 1
    assert flight.mode[last_resume, 0] == MODE_PATH
    _, xy = tr.dense(8)
    k0 = last_resume * 8
    cell = LAT.cell_of_point(*tr.state[last_resume, 0, :2])
    rest = list(PATH[list(PATH).index(cell) + 1:])
    times = [int(np.nanargmin(np.hypot(*(xy[k0:, 0] - C[c]).T))) for c in rest]
    dists = [float(np.nanmin(np.hypot(*(xy[k0:, 0] - C[c]).T))) for c in rest]
    assert times == sorted(times) and max(dists) <= FP.capture_radius_m + 1e-6


def test_modes_are_recorded_and_counted():
    _, flight, _ = fly_rec_scenario(SETUP, 0)
    mode = flight.mode
    assert set(np.unique(mode[:, 3])) <= {MODE_ABSENT, MODE_DAA, MODE_DESTINATION}
    assert (mode[:30, :3] == MODE_PLAN).all()
    for i in range(3):
        col = mode[:, i]
        starts = (col[1:] != col[:-1]) & (col[:-1] == MODE_DAA) & (col[1:] >= MODE_PATH)
        counts = [int((starts & (col[1:] == md)).sum())
                  for md in (MODE_PATH, MODE_NEIGHBOUR, MODE_DESTINATION)]
        assert counts == flight.resumes[i].tolist()


# --- campaign rows, the CLI, bad input -------------------------------------------------------


def test_campaign_row_has_the_daa_columns_and_the_recovery_counts():
    row = dict(zip(SETUP.columns, scenario_row(SETUP, 0), strict=True))
    _, flight, m = fly_rec_scenario(SETUP, 0)
    assert row["hmd_m"] == m.hmd_m and row["v3_flight_time_s"] == m.flight_time_s[3]
    assert row["regulars_deviated"] == int(flight.deviated.sum())
    assert [row[f"resumes_criterion{k}"] for k in (1, 2, 3)] == flight.resumes.sum(0).tolist()
    assert row["chain"] in ("none", "linear", "loop", "other")
    assert SETUP.columns[: 47] == setup_of(MODEL, "daa_u1.00nmi").columns[:47]


def test_dthr_of_the_set():
    assert setup_of(MODEL, "daa_rec0.66nmi").dthr_nmi == 0.66
    assert SETUP.dthr_nmi == 1.0 and SETUP.rules == RecoveryRules(30.0)


@pytest.mark.slow
def test_campaign_run_cli(tmp_path, capsys):
    import pyarrow.parquet as pq

    out = tmp_path / "c"
    code = main(["campaign", "run", "--set", "daa_rec0.66nmi", "--limit", "3", "--workers",
                 "1", "--out", str(out), "--json"])
    summary = json.loads(capsys.readouterr().out)
    assert code == 0 and summary["scenarios"] == 3 and "recovery" in summary
    table = pq.read_table(out / "scenarios.parquet")
    setup = setup_of(MODEL, "daa_rec0.66nmi")
    assert table.column_names == list(setup.columns)
    assert table.column("hmd_m").to_pylist() == [scenario_row(setup, i)[1] for i in range(3)]


def test_simulate_daa_shows_a_recovery_scenario(tmp_path, capsys):
    png = tmp_path / "s.png"
    code = main(["simulate", "daa", "--set", "daa_rec1.00nmi", "--scenario", "0", "--plot",
                 str(png), "--json"])
    data = json.loads(capsys.readouterr().out)
    assert code == 0 and png.stat().st_size > 10_000
    intruder = data["aircraft"][3]
    assert intruder["role"] == "intruder" and intruder["appears_s"] == 30
    assert intruder["trajectory"]["rows"][0][0] == 30
    assert data["aircraft"][0]["trajectory"]["columns"][-1] == "mode"
    assert {r[-1] for r in data["aircraft"][1]["trajectory"]["rows"]} >= {"plan", "daa"}


@pytest.mark.parametrize("rules, fragment", [
    (RecoveryRules(obey="sometimes"), "obey rule 'sometimes'"),
    (RecoveryRules(appear_time_s=-1.0), "appear time -1.0 s"),
    (RecoveryRules(appear_time_s=1000.0), "appear time 1000.0 s"),
    (RecoveryRules(central_failure_s=math.nan), "central failure time"),
    (RecoveryRules(central_failure_s=-5.0), "central failure time"),
])
def test_bad_rules(rules, fragment):
    with pytest.raises(InputError, match=fragment):
        fly([sched(7, 1, 0, 4, 13)], FAR, **rules.__dict__)


def test_bad_schedules_and_points():
    late = CellSchedule((7, 1, 0), (5.0, 5 + T, 5 + 2 * T))
    with pytest.raises(InputError, match="must start at t = 0"):
        fly([late], FAR)
    with pytest.raises(InputError, match="at least one regular"):
        fly([], FAR)
    with pytest.raises(InputError, match="finite"):
        fly([sched(7, 1, 0)], ((math.nan, 0.0), (0.0, 0.0)))
    with pytest.raises(InputError):
        fly([sched(7, 1, 99)], FAR)


@pytest.mark.parametrize("argv, fragment", [
    (["--scenario", "373680"], "373680"),
    (["--scenario", "0", "--dthr-nmi", "0.5"], "--dthr-nmi 0.5"),
    (["--scenario", "0", "--aircraft", "3"], "--aircraft 3"),
])
def test_simulate_bad_input_one_line_exit_2(capsys, argv, fragment):
    code = main(["simulate", "daa", "--set", "daa_rec1.00nmi", *argv])
    err = capsys.readouterr().err
    assert code == 2 and fragment in err and len(err.strip().splitlines()) == 1
