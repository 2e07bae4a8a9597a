"""The tracking tube (docs/separation.md, "Tube"): the tracker's mirror is the flown tracker, its
profile flights are the simulator's, and the falsifier and the induction check find the seeded
bugs; the tube is never PROVED."""

from __future__ import annotations

import math

import numpy as np
import pytest

from aamverify.airspace import HexLattice
from aamverify.flight.cells import CellSchedule, _track_command, fly_schedules
from aamverify.flight.kinematics import FlightParams
from aamverify.separation.tube import box_witness, falsify, prove_tube, route_profile
from aamverify.separation.tube_model import Tracker, command, fly, fly_profile, ref_state
from aamverify.verdict import Verdict

V, W = 44.4, math.radians(6.5)
TR = Tracker(V, W, 1.0)


def test_mirror_is_the_flown_tracker() -> None:
    """The same command, bit for bit, as the compiled ``_track_command`` (calm air)."""
    rng = np.random.default_rng(0)
    for _ in range(400):
        x, y = rng.normal(0, 3, 2)
        psi = rng.uniform(0, 2 * math.pi)
        ref = np.array([rng.normal(0, 2), V + rng.normal(0, 2),
                        (psi + rng.normal(0, 0.1)) % (2 * math.pi), 0.0, 0.0, 0.0])
        ref[3], ref[4] = ref[0] + rng.normal(0, 2), ref[1] + V
        ref[5] = (ref[2] + rng.choice([0.0, rng.normal(0, 0.1)])) % (2 * math.pi)
        assert _track_command(x, y, psi, ref, V, W, 1.0, 0.0, 0.0) == command(
            TR, x, y, psi, tuple(ref))


def test_profile_flight_is_the_simulators() -> None:
    """A lattice walk with every turn (and a reversal) flown by ``fly_schedules`` and as a
    rate profile in the reference's frame: the same largest error at a decision instant."""
    lat = HexLattice(2)
    cells = (7, 8, 2, 0, 3, 11, 3, 4, 5, 6, 1)
    c = lat.centroids

    def direction(a: int, b: int) -> int:
        d = c[b] - c[a]
        return round(math.degrees(math.atan2(d[0], d[1])) / 60.0) % 6

    dirs = [direction(a, b) for a, b in zip(cells, cells[1:], strict=False)]
    turns = tuple((b - a) % 6 if (b - a) % 6 <= 3 else (b - a) % 6 - 6
                  for a, b in zip(dirs, dirs[1:], strict=False))
    fp = FlightParams(V, W, 1.0, 2000.0, V)
    t_cell = 4000.0 / V
    for t0 in (0.0, 0.77):
        sched = CellSchedule(cells, tuple(t0 + k * t_cell for k in range(len(cells))))
        flown = fly_schedules(lat, (sched,), fp).track_error_m
        mine = fly_profile(TR, route_profile(turns, math.ceil(t0) - t0, 4000.0, TR)).instant_m
        assert flown > 1.0 and abs(flown - mine) < 1e-6


def test_under_claimed_width_is_refuted() -> None:
    """A width below what the tracker flies: COUNTEREXAMPLE, with the corner and instant."""
    r = prove_tube(1.0, TR, phases=4, routes=0, samples=10)
    assert r.verdict is Verdict.COUNTEREXAMPLE
    assert r.found_m is not None and r.found_m > 1.0 and "corner" in r.where


def test_seeded_overshooting_gain_is_caught() -> None:
    """At 4.5 m (above the 3.24 m the flown tracker reaches in one corner) the flown tracker is
    not refuted, and never PROVED; a tracker aiming three times as far (overshoot) is refuted."""
    nominal = prove_tube(4.5, TR, phases=6, routes=0, samples=200)
    assert nominal.verdict is Verdict.UNKNOWN and nominal.engines == ()
    bad = prove_tube(4.5, Tracker(V, W, 1.0, gain=3.0), phases=6, routes=0, samples=10)
    assert bad.verdict is Verdict.COUNTEREXAMPLE and bad.found_m is not None
    assert bad.found_m > 5.0


def test_candidate_box_is_not_inductive() -> None:
    """The box of the errors the falsifier reaches is not an invariant: a state of it whose
    step leaves it, certified in arb (the reason the tube is UNKNOWN)."""
    _, _, seen = falsify(TR, phases=6)
    box = tuple(1.05 * b for b in seen)
    wit = box_witness(TR, box, samples=500)  # type: ignore[arg-type]
    assert wit is not None
    state, ctx, cmd, balls = wit
    assert all(abs(s) <= b for s, b in zip(state, box, strict=True))
    assert any(abs(bl).lower() > b for bl, b in zip(balls, box, strict=True))
    # the arb step is the float flight's (tube_model.fly against the profile's reference)
    r0, r1, tau = ctx
    prof = ((r0, tau), (r1, 10.0))
    x, y, p = fly(state[1], state[0], state[2] % (2 * math.pi), cmd[0], cmd[1], V, W, 1.0)
    xr, yr, pr = ref_state(prof, 1.0, V, W)
    along = (x - xr) * math.sin(pr) + (y - yr) * math.cos(pr)
    cross = (x - xr) * math.cos(pr) - (y - yr) * math.sin(pr)
    assert abs(float(balls[0].mid()) - along) < 1e-9 and abs(float(balls[1].mid()) - cross) < 1e-9
    assert max(b.rad() for b in balls) < 1e-9


@pytest.mark.slow
def test_full_tube_check() -> None:
    """The CLI's check: 5 corners x 20 phases and 40 routes; UNKNOWN, the largest distance
    above the committed study's 3.8 m."""
    r = prove_tube()
    assert r.verdict is Verdict.UNKNOWN and r.found_m is not None and r.found_m > 3.8
    assert "not inductive" in r.reason


def test_cli_refuted_width_leaves_the_bound_unknown(capsys) -> None:
    """``--tube-width 1``: the tube is refuted, the separation is UNKNOWN (exit 3), not a
    counterexample to separation."""
    from aamverify.cli import main

    code = main(["prove", "separation", "--set", "strategic_u", "--limit", "2",
                 "--z3-budget", "20", "--tube-width", "1", "--workers", "1"])
    out = capsys.readouterr().out
    assert code == 3
    assert "tube: COUNTEREXAMPLE (claimed width 1.000 m" in out
    assert "UNKNOWN: tube (COUNTEREXAMPLE)" in out
    assert main(["prove", "separation", "--set", "strategic_u", "--tube-width", "0"]) == 2
