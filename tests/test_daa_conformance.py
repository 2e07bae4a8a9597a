"""DAA conformance: DAIDALUS' own answers on 3,000 level encounters, the fast resolution path
against the full bands, and the CLI's handling of bad input."""

import json
import math
from functools import cache
from pathlib import Path

import pytest

from aamverify.cli import main
from aamverify.daa.bands import bands_core
from aamverify.daa.conformance import compare, compute, read_cases, summarize
from aamverify.daa.kernels import alert_levels_raw, params_array, resolutions
from aamverify.model import load_model

DATA = Path(__file__).resolve().parent / "data" / "daidalus"
"""DAIDALUS's own answers, shipped with the tests (see its README)."""
FILES = {0.66: "dthr-0.66nmi.jsonl.gz", 1.0: "dthr-1.00nmi.jsonl.gz"}


@cache
def cases_of(dthr: float):
    return read_cases(DATA / FILES[dthr])


@cache
def params(dthr: float):
    m = load_model(None)
    return params_array(m.daa, dthr, m.aircraft.ground_speed_mps, m.aircraft.turn_rate_deg_s)


@cache
def summary_of(dthr: float):
    p = params(dthr)
    return summarize([compare(c.id, compute(c, p), c.expected) for c in cases_of(dthr)])


@pytest.mark.parametrize("dthr", [0.66, 1.0])
def test_conformance_targets(dthr):
    s = summary_of(dthr)
    assert s["cases"] == 1500
    assert s["levels"]["percent"] == 100.0
    assert s["intervals"]["percent"] == 100.0
    assert s["bands"]["percent"] >= 99.5
    assert s["resolutions"]["percent"] >= 99.0
    assert s["recovery"]["percent"] >= 99.0


@pytest.mark.parametrize("dthr", [0.66, 1.0])
def test_conformance_is_exact(dthr):
    """No mismatch class remains (docs/daa.md): every edge within 1e-3 deg, every resolution
    within 1e-3 deg, every recovery within 0.5 s with its n_factor."""
    s = summary_of(dthr)
    for key in ("bands_exact", "resolutions_exact", "recovery", "all_ok"):
        assert s[key]["misses"] == [], key


@pytest.mark.parametrize("dthr", [0.66, 1.0])
def test_fast_resolutions_equal_full_bands(dthr):
    p = params(dthr)
    for case in cases_of(dthr):
        own, traffic = case.arrays()
        levels = alert_levels_raw(own, traffic, p)
        full = bands_core(own, traffic, levels, p)
        fast = resolutions(own, traffic, levels, p)
        for a, b in zip(fast, full[3:5], strict=True):
            # The kernel says +inf on either side where the bands say -inf for the left.
            assert (math.isnan(a) and math.isnan(b)) or a == abs(b), case.id


def write(tmp_path, name, text):
    path = tmp_path / name
    path.write_text(text)
    return str(path)


GOOD = {"id": "x", "ownship": {"x_m": 0, "y_m": 0, "vx_mps": 0, "vy_mps": 44.4},
        "traffic": [{"x_m": 0, "y_m": 8000, "vx_mps": 0, "vy_mps": -44.4}]}


def bad_line(**change):
    case = json.loads(json.dumps(GOOD))
    for key, value in change.items():
        if value is None:
            case.pop(key)
        else:
            case[key] = value
    return json.dumps(case)


@pytest.mark.parametrize("text, words", [
    ("", "no encounters"),
    (bad_line(ownship=None), "line 1: missing key 'ownship'"),
    (json.dumps(GOOD) + "\n" + bad_line(ownship={"x_m": 0, "y_m": 0, "vx_mps": float("nan"),
                                                 "vy_mps": 1}),
     "line 2: ownship: vx_mps = NaN is not allowed"),
    (bad_line(traffic=[{"x_m": 0, "y_m": 1, "vx_mps": 0}]),
     "line 1: traffic[0]: missing key 'vy_mps'"),
    ("{not json", "line 1: not valid JSON"),
])
def test_bad_input_is_one_line_exit_2_no_output(tmp_path, capsys, text, words):
    src = write(tmp_path, "in.jsonl", text)
    out = tmp_path / "out.jsonl"
    code = main(["daa", "bands", "--input", src, "--output", str(out)])
    _, err = capsys.readouterr()
    assert code == 2
    assert len(err.strip().splitlines()) == 1 and words in err
    assert not out.exists() and not Path(str(out) + ".partial").exists()


def test_dthr_not_in_model_is_refused(tmp_path, capsys):
    src = write(tmp_path, "in.jsonl", json.dumps(GOOD))
    code = main(["daa", "bands", "--input", src, "--dthr-nmi", "0.5"])
    _, err = capsys.readouterr()
    assert code == 2 and "--dthr-nmi 0.5 is not allowed" in err and "0.66, 1" in err


def test_cli_writes_the_expected_structure(tmp_path, capsys):
    src = write(tmp_path, "in.jsonl", json.dumps(GOOD) + "\n")
    out = tmp_path / "out.jsonl"
    code = main(["daa", "bands", "--input", src, "--output", str(out), "--json"])
    summary = json.loads(capsys.readouterr().out)
    assert code == 0 and summary["cases"] == 1 and summary["dthr_nmi"] == [0.66]
    line = json.loads(out.read_text())
    e = line["expected"]
    assert e["alert_levels"] == [2]
    assert e["corrective_conflict_interval_s"] == [[50.325286, 103.854955]]
    assert e["direction_bands_deg"] == [[0.0, 18.0, "MID"], [18.0, 342.0, "NONE"],
                                        [342.0, 360.0, "MID"]]
    assert e["resolution_deg"] == {"right": 18.0, "left": 342.0}
    assert e["recovery"] is None


def test_cli_scores_a_conformance_file(tmp_path, capsys):
    src = DATA / FILES[1.0]
    code = main(["daa", "bands", "--input", str(src), "--json"])
    summary = json.loads(capsys.readouterr().out)
    assert code == 0 and summary["dthr_nmi"] == [1.0]
    assert summary["conformance"]["all_ok"]["percent"] == 100.0
