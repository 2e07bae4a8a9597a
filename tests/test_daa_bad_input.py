"""Bad DAIDALUS inputs (``daa alerting``, ``daa bands --daa`` and ``--series``) and protocol
timing, in the style of test_bad_input.py: exit 2, nothing on stdout, one stderr line naming
what is wrong and what is allowed — never a silent wrong answer."""

from __future__ import annotations

import gzip
import json
from pathlib import Path

import pytest

from aamverify.cli import main
from aamverify.cli.common import EXIT_INPUT

ROOT = Path(__file__).resolve().parents[1]
FILES = ROOT / "tests" / "data" / "daidalus" / "files"
LEVEL = str(FILES / "traffic" / "u100-17-level.daa.gz")
CONF_B = FILES / "conf" / "DO_365B_no_SUM.conf"


def bad(capsys, *argv: str) -> str:
    """Run the CLI in-process; demand exit 2, nothing on stdout and one stderr line."""
    code = main(list(argv))
    out, err = capsys.readouterr()
    assert code == EXIT_INPUT, (code, out, err)
    assert out == "" and err.count("\n") == 1 and "Traceback" not in err, err
    return err


def _conf(tmp_path: Path, edit) -> str:
    lines = CONF_B.read_text().splitlines()
    path = tmp_path / "edited.conf"
    path.write_text("\n".join(edit(lines)) + "\n")
    return str(path)


def _set(key: str, value: str):
    def edit(lines: list[str]) -> list[str]:
        return [f"{key} = {value}" if line.split("=")[0].strip() == key else line
                for line in lines]
    return edit


@pytest.mark.parametrize(("key", "value", "words"), [
    ("DWC_Phase_I_load_core_detection_det_2", "gov.nasa.larcfm.ACCoRD.WCV_TAUMOD_SUM",
     ("SUM", "not modelled", "allowed")),
    ("DWC_Phase_I_load_core_detection_det_1", "gov.nasa.larcfm.ACCoRD.CDCylinder",
     ("detector is not modelled", "allowed")),
    ("DWC_Phase_I_alert_2_spread_hdir", "10.0 [deg]", ("spread_hdir", "allowed 0")),
    ("dta_logic", "1", ("DTA", "allowed 0")),
    ("lookahead_time", "soon [s]", ("not a number", "allowed")),
    ("turn_rate", "3.0 [furlong]", ("unit [furlong]", "allowed")),
    ("alerting_m", "5", ("alerting_m", "allowed")),
])
def test_configuration_features_the_daa_does_not_model_are_one_error(tmp_path, capsys, key,
                                                                     value, words):
    err = bad(capsys, "daa", "alerting", LEVEL, "--conf", _conf(tmp_path, _set(key, value)))
    assert all(w in err for w in words), err


def test_keys_daidalus_answers_do_not_depend_on_are_ignored(tmp_path, capsys):
    """SUM z-scores, speed/altitude band keys and the other alerters' detectors: ignored."""
    edited = _conf(tmp_path, lambda ls: [
        *(_set("h_pos_z_score", "3.0")(_set("step_vs", "500.0 [fpm]")(
            _set("DWC_Non_Coop_load_core_detection_det_1",
                 "gov.nasa.larcfm.ACCoRD.WCV_TAUMOD_SUM")(ls))))])
    a, b = tmp_path / "a.csv", tmp_path / "b.csv"
    assert main(["daa", "alerting", LEVEL, "--conf", edited, "--output", str(a)]) == 0
    assert main(["daa", "alerting", LEVEL, "--config", "DO_365B_no_SUM", "--output",
                 str(b)]) == 0
    capsys.readouterr()
    assert a.read_text() == b.read_text()


def _daa(tmp_path: Path, text: str, name: str = "bad.daa") -> str:
    path = tmp_path / name
    path.write_text(text)
    return str(path)


HEAD = "NAME sx sy sz trk gs vs time\n[none] [m] [m] [ft] [deg] [knot] [fpm] [s]\n"


