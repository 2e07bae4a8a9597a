"""The cell methods flown continuously: equal-length corners, the schedule kept, arrival and
metrics as for DAA, late appearance, stuck plays, the simulate commands."""

import math

import numpy as np
import pytest

from aamverify.cli import main
from aamverify.flight.cells import CellSchedule, corner, fly_schedules, reference_segments
from aamverify.flight.kinds import cell_schedules, fly_scenario, setup_of
from aamverify.flight.kinematics import arc_end, flight_params
from aamverify.model import load_model

MODEL = load_model(None)
FP = flight_params(MODEL)
V, W = FP.speed_mps, FP.turn_rate_rad_s
R = V / W
S = MODEL.airspace.cell_spacing_m
T = MODEL.cell_time_s


@pytest.mark.parametrize("deg", [60, 120, 180])
def test_corner_joins_the_out_leg_with_the_legs_length(deg):
    """Fly the three arcs from ``a`` before a corner at the origin (heading North): they end
    ``a`` along the out-leg, on its track, having flown exactly ``2a``; the manoeuvre stays well
    inside the cell (inradius S/2)."""
    theta = math.radians(deg)
    c = corner(theta, R)
    x, y, psi = 0.0, -c.a, 0.0
    far = 0.0
    for s, ang in ((-1, c.beta), (1, theta + 2 * c.beta), (-1, c.beta)):
        for tau in np.linspace(0, ang / W, 50):
            px, py, _ = arc_end(x, y, psi, s, V, W, tau)
            far = max(far, math.hypot(px, py))
        x, y, psi = arc_end(x, y, psi, s, V, W, ang / W)
    assert (x, y) == pytest.approx((c.a * math.sin(theta), c.a * math.cos(theta)), abs=1e-6)
    assert psi == pytest.approx(theta % (2 * math.pi), abs=1e-9)
    assert R * (theta + 4 * c.beta) == pytest.approx(2 * c.a)
    assert far < S / 2 - 400


def test_reference_crosses_every_border_on_schedule_at_the_edge_middle():
    cells = (7, 1, 2, 0, 4, 13)  # 120°, 120°, 60°, 0° corners
    lat = setup_of(MODEL, "strategic_u").family.lattice
    sched = CellSchedule(cells, tuple(k * T for k in range(len(cells))))
    seg = reference_segments(lat.centroids, sched, FP)
    assert seg[-1, 0] == pytest.approx((len(cells) - 1) * T)  # the destination on time
    c = lat.centroids
    from aamverify.flight.cells import _ref_state

    for k in range(len(cells) - 1):
        x, y, _ = _ref_state(seg, len(seg), (k + 0.5) * T, V, W)
        assert (x, y) == pytest.approx(tuple((c[cells[k]] + c[cells[k + 1]]) / 2), abs=1e-6)


def test_strategic_flight_arrives_as_daa_does_and_measures_extra_distance():
    setup = setup_of(MODEL, "strategic_u")
    f = fly_scenario(setup, 1)
    status, flight, m, excess = f.status, f.cells, f.metrics, f.contract_excess
    traj = flight.trajectory
    assert status == "ok" and traj.arrived.all() and not m.timeout
    for i, s in enumerate(flight.schedules):
        t_f = s.times[-1]
        # the arrival rule: the first decision instant within v·Δt of the destination centroid
        assert m.flight_time_s[i] == math.floor(t_f)
        flown_path = V * t_f  # the schedule's path length, legs and equal-length corners
        assert m.flown_m[i] == pytest.approx(flown_path, abs=2 * flight.track_error_m + 1e-6)
        assert m.extra_m[i] == pytest.approx(m.flown_m[i] - m.straight_m[i])
    assert excess.max() <= 10.0


def test_intruder_absent_before_it_appears_and_timed_from_then():
    setup = setup_of(MODEL, "collab_rec")
    f = fly_scenario(setup, 5)
    status, flight, m = f.status, f.cells, f.metrics
    sched = flight.schedules[3]
    assert status == "ok" and sched.times[0] == MODEL.intruder.appear_time_s
    k0 = int(sched.times[0])
    assert np.isnan(flight.trajectory.state[:k0, 3]).all()
    assert np.isfinite(flight.trajectory.state[k0, 3]).all()
    assert m.flight_time_s[3] == math.floor(sched.times[-1]) - k0


@pytest.mark.parametrize("sid", [0, 5, 3737, 200_000, 373_679])
def test_late_intruder_flown_distance_counts_from_its_appearance_once(sid):
    """Flown distance is airspeed × time present (+ the capture gap), never less than the
    straight line: the late intruder's is not shortened by its appearance time twice."""
    setup = setup_of(MODEL, "collab_rec")
    f = fly_scenario(setup, sid)
    flight, m = f.cells, f.metrics
    t = flight.trajectory
    present = (t.end_step - t.start_step) * t.params.decision_period_s * t.params.speed_mps
    assert t.start_step[3] > 0
    assert np.all(m.flown_m >= present - 1e-6)
    assert np.all(m.flown_m <= present + t.params.speed_mps * t.params.decision_period_s)
    assert np.all(m.extra_m >= -1e-6)


def test_faithful_stuck_play_is_reported_and_flown_up_to_the_violation():
    setup = setup_of(MODEL, "collab_rec", protocol_file="models/collaborative.toml")
    status, schedules = cell_schedules(setup, 229172)
    assert status == "stuck"
    assert any(s.stuck for s in schedules)
    flight = fly_schedules(setup.family.lattice, schedules, FP)
    stuck = [i for i, s in enumerate(schedules) if s.stuck]
    for i in stuck:
        assert not flight.trajectory.arrived[i]
        assert flight.trajectory.end_step[i] == math.floor(schedules[i].times[-1])
    safe = setup_of(MODEL, "collab_rec")
    assert cell_schedules(safe, 229172)[0] == "ok"


def test_simulate_strategic_plot_and_json(tmp_path, capsys):
    out = tmp_path / "s.png"
    assert main(["simulate", "strategic", "--scenario", "1", "--plot", str(out), "--json"]) == 0
    import json

    data = json.loads(capsys.readouterr().out)
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert data["status"] == "ok" and len(data["aircraft"]) == 4
    assert data["contract_excess_m"] <= data["contract_tolerance_m"]
    assert data["aircraft"][0]["cells"][0] == data["aircraft"][0]["origin"]


def test_simulate_collaborative_plot(tmp_path, capsys):
    out = tmp_path / "c.png"
    code = main(["simulate", "collaborative", "--scenario", "5", "--set", "collab_rec",
                 "--model", "models/collaborative-safe.toml", "--plot", str(out)])
    text = capsys.readouterr().out
    assert code == 0 and out.exists()
    assert "flown cell to cell (ok)" in text and "V3 11->18: 11@30.0s" in text


@pytest.mark.parametrize("argv, fragment", [
    (["simulate", "strategic", "--scenario", "122415"], "0..122414"),
    (["simulate", "strategic", "--scenario", "1", "--set", "collab_u"], "allowed strategic_u"),
    (["simulate", "strategic", "--scenario", "1", "--plot", "/proc/x/y.png"], "--plot"),
])
def test_simulate_strategic_bad_input(capsys, argv, fragment):
    code = main(argv)
    err = capsys.readouterr().err
    assert code == 2 and fragment in err and len(err.strip().splitlines()) == 1
