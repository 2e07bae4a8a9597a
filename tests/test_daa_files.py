"""DAIDALUS users' files: ``.daa`` traffic files and ``.conf`` configurations in,
DaidalusAlerting's CSV out, held to DAIDALUS v2.0.4's own answers (tests/data/daidalus/files)."""

from __future__ import annotations

import gzip
import math
from functools import cache
from pathlib import Path

import numpy as np
import pytest

from aamverify.cli import main
from aamverify.daa.alerting_csv import (
    compare_csv,
    compute_alerting,
    csv_lines,
    fm_precision,
    header_lines,
)
from aamverify.daa.conf import (
    PRESETS,
    conf_from_model,
    params_from_conf,
    preset_path,
    read_conf,
)
from aamverify.daa.conformance import compute_series
from aamverify.daa.daafile import read_daa, to_series
from aamverify.daa.params import P_SPEED, params_array
from aamverify.model import load_model

FILES = Path(__file__).parent / "data" / "daidalus" / "files"
TRAFFIC = sorted(p.name[:-len(".daa.gz")] for p in (FILES / "traffic").glob("*.daa.gz"))
ANSWERS = sorted((p.name[:-len(".csv.gz")].split(".", 1)[0],
                  p.name[:-len(".csv.gz")].split(".", 1)[1])
                 for p in (FILES / "alerting").glob("*.csv.gz"))


@cache
def expected(traffic: str, conf: str) -> tuple[str, ...]:
    with gzip.open(FILES / "alerting" / f"{traffic}.{conf}.csv.gz", "rt") as f:
        return tuple(f.read().splitlines())


@cache
def traffic_file(name: str):
    return read_daa(str(FILES / "traffic" / f"{name}.daa.gz"))


@cache
def conf_file(name: str):
    return read_conf(FILES / "conf" / f"{name}.conf")


def paper_conf_of(traffic: str) -> str:
    return "paper-1.00nmi" if traffic.startswith("u100") else "paper-0.66nmi"


def test_the_shared_data_is_complete():
    assert len(TRAFFIC) == 21 and len(ANSWERS) == 63
    kinds = {t.rsplit("-", 1)[1] for t in TRAFFIC}
    assert kinds == {"level", "3d", "latlon"}


@pytest.mark.parametrize(("traffic", "conf"), ANSWERS, ids=[f"{t}.{c}" for t, c in ANSWERS])
def test_daidalus_alerting_answers_are_reproduced(traffic, conf):
    """Every row, every alert level exact, every numeric column within tolerance."""
    got = csv_lines(compute_alerting(traffic_file(traffic), conf_file(conf)))
    exp = expected(traffic, conf)
    assert got[:2] == list(exp[:2])  # the header rows, character for character
    score = compare_csv(got, exp, f"{traffic}.{conf}")
    assert score.rows == score.rows_expected > 0
    assert score.keys_ok == score.rows_expected  # time, ownship, traffic, alerter
    assert score.levels_ok == score.rows_expected
    off = [(c, ok, worst) for c, ok, worst in score.columns if ok != score.rows_expected]
    assert off == [], off


def test_the_files_exercise_every_alert_level_and_the_vertical_thresholds():
    """The answers are not trivial: levels 1 to 3 all occur, level 1 (ZTHR 700 ft) only off
    the level files, and an ownship change (an arrival) occurs."""
    levels: dict[str, set[int]] = {"level": set(), "3d": set(), "latlon": set()}
    owners = set()
    for traffic, conf in ANSWERS:
        for line in expected(traffic, conf)[2:]:
            fields = line.split(", ")
            levels[traffic.rsplit("-", 1)[1]].add(int(fields[4]))
            owners.add((traffic, fields[1]))
    assert levels["3d"] >= {0, 1, 2, 3} and 1 not in levels["level"]
    assert any(own != "V0" for _, own in owners)


