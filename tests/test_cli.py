"""The command line: outputs a script can parse, exit codes, and one-line errors for bad input."""

import json
import os
import subprocess
import sys

import pytest

from aamverify.airspace import HexLattice
from aamverify.cli import main
from aamverify.scenarios import UniformFamily


def run(capsys, *argv):
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def test_scenarios_count_prints_122415(capsys):
    code, out, _ = run(capsys, "scenarios", "count", "--set", "strategic_u")
    assert code == 0 and out.strip() == "122415"


def test_recovery_count_is_printed_beside_the_papers(capsys):
    code, out, err = run(capsys, "scenarios", "count", "--set", "collab_rec")
    assert code == 0 and out.strip() == "373680"
    assert "373,680" in err and "489,660" in err
    code, out, _ = run(capsys, "scenarios", "count", "--set", "collab_rec", "--json")
    data = json.loads(out)
    assert data["count"] == 373_680 and data["paper_count"] == 373_680
    assert data["rule"] == "opposite"


def test_scenarios_show_and_list_json(capsys):
    code, out, _ = run(capsys, "scenarios", "show", "0", "--set", "daa_u1.00nmi", "--json")
    data = json.loads(out)
    assert code == 0 and [a["id"] for a in data["aircraft"]] == ["V0", "V1", "V2", "V3"]
    assert [a["origin"] for a in data["aircraft"]] == [7, 8, 9, 10]
    assert data["rotations"]["0deg"] == 0 and data["canonical"] == 0
    rotated = data["rotations"]["60deg"]
    code, out, _ = run(capsys, "scenarios", "show", str(rotated), "--set", "daa_u1.00nmi", "--json")
    again = json.loads(out)
    assert again["canonical"] == 0 and again["rotations"]["300deg"] == 0
    assert [a["origin"] for a in again["aircraft"]] == [9, 10, 11, 12]  # each origin + 2 ids
    code, out, _ = run(capsys, "scenarios", "list", "--set", "strategic_u", "--offset",
                       "122410", "--limit", "10", "--json")
    assert [r["id"] for r in json.loads(out)] == list(range(122410, 122415))


def test_plan_strategic_json_reports_paths_times_and_evidence(capsys):
    code, out, _ = run(capsys, "plan", "strategic", "--scenario", "1", "--json")
    data = json.loads(out)
    assert code == 0 and data["verdict"] == "PROVED"
    assert data["objective_slots"] == sum(a["flight_slots"] for a in data["aircraft"])
    assert data["optimality"] == "cpsat+z3" and "Z3 UNSAT" in data["evidence"]
    first = data["aircraft"][0]["path"]
    assert first[0]["cell"] == 7 and first[1]["time_s"] == pytest.approx(4000 / 44.4, abs=1e-3)


def test_prove_strategic_sample_json(capsys):
    code, out, _ = run(capsys, "prove", "strategic", "--sample", "30", "--seed", "3",
                       "--workers", "1", "--json")
    data = json.loads(out)
    assert code == 0 and data["verdict"] == "PROVED" and data["scenarios"] == 30
    assert sum(data["optimality"].values()) == 30
    assert data["coverage"] == "sample of 30 (seed 3)"


@pytest.mark.parametrize("argv,needle", [
    (["scenarios", "count", "--set", "nope"], "known sets are"),
    (["scenarios", "show", "122415", "--set", "strategic_u"], "allowed 0..122414"),
    (["scenarios", "show", "x1"], "is not an integer"),
    (["plan", "strategic", "--scenario", "3", "--set", "daa_u0.66nmi"], "allowed strategic"),
    (["prove", "strategic", "--sample", "0"], "allowed >= 1"),
    (["prove", "strategic", "--sample", "5", "--all"], "not allowed with"),
    (["prove", "strategic", "--workers", "-2"], "allowed 1.."),
    (["prove", "strategic", "--model", "no/such.toml"], "no such model file"),
    (["frobnicate"], "invalid choice"),
])
def test_bad_input_is_one_clear_line_and_exit_2(capsys, argv, needle):
    code, out, err = run(capsys, *argv)
    assert code == 2 and out == ""
    assert needle in err and err.count("\n") == 1 and "Traceback" not in err


