"""No input crashes a verdict: each class of bad input found by trying the CLI as a user would
is exit 2 with one line on stderr naming what is wrong and what is allowed; anything that still
escapes a command is an internal error (exit 70), never 0, 1 or 3."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from aamverify.cli import main
from aamverify.cli.common import EXIT_INPUT, EXIT_INTERNAL, MAX_WORKERS

ROOT = Path(__file__).resolve().parents[1]
HUGE = 10**30


def bad(capsys, *argv: str) -> str:
    """Run the CLI in-process; demand exit 2, nothing on stdout and one stderr line."""
    code = main(list(argv))
    out, err = capsys.readouterr()
    assert code == EXIT_INPUT, (code, out, err)
    assert out == "" and err.count("\n") == 1 and "Traceback" not in err, err
    return err


@pytest.fixture(scope="module")
def traces(tmp_path_factory) -> dict[str, dict]:
    """Two traces written by the CLI: one of collab_u, one of collab_rec (with plans)."""
    folder = tmp_path_factory.mktemp("traces")
    out = {}
    for set_name in ("collab_u", "collab_rec"):
        path = folder / f"{set_name}.json"
        assert main(["simulate", "collaborative", "--scenario", "5", "--set", set_name,
                     "--out", str(path)]) == 0
        out[set_name] = json.loads(path.read_text())
    return out


def _edited(tmp_path: Path, data: dict, edit) -> str:
    data = json.loads(json.dumps(data))
    edit(data)
    path = tmp_path / "edited.json"
    path.write_text(json.dumps(data))
    return str(path)


def _aircraft(i: int, key: str, value):
    def edit(data: dict) -> None:
        data["aircraft"][i][key] = value
    return edit


def test_an_unedited_trace_replays(traces, tmp_path, capsys):
    for data in traces.values():
        path = _edited(tmp_path, data, lambda d: None)
        assert main(["simulate", "collaborative", "--trace", path]) == 0
        assert "the same" in capsys.readouterr().err


# --- huge integers in JSON inputs and trace fields ---------------------------------------------

@pytest.mark.parametrize("key", ["origin", "destination", "priority_rank", "attempts_ticks"])
def test_huge_integer_in_a_trace_field(traces, tmp_path, capsys, key):
    value = [HUGE] if key == "attempts_ticks" else HUGE
    path = _edited(tmp_path, traces["collab_u"], _aircraft(0, key, value))
    err = bad(capsys, "simulate", "collaborative", "--trace", path)
    assert f"aircraft 0 {key} {HUGE}" in err and "allowed" in err


def test_integer_too_long_for_python_in_a_trace(traces, tmp_path, capsys):
    text = json.dumps(traces["collab_u"]).replace('"priority_rank": 0', '"priority_rank": '
                                                  + "9" * 5000, 1)
    path = tmp_path / "t.json"
    path.write_text(text)
    err = bad(capsys, "simulate", "collaborative", "--trace", str(path))
    assert "not a readable JSON trace file" in err and "4300 digits" in err


def _plans_file(tmp_path: Path, line: str) -> str:
    """A plan file whose first line is well-formed and whose second is ``line``."""
    path = tmp_path / "plans.jsonl"
    path.write_text('{"scenario_id": 0, "paths": [[7, 8]], "objective": 1}\n' + line)
    return str(path)


def test_integer_too_long_for_python_in_a_plan_file(tmp_path, capsys):
    line = '{"scenario_id": 3, "paths": [[7, 1]], "objective": ' + "9" * 5000 + "}\n"
    err = bad(capsys, "check", "strategic", "--plans", _plans_file(tmp_path, line))
    assert "plans.jsonl:2: " in err and "at most 4300 digits" in err


def test_huge_scenario_id_in_a_plan_file(tmp_path, capsys):
    line = f'{{"scenario_id": {HUGE}, "paths": [[7, 1]], "objective": 1}}\n'
    err = bad(capsys, "check", "strategic", "--plans", _plans_file(tmp_path, line))
    assert "plans.jsonl:2: " in err and "allowed 0..122414" in err


# --- non-UTF-8 files ---------------------------------------------------------------------------

def test_non_utf8_plan_file(tmp_path, capsys):
    path = tmp_path / "plans.jsonl"
    path.write_bytes(b'{"scenario_id": 0, "paths": [[7, 8]], "objective": 1}\n'
                     b'{"scenario_id": 0, "detail": "caf\xe9"}\n')
    err = bad(capsys, "check", "strategic", "--plans", str(path))
    assert "plans.jsonl:2: not UTF-8" in err and "allowed JSON lines" in err


def test_non_utf8_trace_file(traces, tmp_path, capsys):
    path = tmp_path / "t.json"
    path.write_bytes(json.dumps(traces["collab_u"]).encode().replace(b"faithful", b"f\xe9", 1))
    assert "not UTF-8" in bad(capsys, "simulate", "collaborative", "--trace", str(path))


# --- a trace's priorities, plans, cells and recorded result ------------------------------------

def test_duplicate_priority_ranks_in_a_trace(traces, tmp_path, capsys):
    path = _edited(tmp_path, traces["collab_u"], _aircraft(1, "priority_rank", 0))
    err = bad(capsys, "simulate", "collaborative", "--trace", path)
    assert "priority_rank [0, 0, 2, 3]" in err and "each of 0..3 once" in err


@pytest.mark.parametrize("plan, needle", [
    ([7, 99, 9, 10, 11], "plan cell 99 is off the lattice: allowed a cell id in 0..18"),
    ([7, -1, 9, 10, 11], "plan cell -1 is off the lattice"),
    ([7, HUGE], f"plan cell {HUGE} is off the lattice"),
    ([7, 0, 9, 10, 11], "allowed a path of neighbouring cells from its origin 7"),
    ([8, 9, 10, 11], "allowed a path of neighbouring cells from its origin 7"),
])
def test_trace_plan_off_the_lattice_or_not_a_path(traces, tmp_path, capsys, plan, needle):
    path = _edited(tmp_path, traces["collab_rec"], _aircraft(0, "plan", plan))
    assert needle in bad(capsys, "simulate", "collaborative", "--trace", path)


def test_trace_mission_cell_off_the_lattice(traces, tmp_path, capsys):
    # 19..36 are cells of the kernel's extra ring, not of the lattice
    path = _edited(tmp_path, traces["collab_u"], _aircraft(2, "origin", 19))
    assert "origin 19 is off the lattice" in bad(capsys, "simulate", "collaborative",
                                                 "--trace", path)


@pytest.mark.parametrize("edit", [
    lambda d: d["result"].update(status="cell-clash", property="exclusivity"),
    lambda d: d["result"].update(extra_cells=[9] * len(d["aircraft"])),
    lambda d: d["result"].update(summary="edited"),
], ids=["status", "extra_cells", "summary"])
def test_trace_with_an_edited_result_fails_its_replay(traces, tmp_path, capsys, edit):
    path = _edited(tmp_path, traces["collab_u"], edit)
    err = bad(capsys, "simulate", "collaborative", "--trace", path)
    assert "the recorded result DIFFERS from the replay's" in err


def test_trace_with_edited_events_and_result(traces, tmp_path, capsys):
    def edit(d: dict) -> None:
        d["events"].pop()
        d["result"]["summary"] = "edited"
    path = _edited(tmp_path, traces["collab_u"], edit)
    assert "events and result DIFFER" in bad(capsys, "simulate", "collaborative", "--trace",
                                             path)


# --- options -----------------------------------------------------------------------------------

@pytest.mark.parametrize("flag", ["--offsets", "--priority"])
def test_empty_list_option_is_an_error_not_the_default(capsys, flag):
    err = bad(capsys, "simulate", "collaborative", "--scenario", "5", f"{flag}=")
    assert f"{flag} ''" in err and "allowed a comma-separated list" in err


@pytest.mark.parametrize("argv, needle", [
    (["plan", "strategic", "--scenario", "-3"], "allowed 0..122414"),
    (["simulate", "collaborative", "--scenario", "-3"], "allowed 0..122414"),
    (["simulate", "daa", "--scenario", "-3"], "allowed 0..122414"),
    (["scenarios", "list", "--offset", "-3"], "allowed 0..122414"),
    (["scenarios", "list", "--limit", "-3"], "allowed >= 1"),
    (["prove", "strategic", "--sample", "-3"], "allowed >= 1"),
    (["prove", "strategic", "--time-limit", "-3"], "allowed > 0 seconds"),
    (["prove", "collaborative", "--time-limit", "-3"], "allowed > 0 seconds"),
    (["check", "strategic", "--plans", "x", "--workers", "-3"], "allowed 1.."),
    (["simulate", "daa", "--scenario", "1", "--dthr-nmi", "-3"], "is out of range: allowed"),
    (["simulate", "collaborative", "--scenario", "5", "--offsets", "-3,0,0,0"],
     "is written --flag=VALUE"),
    (["simulate", "collaborative", "--scenario", "5", "--offsets=-3,0,0,0"],
     "each in [0, 90.090)"),
])
def test_negative_values_argparse_takes(capsys, argv, needle):
    assert needle in bad(capsys, *argv)


@pytest.mark.parametrize("argv", [
    ["prove", "strategic", "--sample", "1"],
    ["check", "strategic", "--plans", "plans.jsonl"],
])
def test_workers_has_an_upper_bound(capsys, argv):
    err = bad(capsys, *argv, "--workers", str(MAX_WORKERS + 1))
    assert f"allowed 1..{MAX_WORKERS} worker processes" in err
    assert "out of range" in bad(capsys, *argv, "--workers", str(HUGE))


@pytest.mark.parametrize("argv", [
    ["simulate", "daa", "--scenario", "1"],
    ["daa", "bands", "--input", "no-such.jsonl"],
    ["campaign", "run", "--set", "daa_u0.66nmi", "--limit", "1", "--out"],
], ids=["simulate", "bands", "campaign"])
def test_one_dthr_rule_for_every_command(capsys, tmp_path, argv):
    out = tmp_path / "never-written"
    err = bad(capsys, *argv, *([str(out)] if argv[-1] == "--out" else []), "--dthr-nmi", "0.8")
    assert "--dthr-nmi 0.8 is not allowed: allowed one of the model's [daa] dthr_nmi: 0.66, 1" \
        in err
    assert not out.exists()


# --- what still escapes a command --------------------------------------------------------------

def test_a_crash_is_an_internal_error_not_a_verdict(capsys, monkeypatch):
    import aamverify.cli.scenarios as scenarios_cli

    def crash(args):
        raise OverflowError("Python int too large to convert to C long")

    monkeypatch.setattr(scenarios_cli, "cmd_scenarios", crash)
    code = main(["scenarios", "count", "--set", "strategic_u"])
    out, err = capsys.readouterr()
    assert code == EXIT_INTERNAL and code not in (0, 1, 2, 3) and out == ""
    assert err.count("\n") == 1 and "internal error" in err and "OverflowError" in err
    assert "--debug" in err and "Traceback" not in err
    assert main(["scenarios", "count", "--set", "strategic_u", "--debug"]) == EXIT_INTERNAL
    assert "Traceback" in capsys.readouterr().err


@pytest.mark.parametrize("set_name", ["daa_u1.00nmi", "strategic_u", "daa_rec0.66nmi"])
def test_a_protocol_file_for_a_set_without_a_protocol_is_refused(capsys, tmp_path, set_name):
    """``--protocol`` was silently ignored for the DAA and Strategic sets."""
    err = bad(capsys, "campaign", "run", "--set", set_name, "--protocol",
              str(ROOT / "models" / "collaborative.toml"), "--limit", "1",
              "--out", str(tmp_path / "c"))
    assert "--protocol" in err and "collaborative sets" in err
    assert not (tmp_path / "c").exists()


@pytest.mark.parametrize("flags", [["--json"], ["--model", "models/paper.toml"],
                                   ["--replay", "x.json"]])
def test_simulate_group_flags_before_a_method_are_refused(capsys, flags):
    """``simulate --json daa ...`` printed text: the group's flags belong to ``--replay``."""
    err = bad(capsys, "simulate", *flags, "daa", "--scenario", "1")
    assert flags[0] in err and "after the method" in err


