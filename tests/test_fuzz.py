"""``aamverify fuzz``: exit codes, outputs (counterexamples in json/csv/kml/daa, summary, the
merged database), bad input, and the library's parsing of ranges and budgets."""

import json
import xml.etree.ElementTree as ET

import pytest

from aamverify.cli import main
from aamverify.errors import InputError
from aamverify.falsify.margins import evaluate
from aamverify.falsify.search import parse_budget
from aamverify.falsify.strategies import parse_ranges
from aamverify.flight.kinds import case_from_json
from aamverify.flight.perturbations import CELLS, CELLS_WITH_INTRUDER, DAA, RECOVERY
from aamverify.model import load_model

MODEL = load_model(None)
ZERO = [f"{n}={s.zero:g}:{s.zero:g}" for n, s in DAA.items()]


def test_fuzz_finds_writes_and_exits_1(tmp_path, capsys):
    out = tmp_path / "run"
    code = main(["fuzz", "--set", "daa_u0.66nmi", "--examples", "60", "--seed", "0",
                 "--out", str(out), "--json"])
    summary = json.loads(capsys.readouterr().out)
    assert code == 1 and summary["counterexamples"]
    for ext in ("json", "csv", "kml", "daa"):
        assert (out / f"counterexample-0.{ext}").stat().st_size > 100
        assert (out / f"worst.{ext}").is_file()
    ET.parse(out / "counterexample-0.kml")
    ce = json.loads((out / "counterexample-0.json").read_text())
    again = evaluate(MODEL, case_from_json(MODEL, ce["case"]))
    assert again.margins["hmd"] == ce["margin"] < 0  # the written case replays exactly
    assert summary == json.loads((out / "summary.json").read_text())
    assert "examples of daa_u0.66nmi" in summary["statement"]
    assert any(p.is_file() for p in (out / "database" / "merged").rglob("*"))
    # aamverify export replays the counterexample file to the same trajectory
    again_csv = tmp_path / "again.csv"
    assert main(["export", "--case", str(out / "counterexample-0.json"), "--format", "csv",
                 "--out", str(again_csv)]) == 0
    assert again_csv.read_text() == (out / "counterexample-0.csv").read_text()
    assert main(["export", "--case", str(out / "summary.json"), "--format", "csv",
                 "--out", str(again_csv)]) == 2


def test_fuzz_with_nothing_found_exits_0_and_says_what_was_searched(tmp_path, capsys):
    code = main(["fuzz", "--set", "daa_u1.00nmi", "--property", "nmac", "--examples", "5",
                 *[a for z in ZERO for a in ("--perturb", z)], "--out", str(tmp_path / "r")])
    text = capsys.readouterr().out
    assert code == 0
    assert "searched: 5 examples of daa_u1.00nmi" in text and "perturbations none" in text
    assert "no counterexample of nmac" in text


def test_fuzz_restricted_to_given_scenarios(tmp_path, capsys):
    code = main(["fuzz", "--set", "daa_u1.00nmi", "--property", "nmac", "--examples", "5",
                 "--scenarios", "94824,111530", "--out", str(tmp_path / "r"), "--json"])
    summary = json.loads(capsys.readouterr().out)
    assert code == 0 and summary["scenarios"] == [94824, 111530]
    assert summary["worst"]["case"]["scenario"] in (94824, 111530)
    assert "scenarios 94824, 111530" in summary["statement"]


