"""The cell sets' perturbations added after commit d202f5a (``collab_rec``'s intruder
appearance time, the cell sets' decision period) at their zero points fly the flights recorded
at that commit bit for bit (``tests/data/record_cell_zero_perturbation.py``), with the value
left out or given explicitly; and each does what it says."""

from __future__ import annotations

import importlib.util
import json
import math
from pathlib import Path

import pytest

from aamverify.errors import InputError
from aamverify.falsify.margins import evaluate
from aamverify.flight.kinds import Case, case_from_json, fly_case
from aamverify.flight.perturbations import CELLS, CELLS_WITH_INTRUDER
from aamverify.model import load_model

MODEL = load_model(None)
DATA = Path(__file__).parent / "data"


def _recorder():
    spec = importlib.util.spec_from_file_location(
        "cell0", DATA / "record_cell_zero_perturbation.py")
    assert spec is not None and spec.loader is not None
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def CellCase(set_name, scenario, values=None):  # noqa: N802
    """A cell case (the old constructor's argument order)."""
    return Case("cells", set_name, scenario, None, values or {})


def fly_cell_case(model, case):
    """``(setup, status, cell flight, metrics, contract excess)`` of a case."""
    f = fly_case(model, case)
    return f.setup, f.status, f.cells, f.metrics, f.contract_excess


def _zero_values(set_name: str) -> dict:
    vocab = CELLS_WITH_INTRUDER if set_name == "collab_rec" else CELLS
    return {n: vocab[n].zero for n in ("appear_time_s", "decision_period_s") if n in vocab}


def test_the_zero_point_flies_the_recorded_flights_bit_for_bit():
    rec = _recorder()
    recorded = json.loads((DATA / "cell_zero_perturbation_digests.json").read_text())
    assert set(recorded["digests"]) == {rec.key(c) for c in rec.CASES}
    for case in rec.CASES:
        base = rec.cell_case(case)
        explicit = CellCase(base.set_name, base.scenario,
                            {**base.values, **_zero_values(base.set_name)})
        for c in (base, explicit):
            _, status, flight, m, excess = fly_cell_case(MODEL, c)
            assert rec.digest(status, flight, m, excess) == recorded["digests"][rec.key(case)], (
                f"{rec.key(case)} {c.values}: differs from commit "
                f"{recorded['recorded_at_commit']}")


def test_the_zero_points_are_the_papers():
    assert CELLS_WITH_INTRUDER["appear_time_s"].zero == MODEL.intruder.appear_time_s
    assert CELLS["decision_period_s"].zero == MODEL.simulation.decision_period_s


@pytest.mark.parametrize("appear", [0.0, 95.0, 241.5, 300.0])
def test_the_intruder_appears_when_told_and_the_play_negotiates_from_then(appear):
    _, status, flight, _, excess = fly_cell_case(
        MODEL, CellCase("collab_rec", 12345, {"appear_time_s": appear}))
    intruder = flight.schedules[-1]
    # it enters at its appearance or at one of its retries (every retry_wait_s after it)
    k = (intruder.times[0] - appear) / MODEL.intruder.retry_wait_s
    assert k >= -1e-9 and abs(k - round(k)) < 1e-9
    dt = MODEL.simulation.decision_period_s
    assert int(flight.trajectory.start_step[-1]) == math.ceil(intruder.times[0] / dt - 1e-9)
    # unperturbed flight of its negotiated schedule: it keeps the cells it holds
    assert status == "ok" and float(excess.max()) < 10.0
    assert all(s.times[0] == 0.0 for s in flight.schedules[:-1])  # the regulars as planned


def test_a_later_appearance_changes_the_intruders_schedule():
    paper = fly_cell_case(MODEL, CellCase("collab_rec", 12345))[2].schedules
    late = fly_cell_case(MODEL, CellCase("collab_rec", 12345, {"appear_time_s": 200.0})
                         )[2].schedules
    # the regulars depart as planned (the intruder met later may displace them elsewhere)
    assert [s.cells[0] for s in late[:-1]] == [s.cells[0] for s in paper[:-1]]
    assert all(s.times[0] == 0.0 for s in late[:-1])
    assert late[-1].times[0] >= 200.0 > paper[-1].times[0]


@pytest.mark.parametrize("dt", [0.5, 2.0])
def test_the_decision_period_is_the_trackers(dt):
    for set_name in ("strategic_u", "collab_rec"):
        setup, _, flight, _, excess = fly_cell_case(
            MODEL, CellCase(set_name, 99991, {"decision_period_s": dt}))
        t = flight.trajectory
        assert setup.flight.decision_period_s == dt == t.params.decision_period_s
        assert setup.flight.capture_radius_m == setup.flight.speed_mps * dt
        assert t.arrived.all() and float(excess.max()) < 10.0
        out = evaluate(MODEL, CellCase(set_name, 99991, {"decision_period_s": dt}))
        assert out.margins["cell"] > 0 and out.margins["timeout"] > 0


def test_appearance_time_is_collab_rec_only():
    with pytest.raises(InputError, match="appear_time_s"):
        fly_cell_case(MODEL, CellCase("collab_u", 0, {"appear_time_s": 50.0}))
    with pytest.raises(InputError, match="appear_time_s"):
        case_from_json(MODEL, {"set_name": "strategic_u", "scenario": 0,
                            "values": {"appear_time_s": 50.0}})
    c = case_from_json(MODEL, {"set_name": "collab_rec", "scenario": 3,
                            "values": {"appear_time_s": 50.0}})
    assert c.values == {"appear_time_s": 50.0}
