"""Stateful DAA (hysteresis of alerts, bands and resolutions): DAIDALUS's own stateful answers,
hand-made sequences isolating each rule of daa-spec's section, and the closed loop against the
loop DAIDALUS flew."""

import dataclasses
import gzip
import json
import math
from functools import cache
from pathlib import Path

import numpy as np
import pytest

from aamverify.cli import main
from aamverify.daa.conformance import Series, Step, compute_series, read_series, score_series
from aamverify.daa.kernels import params_array
from aamverify.flight.kinds import fly_scenario, setup_of
from aamverify.model import load_model

DATA = Path(__file__).resolve().parent / "data" / "daidalus"
FILES = {0.66: "hysteresis-0.66nmi.jsonl.gz", 1.0: "hysteresis-1.00nmi.jsonl.gz"}
SETS = {0.66: "daa_u0.66nmi", 1.0: "daa_u1.00nmi"}
V = 44.4


@cache
def params(dthr: float = 0.66):
    m = load_model(None)
    return params_array(m.daa, dthr, m.aircraft.ground_speed_mps, m.aircraft.turn_rate_deg_s)


@cache
def series_of(dthr: float) -> tuple[Series, ...]:
    return tuple(read_series(DATA / FILES[dthr], time_backwards="reset"))


# ------------------------------------------------------------------------------------------
# DAIDALUS's stateful answers.


@pytest.mark.parametrize("dthr", [0.66, 1.0])
def test_stateful_conformance_meets_the_targets(dthr):
    series = series_of(dthr)
    results = [compute_series(s, params(dthr)) for s in series]
    score = score_series(series, results)
    assert score["steps"] == sum(len(s.steps) for s in series) > 24000
    assert score["levels"]["percent"] == 100.0
    for key in ("bands", "resolutions", "recovery"):
        assert score[key]["percent"] >= 99.5, (key, score[key]["misses"])
    assert score["conformant"]


def test_every_hand_made_series_of_daidalus_is_matched_exactly():
    for dthr in (0.66, 1.0):
        hand = [s for s in series_of(dthr) if s.raw["source"] == "hand-made"]
        assert len(hand) == 20
        score = score_series(hand, [compute_series(s, params(dthr)) for s in hand])
        for key in ("levels", "bands", "resolutions", "recovery", "decision"):
            assert score[key]["misses"] == [], key


def test_cli_plays_series_writes_them_back_and_scores_them(tmp_path, capsys):
    src = tmp_path / "few.jsonl"
    with gzip.open(DATA / FILES[1.0], "rt") as f:
        src.write_text("".join(next(f) for _ in range(3)))
    out = tmp_path / "out.jsonl.gz"
    code = main(["daa", "bands", "--series", str(src), "--output", str(out), "--json"])
    summary = json.loads(capsys.readouterr().out)
    assert code == 0 and summary["series"] == 3
    assert summary["conformance"]["conformant"]
    # the written file is the input with expected recomputed: same schema, read back by the
    # reader, identical states, and it scores 100 % against the DAIDALUS answers it replaced
    written = [json.loads(line) for line in out.read_text().splitlines()]
    original = [json.loads(line) for line in src.read_text().splitlines()]
    assert [w["series"] for w in written] == [o["series"] for o in original]
    for w, o in zip(written, original, strict=True):
        for ws, os_ in zip(w["steps"], o["steps"], strict=True):
            assert ws["ownship"] == os_["ownship"] and ws["traffic"] == os_["traffic"]
            assert set(ws["expected"]) == set(os_["expected"])
            assert ws["decision"] in ("right", "left", "hold", "resume")
    code = main(["daa", "bands", "--series", str(out), "--json"])
    again = json.loads(capsys.readouterr().out)
    assert code == 0 and again["conformance"]["bands"]["percent"] == 100.0