def test_bad_model_file_names_file_key_and_range(capsys, tmp_path):
    from aamverify.model import default_models_dir

    text = (default_models_dir() / "paper.toml").read_text()
    bad = tmp_path / "bad.toml"
    bad.write_text(text.replace("ground_speed_mps = 44.4", "ground_speed_mps = -3.0"))
    code, out, err = run(capsys, "scenarios", "count", "--model", str(bad))
    assert code == 2 and out == ""
    assert "bad.toml" in err and "ground_speed_mps" in err and "> 0" in err


def test_out_file_holds_one_json_line_per_scenario(capsys, tmp_path):
    out_file = tmp_path / "r.jsonl"
    code, _, _ = run(capsys, "prove", "strategic", "--sample", "5", "--workers", "1",
                     "--out", str(out_file))
    rows = [json.loads(line) for line in out_file.read_text().splitlines()]
    assert code == 0 and len(rows) == 5 and all(r["verdict"] == "PROVED" for r in rows)


def test_module_entry_point_and_help():
    done = subprocess.run([sys.executable, "-m", "aamverify", "--help"], capture_output=True,
                          text=True, check=False)
    assert done.returncode == 0 and "exit codes" in done.stdout
    done = subprocess.run([sys.executable, "-m", "aamverify", "prove", "strategic", "--sample",
                           "oops"], capture_output=True, text=True, check=False)
    assert done.returncode == 2 and "Traceback" not in done.stderr



def test_fast_exit_delivers_all_output_and_the_exit_code(tmp_path):
    # run() ends the process with os._exit: every line must still reach a pipe and a file
    # written by the command must be whole; the codes of bad input and of a closed pipe hold
    done = subprocess.run([sys.executable, "-m", "aamverify", "scenarios", "list", "--limit",
                           "200000"], capture_output=True, text=True, check=False)
    lines = done.stdout.splitlines()
    assert done.returncode == 0 and len(lines) == 122_415
    assert lines[-1].split()[0] == "122414"
    out = tmp_path / "plans.jsonl"
    done = subprocess.run([sys.executable, "-m", "aamverify", "prove", "strategic", "--sample",
                           "3", "--workers", "1", "--out", str(out)], capture_output=True,
                          text=True, check=False)
    assert done.returncode == 0 and len(out.read_text().splitlines()) == 3
    done = subprocess.run([sys.executable, "-m", "aamverify", "scenarios", "list", "--set",
                           "nope"], capture_output=True, text=True, check=False)
    assert done.returncode == 2 and done.stderr.startswith("aamverify: error:")
    head = subprocess.Popen([sys.executable, "-m", "aamverify", "scenarios", "list", "--limit",
                             "200000"], stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    assert head.stdout is not None and head.stdout.readline()
    head.stdout.close()
    assert head.wait(timeout=60) == 141 and b"Traceback" not in head.stderr.read()

def test_the_first_compilation_is_announced_once_and_a_cached_load_is_not(tmp_path):
    # a fresh numba cache: the first kernel compiled logs one line; the same kernel loaded
    # from that cache by the next process logs nothing
    code = ("import logging\n"
            "records = []\n"
            "h = logging.Handler(); h.emit = records.append\n"
            "logging.getLogger('aamverify').addHandler(h)\n"
            "logging.getLogger('aamverify').setLevel(logging.INFO)\n"
            "from aamverify.daa.wellclear import taumod_interval, wcv_violation\n"
            "wcv_violation(1000.0, 0.0, -10.0, 0.0, 500.0, 30.0)\n"
            "taumod_interval(1000.0, 0.0, -10.0, 0.0, 500.0, 30.0, 60.0)\n"
            "print(len(records), 'compiling' in (records[0].getMessage() if records else ''))\n")
    env = dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path / "numba"))
    said = [subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                           check=True, env=env).stdout.split() for _ in range(2)]
    assert said == [["1", "True"], ["0", "False"]]