def test_the_number_format_is_daidalus_fmprecision():
    """Every number DAIDALUS printed reads back and prints again identically."""
    seen = 0
    for traffic, conf in ANSWERS[::7]:
        for line in expected(traffic, conf)[2:]:
            for field in line.split(", ")[5:]:
                if field:
                    assert fm_precision(float(field.replace("infty", "inf"))) == field
                    seen += 1
    assert seen > 10_000


def test_the_bulk_number_format_is_fmprecision_on_hard_values():
    """The CSV's numbers are written as "%.*f" with the digits FmPrecision keeps, found from
    the values: the same text as fm_precision, on halves of the 6th decimal, values just
    beside them, large, tiny, negative and non-finite ones."""
    from aamverify.daa.alerting_csv import _fm_texts

    rng = np.random.default_rng(7)
    halves = (rng.integers(-10**9, 10**9, 2000) + 0.5) / 1e6
    values = np.concatenate([
        halves, np.nextafter(halves, np.inf), np.nextafter(halves, -np.inf),
        rng.uniform(-1e4, 1e4, 4000), np.round(rng.uniform(-100, 100, 2000), 3),
        rng.integers(-1000, 1000, 500).astype(float), 10.0 ** rng.uniform(-12, 22, 2000),
        -(10.0 ** rng.uniform(-12, 22, 2000)),
        [0.0, -0.0, 0.5e-6, -0.5e-6, 1.5e-6, 2.5e-6, 0.9999995, 4503599627.3705, 2.0 ** 52,
         np.inf, -np.inf, np.nan, 1e-320, 123456.0000004, 0.1, 0.7]])
    expected_texts = [fm_precision(float(v)) for v in values]
    got = [t.replace("inf", "infty").replace("nan", "NaN") for t in _fm_texts(values)]
    assert got == expected_texts


@pytest.mark.parametrize("name", PRESETS)
def test_presets_are_the_shared_configurations(name):
    assert preset_path(name).read_text() == (FILES / "conf" / f"{name}.conf").read_text()
    assert header_lines(read_conf(preset_path(name))) == expected(
        "u100-17-level" if name != "paper-0.66nmi" else "u066-9-level", name)[:2]


@pytest.mark.parametrize("dthr", [0.66, 1.0])
def test_the_model_file_and_its_conf_give_the_same_answers(dthr):
    """models/paper.toml and paper-<dthr>nmi.conf: the same DAA (parameters and answers)."""
    model = load_model(None)
    name = f"paper-{dthr:.2f}nmi"
    from_model = conf_from_model(model, dthr)
    from_file = read_conf(preset_path(name))
    p_model = params_array(model.daa, dthr, model.aircraft.ground_speed_mps,
                           model.aircraft.turn_rate_deg_s)
    p_file = params_from_conf(from_file, model.aircraft.ground_speed_mps)
    keep = np.arange(p_model.size) != P_SPEED
    assert np.array_equal(p_model[keep], p_file[keep])
    assert np.array_equal(params_from_conf(from_model, model.aircraft.ground_speed_mps),
                          p_file)
    for traffic in (t for t in TRAFFIC if t.startswith("u100" if dthr == 1.0 else "u066")):
        tf = traffic_file(traffic)
        assert csv_lines(compute_alerting(tf, from_model)) == \
            csv_lines(compute_alerting(tf, from_file))


@pytest.mark.parametrize("traffic", [t for t in TRAFFIC if not t.endswith("3d")])
def test_the_bands_alert_levels_agree_with_daidalus_alerting(traffic):
    """``daa bands --daa``'s stateful DAA (the closed loop's) alerts as DaidalusAlerting."""
    conf = paper_conf_of(traffic)
    series = to_series(traffic_file(traffic))
    results = compute_series(series, params_from_conf(conf_file(conf)))
    got = [(step.time_s, tid, lv) for step, r in zip(series.steps, results, strict=True)
           for tid, lv in zip(step.traffic_ids, r["alert_levels"], strict=True)]
    exp = [(float(f[0]), f[2], int(f[4])) for f in
           (line.split(", ") for line in expected(traffic, conf)[2:])]
    assert got == exp