@pytest.mark.parametrize("args, word", [
    (["--perturb", "gusts=0:1"], "unknown perturbation"),
    (["--perturb", "delay_s=0:1000"], "0 <= LO <= HI <= 120"),
    (["--perturb", "delay_s=5"], "LO:HI"),
    (["--budget", "ten"], "--budget"),
    (["--budget", "-1m"], "--budget"),
    (["--property", "cell"], "allowed hmd, nmac, timeout, excursion"),
    (["--property", "speed"], "allowed hmd, nmac, timeout, excursion"),
    (["--set", "strategic_u", "--property", "speed"],
     "allowed hmd, nmac, timeout, excursion, cell"),
    (["--set", "strategic_u", "--perturb", "position_noise_m=0:1"], "allowed delay_s"),
    (["--set", "collab_u", "--perturb", "appear_time_s=0:10"], "unknown perturbation"),
    (["--set", "collab_rec", "--perturb", "appear_time_s=0:301"], "0 <= LO <= HI <= 300"),
    (["--set", "daa_rec1.00nmi", "--property", "cell"], "allowed hmd, nmac, timeout, excursion"),
    (["--set", "daa_rec1.00nmi", "--perturb", "altitude_ft=0:1"], "allowed appear_time_s"),
    (["--set", "daa_rec1.00nmi", "--perturb", "delay_s=0:121"], "allowed delay_s=LO:HI"),
    (["--set", "daa_rec1.00nmi", "--perturb", "appear_time_s=0:1000"], "0 <= LO <= HI <= 300"),
    (["--set", "daa_rec1.00nmi", "--perturb", "appear_time_s=40:30"], "LO <= HI"),
    (["--set", "nope"], "unknown scenario set"),
    (["--scenarios", "5,x"], "--scenarios"),
    (["--scenarios", "200000"], "200000"),
])
def test_fuzz_bad_input_is_one_line_and_exit_2(tmp_path, capsys, args, word):
    out = tmp_path / "never"
    assert main(["fuzz", "--set", "daa_u0.66nmi", *args, "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert word in err and "\n" not in err
    assert not out.exists()


def test_parse_budget_and_ranges():
    assert parse_budget("10m") == 600 and parse_budget("90s") == 90 and parse_budget("2") == 2
    assert parse_budget("1h") == 3600
    r = parse_ranges(["wind_speed_mps=2:5"], DAA)
    assert r["wind_speed_mps"] == (2.0, 5.0) and r["delay_s"] == (0.0, 120.0)
    with pytest.raises(InputError):
        parse_ranges(["decision_period_s=0.1:1"], DAA)


def _export_again(tmp_path, out, stem, fmt):
    again = tmp_path / f"again.{fmt}"
    assert main(["export", "--case", str(out / f"{stem}.json"), "--format", fmt,
                 "--out", str(again)]) == 0
    return again.read_text() == (out / f"{stem}.{fmt}").read_text()


@pytest.mark.slow  # 7-35 s; test_fuzz_finds_writes_and_exits_1 keeps the CLI in the edit loop
def test_fuzz_daa_rec_finds_writes_and_exits_1(tmp_path, capsys):
    out = tmp_path / "run"
    code = main(["fuzz", "--set", "daa_rec0.66nmi", "--examples", "60", "--seed", "0",
                 "--out", str(out), "--json"])
    summary = json.loads(capsys.readouterr().out)
    assert code == 1 and summary["counterexamples"]
    assert "the intruder and 1 or more of its regulars" in summary["statement"]
    assert "appear_time_s in [0, 300] s" in summary["statement"]
    for text in ("delay_s in [0, 120] s", "speed_error_mps in [-4.44, 4.44] m/s",
                 "heading_error_deg in [-15, 15] deg", "position_noise_m in [0, 200] m",
                 "velocity_noise_mps in [0, 5] m/s", "wind_speed_mps in [0, 15] m/s"):
        assert text in summary["statement"]
    for ext in ("json", "csv", "kml", "daa"):
        assert (out / f"counterexample-0.{ext}").stat().st_size > 100
    ET.parse(out / "counterexample-0.kml")
    ce = json.loads((out / "counterexample-0.json").read_text())
    case = case_from_json(MODEL, ce["case"])
    assert evaluate(MODEL, case).margins["hmd"] == ce["margin"] < 0
    assert _export_again(tmp_path, out, "counterexample-0", "daa")


def test_fuzz_daa_rec_perturb_narrows_the_new_perturbations(tmp_path, capsys):
    fixed = {"delay_s": "10:20", "wind_speed_mps": "3:4", "wind_from_deg": "90:90"}
    args = [a for n, s in RECOVERY.items()
            for a in ("--perturb", f"{n}={fixed.get(n, f'{s.zero:g}:{s.zero:g}')}")]
    out = tmp_path / "r"
    code = main(["fuzz", "--set", "daa_rec1.00nmi", "--property", "nmac", "--examples", "4",
                 "--scenarios", "5", "--seed", "0", *args, "--out", str(out), "--json"])
    summary = json.loads(capsys.readouterr().out)
    assert code == 0 and not summary["counterexamples"]
    assert "delay_s in [10, 20] s; wind_speed_mps in [3, 4] m/s" in summary["statement"]
    case = case_from_json(MODEL, summary["worst"]["case"])
    assert case.aircraft is not None
    assert len(case.values["delay_s"]) == len(case.aircraft)
    assert all(10 <= d <= 20 for d in case.values["delay_s"])
    assert 3 <= case.values["wind_speed_mps"] <= 4 and case.values["wind_from_deg"] == 90
    for name, spec in RECOVERY.items():
        if spec.per_aircraft and not spec.per_regular:
            assert len(case.values[name]) == len(case.aircraft) + 1
    assert evaluate(MODEL, case).margins == summary["worst"]["margins"]


def test_fuzz_a_cell_set_finds_a_contract_violation_and_exports_it(tmp_path, capsys):
    import geojson

    out = tmp_path / "run"
    code = main(["fuzz", "--set", "strategic_u", "--property", "cell", "--scenarios", "0",
                 "--examples", "40", "--seed", "0", "--out", str(out), "--json"])
    summary = json.loads(capsys.readouterr().out)
    assert code == 1 and summary["property"] == "cell"
    assert "all its aircraft" in summary["statement"]
    ce = json.loads((out / "counterexample-0.json").read_text())
    case = case_from_json(MODEL, ce["case"])
    assert evaluate(MODEL, case).margins["cell"] == ce["margin"] < 0
    doc = geojson.loads((out / "counterexample-0.geojson").read_text())
    assert doc.is_valid and any(f["properties"]["kind"] == "cell" for f in doc["features"])
    assert not (out / "counterexample-0.daa").exists()  # a cell flight has no DAA
    assert _export_again(tmp_path, out, "counterexample-0", "csv")


def test_fuzz_collab_rec_with_nothing_found_exits_0(tmp_path, capsys):
    zero = [a for n, s in CELLS_WITH_INTRUDER.items()
            for a in ("--perturb", f"{n}={s.zero:g}:{s.zero:g}")]
    code = main(["fuzz", "--set", "collab_rec", "--property", "timeout", "--examples", "3",
                 "--scenarios", "777", *zero, "--out", str(tmp_path / "r")])
    text = capsys.readouterr().out
    assert code == 0
    assert "searched: " in text and "of collab_rec (scenarios 777" in text
    assert "perturbations none" in text and "no counterexample of timeout" in text


def test_fuzz_collab_rec_searches_the_intruders_appearance_time(tmp_path, capsys):
    fixed = {"appear_time_s": "0:300"}
    args = [a for n, s in CELLS_WITH_INTRUDER.items()
            for a in ("--perturb", f"{n}={fixed.get(n, f'{s.zero:g}:{s.zero:g}')}")]
    out = tmp_path / "r"
    code = main(["fuzz", "--set", "collab_rec", "--property", "cell", "--examples", "4",
                 "--scenarios", "12345", "--seed", "0", *args, "--out", str(out), "--json"])
    summary = json.loads(capsys.readouterr().out)
    # negotiated from its appearance, the unperturbed intruder keeps its cells
    assert code == 0 and not summary["counterexamples"]
    assert "perturbations appear_time_s in [0, 300] s)" in summary["statement"]
    case = case_from_json(MODEL, summary["worst"]["case"])
    assert 0 <= case.values["appear_time_s"] <= 300
    assert evaluate(MODEL, case).margins == summary["worst"]["margins"]


def test_every_vocabulary_documents_a_range_around_its_paper_value():
    model = load_model(None)
    for vocab in (DAA, RECOVERY, CELLS, CELLS_WITH_INTRUDER):
        for s in vocab.values():
            assert s.lo <= s.zero <= s.hi and s.lo < s.hi and s.doc
    assert RECOVERY["appear_time_s"].zero == model.intruder.appear_time_s
    assert RECOVERY["decision_period_s"].zero == model.simulation.decision_period_s
    assert RECOVERY["appear_time_s"].hi < model.simulation.timeout_s


def test_per_worker_databases_are_merged(tmp_path):
    """Two workers' databases become one (the union of their content-addressed files, a
    value both hold once) and the worker folders are removed."""
    from aamverify.falsify.search import merge_databases

    for w, values in (("worker-0", ("a", "b")), ("worker-1", ("b", "c"))):
        for v in values:
            f = tmp_path / w / "key1" / v
            f.parent.mkdir(parents=True, exist_ok=True)
            f.write_text(v)
    assert merge_databases(tmp_path, tmp_path / "merged") == 3
    assert sorted(p.name for p in (tmp_path / "merged" / "key1").iterdir()) == ["a", "b", "c"]
    assert not list(tmp_path.glob("worker-*"))


def test_a_search_on_two_workers_runs_every_round_and_merges(tmp_path):
    from aamverify.falsify.search import search

    ranges = {n: (s.zero, s.zero) for n, s in DAA.items()}
    ranges["delay_s"] = (0.0, 30.0)
    res = search(load_model(None), "daa_u1.00nmi", "nmac", ranges, examples=24, workers=2,
                 round_size=6, seed=3, db_dir=tmp_path, stop_at_first=False)
    assert res.rounds == 4 and res.examples == 24 and not res.counterexamples
    assert res.best is not None and res.best.outcome.margins["nmac"] > 0
    assert (tmp_path / "merged").is_dir() and not list(tmp_path.glob("worker-*"))