def test_on_a_terminal_the_cli_says_it_is_compiling(tmp_path):
    # stderr a terminal and an empty numba cache: one line says the kernels are being compiled
    import pty

    traffic = tmp_path / "two.daa"
    traffic.write_text("NAME sx sy sz trk gs vs time\nown 0 0 0 90 50 0 0\n"
                       "other 3000 0 0 270 50 0 0\n")
    env = dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path / "numba"))
    master, slave = pty.openpty()
    try:
        done = subprocess.run([sys.executable, "-m", "aamverify", "daa", "alerting",
                               str(traffic), "--config", "paper-1.00nmi", "--output",
                               str(tmp_path / "out.csv")], env=env, stdout=subprocess.DEVNULL,
                              stderr=slave, check=False, timeout=600)
        os.close(slave)
        said = b""
        while True:
            try:
                chunk = os.read(master, 4096)
            except OSError:  # the terminal's other end is closed: all read
                break
            if not chunk:
                break
            said += chunk
    finally:
        os.close(master)
    lines = said.decode().splitlines()
    assert done.returncode == 0 and (tmp_path / "out.csv").exists()
    assert len(lines) == 1 and lines[0].startswith("aamverify: compiling the DAA and flight")


def test_fuzz_and_export_arguments_are_added_when_used(capsys):
    from aamverify.cli.export import FORMATS_HELP
    from aamverify.exchange.export import EXPORT_FORMATS

    assert ", ".join(EXPORT_FORMATS) == FORMATS_HELP
    with pytest.raises(SystemExit):
        main(["fuzz", "--help"])
    out = capsys.readouterr().out
    assert "--property" in out and "hmd|nmac" in out and "documented ranges" in out
    with pytest.raises(SystemExit):
        main(["export", "--help"])
    out = capsys.readouterr().out
    assert "--daa-frame" in out and f"one of {FORMATS_HELP}" in out


def test_daa_alerting_starts_without_the_flight_layer_and_solvers():
    # the command's own imports only: not the flight kinds, OR-Tools, Z3 or pandas
    code = ("import sys\nfrom aamverify.cli import build_parser\n"
            "build_parser().parse_args(['daa', 'alerting', 'x.daa'])\n"
            "print(sorted(m for m in ('aamverify.flight.kinds', 'ortools', 'z3', 'pandas', "
            "'numba') if m in sys.modules))")
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          check=True)
    assert done.stdout.strip() == "[]"


def test_unknown_and_counterexample_have_distinct_exit_codes(capsys, monkeypatch):
    import aamverify.strategic.prove as prove_mod
    from aamverify.strategic.plan import Plan

    monkeypatch.setattr(prove_mod, "solve_cpsat", lambda *a, **k: ("UNKNOWN", None))
    code, out, _ = run(capsys, "prove", "strategic", "--sample", "40", "--workers", "1",
                       "--json")
    data = json.loads(out)
    assert code == 3 and data["verdict"] == "UNKNOWN" and data["verdicts"].get("UNKNOWN")
    monkeypatch.setattr(prove_mod, "solve_cpsat", lambda *a, **k: (
        "OPTIMAL", Plan(((7, 1, 0, 4, 13),) * 4)))
    code, out, _ = run(capsys, "prove", "strategic", "--sample", "40", "--workers", "1",
                       "--json")
    assert code == 1 and json.loads(out)["verdict"] == "COUNTEREXAMPLE"


def _export(capsys, tmp_path, n=12):
    out_file = tmp_path / "plans.jsonl"
    code, _, _ = run(capsys, "prove", "strategic", "--sample", str(n), "--seed", "7",
                     "--workers", "1", "--out", str(out_file))
    assert code == 0
    return out_file, [json.loads(line) for line in out_file.read_text().splitlines()]


def _write(path, rows):
    path.write_text("".join(json.dumps(r) + "\n" for r in rows))


def test_check_strategic_replays_an_export(capsys, tmp_path):
    out_file, rows = _export(capsys, tmp_path)
    code, out, _ = run(capsys, "check", "strategic", "--plans", str(out_file), "--workers", "1",
                       "--json")
    data = json.loads(out)
    assert code == 0 and data["verdict"] == "PROVED" and data["plans"] == len(rows)
    assert data["property"] == "valid and optimal"
    assert set(data["established_by"]) <= {"lower-bound", "z3-unsat"}