@pytest.mark.parametrize(("text", "words"), [
    ("", ("empty", "allowed")),
    ("NAME sx sy trk gs vs time\nV0, 0, 0, 0, 80, 0, 0\n", ("lacks columns", "allowed")),
    (HEAD + "V0, 0, 0, 1000, 0, 80, 0\n", ("7 fields for 8 columns", "allowed")),
    (HEAD + "V0, 0, 0, 1000, 0, fast, 0, 0\n", ("not a number", "allowed")),
    (HEAD + "V0, 0, 0, 1000, 0, 80, 0, 0\nV1, 9, 0, 1000, 0, 80, 0, 0\n"
            "V0, 0, 0, 1000, 0, 80, 0, 2\nV1, 9, 0, 1000, 0, 80, 0, 1\n",
     ("time 1 s comes after 2 s", "never decrease")),
    ("NAME sx sy sz trk gs vs time\n[none] [m] [m] [ft] [deg] [furlong] [fpm] [s]\n"
     "V0, 0, 0, 1000, 0, 80, 0, 0\n", ("unit [furlong]", "allowed")),
    ("NAME sx sy sz trk gs vs time alerter\n"
     "V0, 0, 0, 1000, 0, 80, 0, 0, 1\nV1, 900, 0, 1000, 0, 80, 0, 0, 3\n",
     ("alerter '3'", "only the configuration's first alerter", "allowed 1 or DWC_Phase_I")),
])
def test_malformed_or_unmodelled_traffic_files_are_one_error(tmp_path, capsys, text, words):
    err = bad(capsys, "daa", "alerting", _daa(tmp_path, text))
    assert all(w in err for w in words), err


def test_cli_usage_errors(tmp_path, capsys):
    assert "not a preset" in bad(capsys, "daa", "alerting", LEVEL, "--config", "DO_365C")
    assert "not in" in bad(capsys, "daa", "alerting", LEVEL, "--ownship", "V9")
    assert "the files first" in bad(capsys, "daa", "alerting", "--config", "DO_365B_no_SUM",
                                    LEVEL)
    assert "one per file" in bad(capsys, "daa", "alerting", LEVEL, LEVEL, LEVEL, "--config",
                                 "DO_365B_no_SUM", "DO_365A_no_SUM", "--output", "x")
    assert "--output DIR" in bad(capsys, "daa", "alerting", LEVEL, LEVEL)
    assert "one DaidalusAlerting CSV per file" in bad(capsys, "daa", "alerting", LEVEL,
                                                      "--expected", LEVEL, LEVEL)
    assert "cannot be read" in bad(capsys, "daa", "alerting", str(tmp_path / "none.daa"))
    assert "only with --daa" in bad(capsys, "daa", "bands", "--input", LEVEL, "--config",
                                    "DO_365B_no_SUM")


def test_bands_of_a_non_level_file_is_one_error(capsys):
    err = bad(capsys, "daa", "bands", "--daa", str(FILES / "traffic" / "u100-17-3d.daa.gz"))
    assert "another altitude" in err and "daa alerting takes any" in err


def test_a_series_whose_time_runs_backwards_is_one_error(tmp_path, capsys):
    """DAIDALUS's memory assumes time moves forward: a step back is an error, unless the user
    asks for DAIDALUS's full reset there (its own hand-made series does)."""
    with gzip.open(ROOT / "tests" / "data" / "daidalus" / "hysteresis-0.66nmi.jsonl.gz",
                   "rt") as f:
        series = next(json.loads(line) for line in f
                      if json.loads(line)["series"] == "hand/time-backwards-reset")
    path = tmp_path / "back.jsonl"
    path.write_text(json.dumps(series) + "\n")
    err = bad(capsys, "daa", "bands", "--series", str(path))
    assert "steps[7]: time_s = 4 s comes after 6 s" in err and "--time-backwards reset" in err
    assert main(["daa", "bands", "--series", str(path), "--time-backwards", "reset",
                 "--json"]) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["conformance"]["levels"]["percent"] == 100.0


def test_a_protocol_with_fewer_ticks_than_its_fleet_is_one_error(tmp_path, capsys):
    """ticks_per_cell = 2 under weak-orders was played at 4 ticks a cell: now an error naming
    the smallest value accepted."""
    text = (ROOT / "models" / "collaborative.toml").read_text()
    assert "ticks_per_cell = 4" in text
    path = tmp_path / "two-ticks.toml"
    path.write_text(text.replace("ticks_per_cell = 4", "ticks_per_cell = 2")
                    .replace('model = "paper.toml"', f'model = "{ROOT / "models" / "paper.toml"}"'))
    err = bad(capsys, "simulate", "collaborative", "--model", str(path), "--scenario", "5")
    assert "ticks_per_cell = 2" in err and "allowed >= 4" in err