def _rewrite(src: str, dst: Path, edit) -> str:
    """A traffic file rewritten row by row: ``edit(header, units, rows)`` returns new ones."""
    with gzip.open(src, "rt") as f:
        lines = f.read().splitlines()
    header, units = lines[0].split(), lines[1].split()
    rows = [[x.strip() for x in line.split(",")] for line in lines[2:]]
    header, units, rows = edit(header, units, rows)
    dst.write_text("\n".join([" ".join(header), " ".join(units),
                              *(", ".join(r) for r in rows)]) + "\n")
    return str(dst)


def test_units_velocity_columns_and_extra_columns_do_not_change_the_answers(tmp_path):
    src = str(FILES / "traffic" / "u100-17-3d.daa.gz")
    conf = conf_file("paper-1.00nmi")
    base = csv_lines(compute_alerting(read_daa(src), conf))

    def other_units(h, u, rows):  # sx, sy in nmi, sz in m, gs in m/s, vs in ft/s
        out = [[r[0], repr(float(r[1]) / 1852), repr(float(r[2]) / 1852),
                repr(float(r[3]) * 0.3048), r[4], repr(float(r[5]) * 1852 / 3600),
                repr(float(r[6]) / 60), r[7]] for r in rows]
        return h, ["[none]", "[nmi]", "[nmi]", "[m]", "[deg]", "[m/s]", "[ft/s]", "[s]"], out

    def vxyz(h, u, rows):  # vx vy vz instead of trk gs vs, and extra columns DAIDALUS reads
        out = []
        for r in rows:
            trk, gs = math.radians(float(r[4])), float(r[5])
            out.append([*r[:4], repr(gs * math.sin(trk)), repr(gs * math.cos(trk)),
                        r[6], r[7], "1", r[4], "80.0", "0.0", "0.0"])
        return ([*h[:4], "vx", "vy", "vz", "time", "alerter", "heading", "airspeed",
                 "s_EW_std", "v_EW_std"],
                [*u[:4], "[knot]", "[knot]", "[fpm]", "[s]", "[none]", "[deg]", "[knot]",
                 "[m]", "[m/s]"], out)

    for edit in (other_units, vxyz):
        got = csv_lines(compute_alerting(read_daa(_rewrite(src, tmp_path / "x.daa", edit)),
                                         conf))
        assert compare_csv(got, base, edit.__name__).all_ok


def test_ownship_choice_is_the_file_with_that_aircraft_listed_first(tmp_path):
    src = str(FILES / "traffic" / "u066-9-3d.daa.gz")
    conf = conf_file("DO_365B_no_SUM")

    def v2_first(h, u, rows):
        out, group = [], []
        for r in [*rows, None]:
            if group and (r is None or r[-1] != group[0][-1]):
                out += [g for g in group if g[0] == "V2"] + [g for g in group if g[0] != "V2"]
                group = []
            if r is not None:
                group.append(r)
        return h, u, out

    chosen = csv_lines(compute_alerting(read_daa(src), conf, ownship="V2"))
    reordered = csv_lines(compute_alerting(read_daa(_rewrite(src, tmp_path / "v2.daa",
                                                             v2_first)), conf))
    rows = [line.split(", ") for line in chosen[2:]]
    assert rows and {r[1] for r in rows} == {"V2"}
    # V2 is ownship wherever it flies; the file listing it first gives the same rows there
    assert chosen == [reordered[0], reordered[1],
                      *(line for line in reordered[2:] if line.split(", ")[1] == "V2")]