def test_check_strategic_catches_tampered_plans(capsys, tmp_path):
    out_file, rows = _export(capsys, tmp_path)
    above = next(r for r in rows if r["objective"] > r["lower_bound"])
    k = rows.index(above)
    # 1. a broken plan: one aircraft jumps straight to its destination
    broken = json.loads(json.dumps(rows))
    broken[k]["paths"][0] = [broken[k]["paths"][0][0], broken[k]["paths"][0][-1]]
    broken[k]["objective"] = sum(len(p) - 1 for p in broken[k]["paths"])
    _write(out_file, broken)
    code, out, _ = run(capsys, "check", "strategic", "--plans", str(out_file), "--workers", "1",
                       "--validity-only", "--json")
    data = json.loads(out)
    assert code == 1 and data["not_proved"][0]["line"] == k + 1
    # 2. a wrong claimed objective
    wrong = json.loads(json.dumps(rows))
    wrong[k]["objective"] -= 1
    _write(out_file, wrong)
    code, out, _ = run(capsys, "check", "strategic", "--plans", str(out_file), "--workers", "1")
    assert code == 1 and "claimed objective" in out


def test_check_strategic_catches_a_valid_but_suboptimal_plan(capsys, tmp_path):
    from aamverify.scenarios import Mission, Scenario
    from aamverify.strategic.audit import PlanClaim, audit_claim

    family = UniformFamily(HexLattice(2), 2)
    sid = family.rank(Scenario((Mission(7, 13), Mission(13, 7))))
    worse = PlanClaim(1, sid, ((7, 8, 1, 0, 4, 13), (13, 14, 5, 6, 18, 7)), 10)
    assert audit_claim(worse, family, z3=False).verdict == "PROVED"  # valid, as claimed
    finding = audit_claim(worse, family, z3=True)
    assert finding.verdict == "COUNTEREXAMPLE" and "Z3 finds a plan" in finding.detail


@pytest.mark.parametrize("line,needle", [
    ("not json", "not JSON"),
    ('{"scenario_id": 999999, "paths": [[7, 1]], "objective": 1}', "allowed 0..122414"),
    ('{"scenario_id": 3, "paths": [], "objective": 1}', "paths must be"),
    ('{"scenario_id": 3, "paths": [[7, 1]], "objective": "1"}', "objective"),
])
def test_check_strategic_bad_plan_file_names_the_line(capsys, tmp_path, line, needle):
    bad = tmp_path / "bad.jsonl"
    bad.write_text('{"scenario_id": 0, "paths": [[7, 8]], "objective": 1}\n' + line + "\n")
    code, out, err = run(capsys, "check", "strategic", "--plans", str(bad))
    assert code == 2 and out == "" and "bad.jsonl:2: " in err and needle in err


def test_unwritable_out_fails_before_any_work(capsys, tmp_path):
    code, out, err = run(capsys, "prove", "strategic", "--sample", "3", "--out",
                         str(tmp_path / "missing" / "x.jsonl"))
    assert code == 2 and out == "" and "cannot write there" in err
    code, _, err = run(capsys, "prove", "strategic", "--sample", "3", "--out", str(tmp_path))
    assert code == 2 and "cannot write there" in err


def test_aircraft_override(capsys):
    code, out, err = run(capsys, "scenarios", "count", "--set", "strategic_u", "--aircraft", "3")
    assert code == 0 and out.strip() == "13840" and "paper" not in err
    code, out, _ = run(capsys, "prove", "strategic", "--aircraft", "2", "--sample", "10",
                       "--workers", "1", "--json")
    assert code == 0 and json.loads(out)["verdict"] == "PROVED"
    code, _, err = run(capsys, "scenarios", "count", "--set", "strategic_u", "--aircraft", "9")
    assert code == 2 and "allowed 1..8" in err


def test_plan_plot_writes_a_png(capsys, tmp_path):
    out_png = tmp_path / "plan.png"
    code, out, _ = run(capsys, "plan", "strategic", "--scenario", "6881", "--plot", str(out_png),
                       "--json")
    assert code == 0 and json.loads(out)["plot"] == str(out_png)
    assert out_png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and out_png.stat().st_size > 20_000
    code, _, err = run(capsys, "plan", "strategic", "--scenario", "1", "--plot",
                       str(tmp_path / "no" / "x.png"))
    assert code == 2 and "--plot" in err