_CELL = {"set_name": "collab_u", "scenario": 1}
_DAA = {"set_name": "daa_u1.00nmi", "scenario": 1, "aircraft": [0, 1]}
_REC = {"set_name": "daa_rec1.00nmi", "scenario": 1, "regulars": [0]}


@pytest.mark.parametrize("case, needle", [
    (_CELL | {"values": {"delay_s": ["late", 0, 0, 0]}}, "cell case value delay_s"),
    (_CELL | {"values": {"delay_s": [1, 0]}}, "allowed one per flying aircraft (4)"),
    (_CELL | {"values": {"delay_s": 3}}, "a list of numbers, one per aircraft"),
    (_CELL | {"values": {"wind_speed_mps": "NaN"}}, "allowed a number (finite"),
    (_CELL | {"values": {"wind_speed_mps": [1.0]}}, "allowed a number (finite"),
    (_CELL | {"values": {"delay_s": [5000, 0, 0, 0]}}, "allowed 0 <= delay < the timeout"),
    (_CELL | {"values": {"speed_error_mps": [-50, 0, 0, 0]}}, "a positive airspeed"),
    (_CELL | {"values": []}, "allowed an object of perturbations"),
    (_CELL | {"values": {"decision_period_s": 0}}, "allowed 0 < Δt <= the timeout"),
    (_CELL | {"values": {"appear_time_s": 40}}, "unknown"),
    (_CELL | {"set_name": "collab_rec", "values": {"appear_time_s": -1}},
     "allowed 0 <= appearance < the timeout"),
    ({"set_name": "collab_u", "scenario": "x", "values": {}}, "allowed scenario (an id)"),
    (_DAA | {"values": {"delay_s": ["x", 0]}}, "fuzz case value delay_s"),
    (_DAA | {"values": {"delay_s": [1, 0, 3]}}, "allowed one per flying aircraft (2)"),
    (_DAA | {"values": {}, "noise_seed": -3}, "noise_seed"),
    (_REC | {"values": {"delay_s": [1, 0, 3]}}, "one per flying regular (1)"),
    (_REC | {"values": {"speed_error_mps": [-60, 0]}}, "a positive airspeed"),
])
def test_a_bad_case_file_is_one_bad_input_error(tmp_path, capsys, case, needle):
    """A counterexample file whose case values a flight cannot take (a cell case's ValueError
    used to end as an internal error) is one line and exit 2."""
    path = tmp_path / "counterexample-0.json"
    path.write_text(json.dumps({"case": case, "property": "hmd"}))
    err = bad(capsys, "export", str(path), "--format", "csv", "--out", str(tmp_path / "o.csv"))
    assert needle in err
    assert not (tmp_path / "o.csv").exists()