def test_cli_several_files_in_one_call_write_daidalus_csvs(tmp_path, capsys):
    names = ["u100-17-level", "u100-17-latlon"]
    files = [str(FILES / "traffic" / f"{n}.daa.gz") for n in names]
    answers = [str(FILES / "alerting" / f"{n}.paper-1.00nmi.csv.gz") for n in names]
    out = tmp_path / "out"
    code = main(["daa", "alerting", *files, "--config", "paper-1.00nmi", "--output", str(out),
                 "--expected", *answers])
    text = capsys.readouterr().out
    assert code == 0 and text.count("every column within tolerance") == 2
    for n in names:
        written = (out / f"{n}.csv").read_text().splitlines()
        assert compare_csv(written, expected(n, "paper-1.00nmi"), n).all_ok
    single = tmp_path / "one.csv"
    assert main(["daa", "alerting", files[0], "--conf", str(FILES / "conf" /
                                                               "paper-1.00nmi.conf"),
                 "--output", str(single)]) == 0
    assert single.read_text() == (out / f"{names[0]}.csv").read_text()


def test_cli_files_on_forked_workers_are_the_single_process_answers(tmp_path, capsys):
    names = TRAFFIC[:4]
    files = [str(FILES / "traffic" / f"{n}.daa.gz") for n in names]
    confs = [paper_conf_of(n) for n in names]
    for k in (1, 2):
        assert main(["daa", "alerting", *files, "--config", *confs, "--workers", str(k),
                     "--output", str(tmp_path / f"w{k}")]) == 0
    for n, c in zip(names, confs, strict=True):
        two = (tmp_path / "w2" / f"{n}.csv").read_text().splitlines()
        assert two == (tmp_path / "w1" / f"{n}.csv").read_text().splitlines()
        assert compare_csv(two, expected(n, c), n).all_ok
    # a bad file met by a worker: one clear error, and no CSV written for any file
    bad = tmp_path / "bad.daa"
    bad.write_text("NAME sx sy sz trk gs vs time\nown 0 0 0 0 100 0 zero\n")
    capsys.readouterr()
    out = tmp_path / "none"
    assert main(["daa", "alerting", *files[:2], str(bad), files[3], "--config", *confs,
                 "--workers", "2", "--output", str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "bad.daa line 2" in err[0] and "allowed numbers" in err[0]
    assert not list(out.glob("*.csv"))


def test_cli_alerting_loads_its_kernel_without_numbas_blas_probe(tmp_path):
    """In a fresh process ``daa alerting`` does not import scipy.linalg (numba's BLAS probe);
    afterwards the import works and numba's probe answers as its own check."""
    import subprocess
    import sys

    src = str(FILES / "traffic" / "u100-17-level.daa.gz")
    code = ("import sys\n"
            "from aamverify.cli import main\n"
            f"assert main(['daa', 'alerting', {src!r}, '--config', 'paper-1.00nmi', "
            f"'--output', {str(tmp_path / 'out.csv')!r}]) == 0\n"
            "print('scipy.linalg' in sys.modules)\n"
            "import numba.np.arraymath as am\n"
            "print(bool(am._HAVE_BLAS), bool(am._HAVE_BLAS) == am._check_blas())\n"
            "import scipy.linalg.cython_blas\n"
            "print('ok')\n")
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          check=True)
    assert done.stdout.split()[-4:] == ["False", "True", "True", "ok"]
    assert (tmp_path / "out.csv").read_text().splitlines() == list(
        expected("u100-17-level", "paper-1.00nmi"))


def test_cli_bands_takes_a_daa_file(tmp_path, capsys):
    out = tmp_path / "bands.jsonl"
    code = main(["daa", "bands", "--daa", str(FILES / "traffic" / "u066-9-level.daa.gz"),
                 "--config", "paper-0.66nmi", "--output", str(out), "--json"])
    assert code == 0 and '"series": 1' in capsys.readouterr().out
    import json

    line = json.loads(out.read_text())
    assert len(line["steps"]) > 100
    assert {"direction_bands_deg", "alert_levels"} <= set(line["steps"][0]["expected"])