def test_cli_series_bad_input_is_one_clear_error(tmp_path, capsys):
    bad = tmp_path / "bad.jsonl"
    bad.write_text(json.dumps({"series": "x", "steps": [{"time_s": "soon", "ownship": {},
                                                         "traffic": []}]}) + "\n")
    assert main(["daa", "bands", "--series", str(bad)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "time_s" in err[0] and "expected a finite number" in err[0]
    broken = tmp_path / "broken.jsonl.gz"
    broken.write_bytes(b"\x1f\x8b\x08\x00garbage")
    assert main(["daa", "bands", "--series", str(broken)]) == 2
    assert "gzip" in capsys.readouterr().err


# ------------------------------------------------------------------------------------------
# Hand-made sequences, one rule each (ownship north-bound at the origin; one intruder "X"
# either head-on 5 km ahead, a level-3 conflict, or 50 km behind and leaving, nothing at all).

CONFLICT = (0.0, 5000.0, 0.0, -V)
FAR = (0.0, -50000.0, 0.0, -V)


def play(plan: list[tuple[float, tuple]]) -> list[dict]:
    steps = tuple(Step(time_s=t, own_id="own", own=(0.0, 0.0, 0.0, V), traffic=(state,),
                       traffic_ids=("X",), expected=None, raw={}) for t, state in plan)
    return compute_series(Series(line=1, name="hand", config=None, steps=steps, raw={}),
                          params())


def shown(results: list[dict]) -> list[bool]:
    """Per call: alerted (level >= 2) and some band is not NONE; asserting the two agree."""
    out = []
    for r in results:
        alerted = max(r["alert_levels"]) >= 2
        banded = any(b[2] != "NONE" for b in r["direction_bands_deg"])
        assert alerted == banded, r
        out.append(alerted)
    return out


def test_a_conflict_that_lasts_one_call_never_shows():
    plan = [(t, CONFLICT if t == 3 else FAR) for t in range(9)]
    assert shown(play(plan)) == [False] * 9


def test_a_two_call_conflict_shows_from_its_second_call_for_persistence_time():
    plan = [(t, CONFLICT if t in (3, 4) else FAR) for t in range(11)]
    assert [t for t, s in enumerate(shown(play(plan))) if s] == [4, 5, 6, 7]


def test_a_conflict_at_the_first_call_after_a_reset_shows_at_once():
    plan = [(t, CONFLICT if t == 0 else FAR) for t in range(8)]
    assert [t for t, s in enumerate(shown(play(plan))) if s] == [0, 1, 2, 3]


def test_a_clearing_conflict_shows_two_more_calls_and_is_held_if_it_returns():
    cleared = shown(play([(t, CONFLICT if t <= 5 else FAR) for t in range(13)]))
    assert [t for t, s in enumerate(cleared) if s] == list(range(8))
    back = shown(play([(t, CONFLICT if t <= 5 or 7 <= t <= 9 else FAR) for t in range(16)]))
    assert all(back[:10]) and not back[-1]


def test_a_time_gap_longer_than_the_hysteresis_time_resets_the_state():
    after_6s = [(t, FAR) for t in range(4)] + [(9.0, CONFLICT), (10.0, FAR), (11.0, FAR)]
    assert shown(play(after_6s)) == [False] * 4 + [True, True, True]
    after_5s = [(t, FAR) for t in range(4)] + [(8.0, CONFLICT), (9.0, FAR), (10.0, FAR)]
    assert shown(play(after_5s)) == [False] * 7


def test_a_repeated_time_resets_the_state():
    plan = [(t, FAR) for t in range(4)] + [(3.0, CONFLICT), (4.0, FAR)]
    assert shown(play(plan)) == [False] * 4 + [True, True]


def test_half_second_steps_hold_a_two_call_conflict_until_onset_plus_persistence():
    plan = [(k * 0.5, CONFLICT if k in (3, 4) else FAR) for k in range(20)]
    times = [k * 0.5 for k, s in enumerate(shown(play(plan))) if s]
    assert times == [2.0 + 0.5 * j for j in range(8)]


def test_a_persistent_resolution_always_lies_in_a_free_range_and_is_flown():
    """A conflict crossing from the right: every shown (persistent) resolution lies in, or on
    the edge of, a range below corrective of the filtered bands; some call keeps an older
    resolution that differs from the raw one (persistence at work); Fig. 4 flies the shown
    one."""
    crossing = [(float(t), (3000.0 - 30.0 * t, 2500.0, -30.0, 0.0)) for t in range(40)]
    kept = 0
    for r in play(crossing):
        for side in ("right", "left"):
            res, raw = r["resolution_deg"][side], r["raw_resolution_deg"][side]
            if isinstance(res, float):
                free = [b for b in r["direction_bands_deg"] if b[2] in ("NONE", "RECOVERY")]
                assert any(b[0] - 1e-6 <= res <= b[1] + 1e-6 for b in free), (res, r)
                kept += isinstance(raw, float) and abs(res - raw) > 1e-6
        if max(r["alert_levels"]) >= 2 and isinstance(r["resolution_deg"]["right"], float):
            assert r["decision"] == "right"
    assert kept > 0


# ------------------------------------------------------------------------------------------
# The closed loop flies as DAIDALUS's loop did.


def _closed_loop_series(source: str):
    for dthr in (0.66, 1.0):
        for s in series_of(dthr):
            if s.raw["source"] == source:
                yield dthr, s


def _check_flown(setup, s: Series, model) -> float:
    traj = fly_scenario(setup, s.raw["scenario"]).trajectory
    i = int(s.raw["ownship"][1:])
    dt = model.simulation.decision_period_s
    worst = 0.0
    for step in s.steps:
        k = int(round(step.time_s / dt))
        worst = max(worst, math.hypot(traj.state[k, i, 0] - step.own[0],
                                      traj.state[k, i, 1] - step.own[1]))
        assert traj.alert[k, i] == max(step.expected["alert_levels"])
    return worst


def _flown_like(source: str, model, limit: int | None) -> None:
    checked = 0
    for dthr, s in _closed_loop_series(source):
        if limit is not None and checked >= limit:
            break
        setup = setup_of(model, SETS[dthr])
        assert _check_flown(setup, s, model) < 1e-3, s.name
        checked += 1
    assert checked >= min(limit or 1, 8)


def test_closed_loop_flies_the_states_daidalus_flew_sample():
    _flown_like("closed-loop-daidalus", load_model(None), limit=6)


@pytest.mark.slow
def test_closed_loop_flies_the_states_daidalus_flew_all():
    _flown_like("closed-loop-daidalus", load_model(None), limit=None)


def test_alert_only_variant_flies_the_earlier_closed_loop():
    """``bands_hysteresis = false`` keeps the earlier behaviour: the project's earlier loop's
    states (recorded in the closed-loop-project series) are flown again exactly."""
    m = load_model(None)
    old = dataclasses.replace(m, daa=dataclasses.replace(m.daa, bands_hysteresis=False))
    checked = 0
    for dthr, s in _closed_loop_series("closed-loop-project"):
        setup = setup_of(old, SETS[dthr])
        traj = fly_scenario(setup, s.raw["scenario"]).trajectory
        i = int(s.raw["ownship"][1:])
        for step in s.steps:
            k = int(round(step.time_s))
            assert math.hypot(traj.state[k, i, 0] - step.own[0],
                              traj.state[k, i, 1] - step.own[1]) < 1e-3
        checked += 1
    assert checked == 16


def test_the_two_variants_differ_where_daidalus_remembers():
    """Where the stateful loop and the earlier one part: some closed-loop-project scenario is
    flown differently once bands and resolutions have memory (the reason for the issue)."""
    m = load_model(None)
    old = dataclasses.replace(m, daa=dataclasses.replace(m.daa, bands_hysteresis=False))
    differ = 0
    for dthr, s in _closed_loop_series("closed-loop-project"):
        a = fly_scenario(setup_of(m, SETS[dthr]), s.raw["scenario"]).trajectory
        b = fly_scenario(setup_of(old, SETS[dthr]), s.raw["scenario"]).trajectory
        n = min(a.state.shape[0], b.state.shape[0])
        differ += not np.array_equal(a.state[:n], b.state[:n])
    assert differ > 0


def test_intruders_left_out_of_the_bands_change_no_region():
    """``may_band``'s shortcut is exact: over random encounters (up to 25 km, random tracks),
    the bands without the intruders it leaves out are the bands with them, and with none left
    they are NONE all round."""
    from aamverify.daa.alerting import alert_levels_raw, conflict_intervals
    from aamverify.daa.bands import band_gaps, may_band

    rng = np.random.default_rng(7)
    p = params(1.0)
    left_out = emptied = 0
    for _ in range(300):
        h = rng.uniform(0, 2 * math.pi, 4)
        own = np.array([0.0, 0.0, V * math.sin(h[0]), V * math.cos(h[0])])
        r = rng.uniform(2000, 25000, 3)
        b = rng.uniform(0, 2 * math.pi, 3)
        traffic = np.ascontiguousarray(np.column_stack(
            [r * np.sin(b), r * np.cos(b), V * np.sin(h[1:]), V * np.cos(h[1:])]))
        levels = alert_levels_raw(own, traffic, p)
        keep = may_band(own, traffic, conflict_intervals(own, traffic, p), p)
        full = band_gaps(own, traffic, levels, p)
        if keep.all():
            continue
        left_out += 1
        part = band_gaps(own, np.ascontiguousarray(traffic[keep]), levels[keep], p)
        assert np.array_equal(full[0], part[0]) and full[3] == part[3] and full[6] == part[6]
        if not keep.any():
            emptied += 1
            assert (full[0] == 0).all() and not full[3]
    assert left_out > 30 and emptied > 5


@pytest.mark.parametrize("field,value,word", [
    ("vx_mps", 10**400, "out of range"), ("x_m", 1e12, "out of range"),
    ("vy_mps", 5000.0, "out of range"), ("y_m", "far", "finite number")])
def test_daa_inputs_out_of_range_are_one_clear_error(tmp_path, capsys, field, value, word):
    own = {"x_m": 0.0, "y_m": 0.0, "vx_mps": 0.0, "vy_mps": V}
    bad = dict(own, **{field: value})
    path = tmp_path / "bad.jsonl"
    path.write_text(json.dumps({"ownship": own, "traffic": [bad]}) + "\n")
    assert main(["daa", "bands", "--input", str(path)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and field in err[0] and word in err[0]
