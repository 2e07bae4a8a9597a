"""A ``.daa`` export replayed by the project's DAIDALUS reader (``daa alerting``, the model's
configuration) gives the closed loop's own alerts on every row.

What the loop records: ``Trajectory.alert[k, i]`` is the highest *displayed* alert level of
aircraft ``i``'s stateful DAA (hysteresis, M-of-N, persistence) over its traffic at decision
instant ``k`` (0 with no traffic). DaidalusAlerting's CSV has one displayed level per (time,
traffic) row, stateful the same way; the comparison is its maximum per (time, ownship), exact,
for every aircraft as ownship, on every decision instant the loop made."""

from __future__ import annotations

import csv
import math

import numpy as np
import pytest

from aamverify.cli import main
from aamverify.daa.alerting_csv import compute_alerting
from aamverify.daa.conf import conf_from_model
from aamverify.daa.daafile import read_daa
from aamverify.exchange.formats import daa_samples
from aamverify.exchange.sources import fly_source, scenario_source
from aamverify.model import load_model

MODEL = load_model(None)
# scenarios with alerts of levels 2 and 3 (checked below)
CASES = [("daa_u1.00nmi", 7), ("daa_rec1.00nmi", 5)]


def _flight(set_name: str, sid: int):
    return fly_source(MODEL, scenario_source(MODEL, set_name, sid))


def _csv_levels(path) -> dict[tuple[float, str], int]:
    """(time, ownship) -> the highest alert level of DaidalusAlerting's CSV rows."""
    with open(path, newline="") as fh:
        rows = list(csv.reader(fh, skipinitialspace=True))
    head = [h.strip() for h in rows[0]]
    t, o, lv = head.index("Time"), head.index("Ownship"), head.index("Alert Level")
    out: dict[tuple[float, str], int] = {}
    for r in rows[2:]:
        key = (float(r[t]), r[o])
        out[key] = max(out.get(key, 0), int(r[lv]))
    return out


def _loop_levels(flight) -> dict[tuple[float, str], int]:
    """(time, aircraft) -> the loop's recorded alert, on the rows its DAA saw."""
    traj = flight.trajectory
    dt = traj.params.decision_period_s
    names = list(flight.names)
    return {(r.time_s, r.aircraft): int(traj.alert[int(round(r.time_s / dt)),
                                                   names.index(r.aircraft)])
            for r in daa_samples(traj, names)}


@pytest.mark.parametrize(("set_name", "sid"), CASES)
def test_daa_export_replays_to_the_flights_alerts(set_name, sid, tmp_path, capsys):
    flight = _flight(set_name, sid)
    want = _loop_levels(flight)
    assert {2, 3} <= set(want.values())  # the scenario does alert
    out = str(tmp_path / "s-{ownship}.daa")
    assert main(["export", "--set", set_name, "--scenario", str(sid), "--format", "daa",
                 "--out", out]) == 0
    capsys.readouterr()
    got: dict[tuple[float, str], int] = {}
    conf = conf_from_model(MODEL, 1.0)
    for name in flight.names:
        f = out.replace("{ownship}", name)
        assert main(["daa", "alerting", f, "--config", "paper-1.00nmi", "--output",
                     f + ".csv"]) == 0
        levels = _csv_levels(f + ".csv")
        # the model's own configuration gives the preset's answer
        res = compute_alerting(read_daa(f), conf)
        direct: dict[tuple[float, str], int] = {}
        for t, o, lv in zip(res.time.tolist(), res.ownship, res.levels.tolist(), strict=True):
            direct[(t, o)] = max(direct.get((t, o), 0), lv)
        assert direct == levels
        own = {k: v for k, v in want.items() if k[1] == name}
        # a time without traffic has no CSV row: the loop recorded 0 there
        got.update({k: levels.get(k, 0) for k in own})
        assert set(levels) <= set(own)
    capsys.readouterr()
    bad = [(k, want[k], got[k]) for k in sorted(want) if want[k] != got[k]]
    assert not bad, f"{len(bad)} of {len(want)} rows differ, first {bad[:5]}"


def test_the_arrival_instant_is_not_traffic(tmp_path):
    """An aircraft that arrived at a decision instant is no longer traffic there, and the
    instant that ends a flight (no decision) is not written."""
    flight = _flight(*CASES[0])
    traj = flight.trajectory
    dt = traj.params.decision_period_s
    rows = {(r.time_s, r.aircraft) for r in daa_samples(traj, flight.names)}
    for i, name in enumerate(flight.names):
        assert traj.arrived[i]
        assert (traj.end_step[i] * dt, name) not in rows
        assert ((traj.end_step[i] - 1) * dt, name) in rows
    assert max(t for t, _ in rows) == (traj.turn.shape[0] - 1) * dt


def test_geodetic_daa_is_on_daidalus_sphere(tmp_path, capsys):
    """``--daa-frame geodetic``: DAIDALUS's projection about the anchor gives back the plane,
    and replayed, the alerts agree on nearly every row (DAIDALUS projects about each call's
    ownship, not the anchor: centimetres)."""
    set_name, sid = CASES[0]
    flight = _flight(set_name, sid)
    want = _loop_levels(flight)
    out = tmp_path / "g.daa"
    assert main(["export", "--set", set_name, "--scenario", str(sid), "--format", "daa",
                 "--daa-frame", "geodetic", "--ownship", "V1", "--out", str(out)]) == 0
    capsys.readouterr()
    tf = read_daa(str(out))
    assert tf.latlon
    res = compute_alerting(tf, conf_from_model(MODEL, 1.0))
    got: dict[tuple[float, str], int] = {}
    for t, o, lv in zip(res.time.tolist(), res.ownship, res.levels.tolist(), strict=True):
        got[(t, o)] = max(got.get((t, o), 0), lv)
    own = {k: v for k, v in want.items() if k[1] == "V1"}
    same = sum(got.get(k, 0) == v for k, v in own.items())
    assert same / len(own) >= 0.99
    # positions: DAIDALUS's ENU plane about the anchor is the lattice plane
    from aamverify.daa.daafile import enu_project

    lat0, lon0 = (math.radians(a) for a in MODEL.airspace.anchor)
    pos, _ = enu_project(lat0, lon0, tf.pos, tf.vel)
    traj = flight.trajectory
    dt = traj.params.decision_period_s
    names = list(flight.names)
    xy = np.array([traj.state[int(round(t / dt)), names.index(n), :2]
                   for t, n in zip(tf.time.tolist(), tf.names, strict=True)])
    assert np.max(np.abs(pos[:, :2] - xy)) < 1e-6


def test_ownship_choice_is_checked(tmp_path, capsys):
    rc = main(["export", "--set", "daa_u1.00nmi", "--scenario", "7", "--format", "daa",
               "--ownship", "V9", "--out", str(tmp_path / "x.daa")])
    err = capsys.readouterr().err
    assert rc == 2 and "--ownship 'V9'" in err and len(err.strip().splitlines()) == 1
    rc = main(["export", "--set", "daa_u1.00nmi", "--scenario", "7", "--format", "csv",
               "--ownship", "V1", "--out", str(tmp_path / "x.csv")])
    assert rc == 2 and "only with --format daa" in capsys.readouterr().err
