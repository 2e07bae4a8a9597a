"""The falsifier itself, as plain tests: from an empty database and a fixed seed it finds and
shrinks known violations within a bounded number of examples, finds a seeded bug (a DAA whose
resolutions never fire), replays the campaign's metrics at zero perturbation, and its exports
read back.

A seeded search is deterministic for a given process, but Hypothesis also draws literal
constants from the modules the process has imported, so which examples come first depends on
the tests that ran before: the budgets here are several times what the searches need (they
found these violations within 35–130 examples in every order tried), and a search stops at its
first counterexample, so the budget costs time only if the falsifier gets worse."""

from __future__ import annotations

import csv
import io
import math

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from aamverify.exchange.formats import samples, to_csv
from aamverify.falsify.margins import evaluate
from aamverify.falsify.search import search
from aamverify.falsify.strategies import case_strategy
from aamverify.flight.kinds import Case, fly_case, fly_scenario, setup_of
from aamverify.flight.perturbations import DAA
from aamverify.model import load_model

MODEL = load_model(None)
RANGES = {n: (s.lo, s.hi) for n, s in DAA.items()}
ZERO = {n: (s.zero, s.zero) for n, s in DAA.items()}


def test_search_finds_and_shrinks_a_daa_u066_hmd_violation(tmp_path):
    res = search(MODEL, "daa_u0.66nmi", "hmd", RANGES, examples=300, seed=0,
                 db_dir=tmp_path, round_size=300)
    assert res.counterexamples, res.statement()
    shrunk = res.counterexamples[0]
    assert shrunk.outcome.margins["hmd"] < 0
    assert res.best.outcome.margins["hmd"] <= shrunk.outcome.margins["hmd"]
    assert len(shrunk.case.aircraft) < 4  # the shrinker dropped aircraft
    # the shrunk case replays to the same violation
    assert evaluate(MODEL, shrunk.case).margins == shrunk.outcome.margins
    assert any(p.is_file() for p in (tmp_path / "merged").rglob("*"))


@pytest.mark.slow  # 7 s
def test_examples_tried_and_shrink_steps_are_counted_apart(tmp_path, monkeypatch):
    """The examples a search reports are those tried up to its violation; the shrinker's calls
    after it are reported as shrink steps, and the two add up to every flight it flew."""
    import aamverify.falsify.search as fz

    calls: list[int] = []
    real = fz.evaluate

    def counting(*a, **k):
        calls.append(1)
        return real(*a, **k)

    monkeypatch.setattr(fz, "evaluate", counting)
    res = search(MODEL, "daa_u0.66nmi", "hmd", RANGES, examples=300, seed=0,
                 db_dir=tmp_path, round_size=300)
    assert res.counterexamples, res.statement()
    assert res.shrink_steps > 0 and res.examples <= 300
    assert res.examples + res.shrink_steps == len(calls) - 1  # one flight compiles the kernels
    text = res.statement()
    assert text.startswith(f"{res.examples} examples of daa_u0.66nmi")
    assert f"rounds and {res.shrink_steps} shrink steps" in text


@pytest.mark.parametrize("set_name, prop", [
    pytest.param("daa_u1.00nmi", "timeout", marks=pytest.mark.slow),  # about 20-40 s each
    pytest.param("daa_u1.00nmi", "excursion", marks=pytest.mark.slow),
    pytest.param("daa_u0.66nmi", "excursion", marks=pytest.mark.slow)])  # 22 s
def test_search_finds_timeout_chains_and_excursions(tmp_path, set_name, prop):
    res = search(MODEL, set_name, prop, RANGES, examples=200, seed=0, db_dir=tmp_path,
                 round_size=200)
    assert res.counterexamples, res.statement()
    assert evaluate(MODEL, res.counterexamples[0].case).violated(prop)


def test_search_finds_the_seeded_bug_of_a_daa_without_resolutions(tmp_path):
    res = search(MODEL, "daa_u1.00nmi", "hmd", ZERO, examples=100, seed=0, db_dir=tmp_path,
                 round_size=100, mutant="no-resolutions")
    assert res.counterexamples, res.statement()
    case = res.counterexamples[0].case
    assert evaluate(MODEL, case, "no-resolutions").violated("hmd")
    assert not evaluate(MODEL, case).violated("hmd")  # the real DAA keeps that case apart


def test_search_reports_none_within_the_budget_when_the_property_holds(tmp_path):
    # NMAC (500 ft) holds in every unperturbed daa_u1.00nmi case these ten examples draw
    res = search(MODEL, "daa_u1.00nmi", "nmac", ZERO, examples=10, seed=0, db_dir=tmp_path,
                 round_size=10)
    assert res.examples == 10 and not res.counterexamples
    assert res.best.outcome.margins["nmac"] > 0
    assert "10 examples of daa_u1.00nmi" in res.statement()


@settings(max_examples=10)
@given(sid=st.integers(0, 122_414), set_name=st.sampled_from(["daa_u0.66nmi", "daa_u1.00nmi"]))
def test_zero_perturbation_replays_the_campaign(sid: int, set_name: str) -> None:
    m = fly_scenario(setup_of(MODEL, set_name, kinds=("daa",)), sid).metrics
    out = evaluate(MODEL, Case("daa", set_name, sid, (0, 1, 2, 3)))
    assert out.hmd_m == m.hmd_m and out.timeout == m.timeout
    assert out.max_radius_m == m.max_radius_m and out.excursion == m.excursion


@settings(max_examples=5)
@given(case=case_strategy(setup_of(MODEL, "daa_u1.00nmi", kinds=("daa",)), RANGES))
def test_export_of_any_case_round_trips(case: Case) -> None:
    traj = fly_case(MODEL, case).trajectory
    names = [f"V{i}" for i in case.aircraft]
    rows = list(csv.DictReader(io.StringIO(to_csv(samples(traj, names)))))
    dt = traj.params.decision_period_s
    for r in rows[:: max(1, len(rows) // 50)]:
        i = names.index(r["aircraft"])
        k = round(float(r["time_s"]) / dt)
        assert math.isclose(float(r["x_m"]), traj.state[k, i, 0], abs_tol=1e-4)
        assert math.isclose(float(r["y_m"]), traj.state[k, i, 1], abs_tol=1e-4)
