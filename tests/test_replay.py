"""Every export format for every source, each read by a reader that is not our writer: the
replay file by ``simulate --replay`` (bit for bit), CSV by the csv module, KML by xml.etree,
GeoJSON by the ``geojson`` package, the ``.scn`` by BlueSky itself (headless, in a subprocess;
skipped only when ``bluesky-simulator`` is absent), the PNG by Pillow, the ``.daa`` by a parser
of DAIDALUS's format. Sources: a fuzz counterexample (DAA), a perturbed cell case, campaign
scenarios (DAA and Strategic), a strategic plan (``plan strategic --json``) and a collaborative
trace (``simulate collaborative --out``)."""

from __future__ import annotations

import csv
import importlib.util
import io
import json
import math
import os
import shutil
import subprocess
import sys
import textwrap
import xml.etree.ElementTree as ET
from datetime import datetime
from pathlib import Path

import numpy as np
import pytest

from aamverify.cli import main
from aamverify.exchange.replay import trajectory_digest
from aamverify.exchange.sources import fly_source, load_source, scenario_source
from aamverify.flight.kinds import Case
from aamverify.model import load_model
from aamverify.scenarios import family_of

MODEL = load_model(None)
LATTICE = family_of(MODEL, "strategic_u").lattice
KML = {"k": "http://www.opengis.net/kml/2.2", "gx": "http://www.google.com/kml/ext/2.2"}
# the wind case of properties/test_daa.py (two aircraft, a delay, a 14 m/s wind, Δt = 2 s)
FUZZ_CASE = Case("daa", "daa_u1.00nmi", 0, (2, 3),
                 {"delay_s": (0.0, 95.0), "wind_speed_mps": 14.0, "wind_from_deg": 252.0,
                  "decision_period_s": 2.0})
CELL_CASE = Case("cells", "strategic_u", 12345, None,
                 {"delay_s": (0.0, 20.0, 0.0, 0.0), "wind_speed_mps": 3.0, "wind_from_deg": 40.0})
# collab_rec's own perturbations: the intruder appearing at 95 s, a 2 s decision period
CELL_REC_CASE = Case("cells", "collab_rec", 12345, None,
                     {"appear_time_s": 95.0, "decision_period_s": 2.0})


def _run(args: list[str], capsys) -> tuple[int, str, str]:
    rc = main(args)
    out = capsys.readouterr()
    return rc, out.out, out.err


@pytest.fixture(scope="module")
def sources(tmp_path_factory) -> dict[str, str]:
    """Source name -> the file (or ``set:id``) export reads."""
    d = tmp_path_factory.mktemp("sources")
    fuzz = d / "counterexample-0.json"
    fuzz.write_text(json.dumps({"case": FUZZ_CASE.to_json(), "property": "hmd",
                                "mutant": None}))
    cell = d / "cell-counterexample.json"
    cell.write_text(json.dumps({"case": CELL_CASE.to_json(), "property": "hmd"}))
    cell_rec = d / "cell-rec-counterexample.json"
    cell_rec.write_text(json.dumps({"case": CELL_REC_CASE.to_json(), "property": "cell"}))
    plan = d / "plan.json"
    with open(plan, "w") as fh:
        subprocess.run([sys.executable, "-m", "aamverify", "plan", "strategic", "--scenario",
                        "4321", "--json"], stdout=fh, check=True, env=os.environ.copy())
    trace = d / "trace.json"
    subprocess.run([sys.executable, "-m", "aamverify", "simulate", "collaborative",
                    "--set", "collab_rec", "--scenario", "777", "--out", str(trace)],
                   check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    return {"fuzz": str(fuzz), "cell": str(cell), "cell_rec": str(cell_rec), "plan": str(plan),
            "trace": str(trace),
            "daa_scenario": "daa_u1.00nmi:7", "strategic_scenario": "strategic_u:12345",
            "rec_scenario": "daa_rec1.00nmi:5"}


def _export(src: str, fmt: str, out, capsys) -> tuple[int, str]:
    if ":" in src and not os.path.exists(src):
        set_name, sid = src.split(":")
        args = ["export", "--set", set_name, "--scenario", sid]
    else:
        args = ["export", src]
    rc, _, err = _run(args + ["--format", fmt, "--out", str(out)], capsys)
    return rc, err


def _source(src: str):
    if ":" in src and not os.path.exists(src):
        set_name, sid = src.split(":")
        return scenario_source(MODEL, set_name, int(sid))
    return load_source(src)


ALL = ("fuzz", "cell", "plan", "trace", "daa_scenario", "strategic_scenario")


@pytest.mark.parametrize("name", (*ALL, "rec_scenario", "cell_rec"))
def test_json_replays_bit_for_bit(name, sources, tmp_path, capsys):
    out = tmp_path / "r.json"
    assert _export(sources[name], "json", out, capsys)[0] == 0
    rec = json.loads(out.read_text())
    assert rec["format"] == "aamverify-replay/1" and len(rec["model"]["sha256"]) == 64
    assert rec["code_version"].startswith("aamverify ")
    # an independent flight of the same source has the recorded digest ...
    flown = fly_source(MODEL, _source(sources[name]))
    assert trajectory_digest(flown.trajectory) == rec["trajectory_sha256"]
    # ... and so has the replay, in a fresh process
    p = subprocess.run([sys.executable, "-m", "aamverify", "simulate", "--replay", str(out),
                        "--json"], capture_output=True, text=True)
    assert p.returncode == 0, p.stderr
    assert json.loads(p.stdout)["trajectory_sha256"] == rec["trajectory_sha256"]
    # the replay file is itself a source: exported again, it gives the same trajectory
    again = tmp_path / "again.json"
    assert _export(str(out), "json", again, capsys)[0] == 0
    assert json.loads(again.read_text())["trajectory_sha256"] == rec["trajectory_sha256"]


def test_json_records_the_perturbations_and_seed(sources, tmp_path, capsys):
    out = tmp_path / "r.json"
    assert _export(sources["fuzz"], "json", out, capsys)[0] == 0
    spec = json.loads(out.read_text())["source"]["spec"]["case"]
    assert spec["scenario"] == 0 and spec["aircraft"] == [2, 3]
    assert spec["values"]["delay_s"] == [0.0, 95.0] and "noise_seed" in spec


def test_a_changed_model_file_is_one_clear_error(sources, tmp_path, capsys):
    model = tmp_path / "model.toml"
    shutil.copy(MODEL.source, model)
    out = tmp_path / "r.json"
    rc, _, err = _run(["export", "--model", str(model), "--set", "strategic_u",
                       "--scenario", "12345", "--format", "json", "--out", str(out)], capsys)
    assert rc == 0
    assert _run(["simulate", "--replay", str(out)], capsys)[0] == 0
    model.write_text(model.read_text() + "\n# edited\n")
    rc, _, err = _run(["simulate", "--replay", str(out)], capsys)
    assert rc == 2 and len(err.strip().splitlines()) == 1
    assert "model" in err and "changed" in err and "sha256" in err
    # a tampered digest: the replay differs
    rec = json.loads(out.read_text())
    rec["trajectory_sha256"] = "0" * 64
    rec["model"]["file"] = MODEL.source
    rec["model"]["sha256"] = json.loads(out.read_text())["model"]["sha256"]
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps(rec))
    rc, _, err = _run(["simulate", "--replay", str(bad)], capsys)
    assert rc == 2 and "DIFFERS" in err


@pytest.mark.parametrize("name", ALL)
def test_csv_reads_back_with_the_csv_module(name, sources, tmp_path, capsys):
    out = tmp_path / "t.csv"
    assert _export(sources[name], "csv", out, capsys)[0] == 0
    rows = list(csv.DictReader(io.StringIO(out.read_text())))
    flown = fly_source(MODEL, _source(sources[name]))
    traj = flown.trajectory
    present = int(sum(int(traj.end_step[i]) - int(traj.start_step[i]) + 1
                      for i in range(traj.n_aircraft)
                      if not np.isnan(traj.state[:, i, 0]).all()))
    assert len(rows) == present
    assert {r["aircraft"] for r in rows} <= set(flown.names)


@pytest.mark.parametrize("name", ALL)
def test_kml_has_a_gx_track_with_when_per_aircraft(name, sources, tmp_path, capsys):
    out = tmp_path / "t.kml"
    assert _export(sources[name], "kml", out, capsys)[0] == 0
    root = ET.parse(out).getroot()
    assert root.tag == "{http://www.opengis.net/kml/2.2}kml"
    tracks = root.findall("k:Document/k:Placemark/gx:Track", KML)
    assert tracks
    for tr in tracks:
        whens = [datetime.fromisoformat(w.text.replace("Z", "+00:00"))
                 for w in tr.findall("k:when", KML)]
        coords = tr.findall("gx:coord", KML)
        assert len(whens) == len(coords) >= 2 and whens == sorted(whens)


def _ccw(ring: list) -> bool:
    return sum(p[0] * q[1] - q[0] * p[1] for p, q in zip(ring, ring[1:], strict=False)) > 0


@pytest.mark.parametrize("name", ALL)
def test_geojson_is_valid_rfc7946(name, sources, tmp_path, capsys):
    geojson = pytest.importorskip("geojson")
    out = tmp_path / "t.geojson"
    assert _export(sources[name], "geojson", out, capsys)[0] == 0
    parsed = geojson.loads(out.read_text())
    assert isinstance(parsed, geojson.FeatureCollection) and parsed.is_valid, parsed.errors()
    doc = json.loads(out.read_text())  # geojson.loads rounds coordinates to 6 decimals
    kinds = [f["properties"]["kind"] for f in doc["features"]]
    assert kinds.count("cell") == LATTICE.n_cells
    tracks = [f for f in doc["features"] if f["properties"]["kind"] == "track"]
    csv_out = tmp_path / "t.csv"
    _export(sources[name], "csv", csv_out, capsys)
    first = {}
    for r in csv.DictReader(io.StringIO(csv_out.read_text())):
        first.setdefault(r["aircraft"], (float(r["lon_deg"]), float(r["lat_deg"])))
    for f in tracks:
        lon, lat = f["geometry"]["coordinates"][0]  # [lon, lat], not [lat, lon]
        want = first[f["properties"]["aircraft"]]
        assert abs(lon - want[0]) < 1e-8 and abs(lat - want[1]) < 1e-8
        assert len(f["properties"]["times_s"]) == len(f["geometry"]["coordinates"])
    for f in doc["features"]:
        if f["geometry"]["type"] == "Polygon":
            ring = f["geometry"]["coordinates"][0]
            assert ring[0] == ring[-1] and len(ring) == 7 and _ccw(ring)
    held = [f for f in doc["features"] if f["properties"]["kind"] == "held"]
    assert bool(held) == (name not in ("fuzz", "daa_scenario"))


@pytest.mark.parametrize("name", ALL)
def test_png_is_a_picture(name, sources, tmp_path, capsys):
    from PIL import Image

    out = tmp_path / "t.png"
    assert _export(sources[name], "png", out, capsys)[0] == 0
    with Image.open(out) as im:
        assert im.format == "PNG" and min(im.size) > 400


@pytest.mark.parametrize("name", [pytest.param("fuzz", marks=pytest.mark.slow),
                                  pytest.param("strategic_scenario", marks=pytest.mark.slow),
                                  pytest.param("rec_scenario", marks=pytest.mark.slow)])
def test_gif_is_an_animation_of_the_flight(name, sources, tmp_path, capsys):
    from PIL import Image, ImageChops

    from aamverify.exchange.figures import GIF_FRAME_S, GIF_PIXELS

    src = sources[name]
    out = tmp_path / "t.gif"
    assert _export(src, "gif", out, capsys)[0] == 0
    traj = fly_source(MODEL, _source(src)).trajectory
    dt = traj.params.decision_period_s
    instants = traj.state.shape[0]  # 0 .. last, one frame every GIF_FRAME_S and the last
    want = math.ceil(instants / max(1, round(GIF_FRAME_S / dt)))
    want += (instants - 1) % max(1, round(GIF_FRAME_S / dt)) != 0
    with Image.open(out) as im:
        assert im.format == "GIF" and im.size == (GIF_PIXELS, GIF_PIXELS)
        assert im.n_frames == want and im.is_animated
        first = im.convert("RGB")
        im.seek(im.n_frames - 1)
        last = im.convert("RGB")
    assert ImageChops.difference(first, last).getbbox() is not None  # the aircraft moved


def _parse_daa(text: str):
    lines = [ln for ln in text.splitlines() if ln.strip() and not ln.startswith("#")]
    cols = lines[0].split()
    return cols, lines[1].split(), [dict(zip(cols, [f.strip() for f in ln.split(",")],
                                             strict=True)) for ln in lines[2:]]


@pytest.mark.parametrize("name", ["fuzz", "daa_scenario", "rec_scenario"])
def test_daa_traffic_file_of_the_daa_sources(name, sources, tmp_path, capsys):
    out = tmp_path / "t.daa"
    assert _export(sources[name], "daa", out, capsys)[0] == 0
    cols, units, rows = _parse_daa(out.read_text())
    assert cols == ["NAME", "sx", "sy", "sz", "trk", "gs", "vs", "time"] and len(units) == 8
    assert rows and all(0.0 <= float(r["trk"]) < 360.0 for r in rows)
    first: dict[str, str] = {}
    for r in rows:
        first.setdefault(r["time"], r["NAME"])
    assert len(set(first.values())) == 1  # one ownship, first at every time


@pytest.mark.parametrize("name", ["cell", "plan", "trace", "strategic_scenario"])
def test_a_format_a_source_cannot_give_is_one_clear_error(name, sources, tmp_path, capsys):
    rc, err = _export(sources[name], "daa", tmp_path / "t.daa", capsys)
    assert rc == 2 and len(err.strip().splitlines()) == 1 and "no DAA" in err


def test_a_file_that_is_no_source_is_one_clear_error(tmp_path, capsys):
    for text in ("not json at all", json.dumps({"hello": 1}), json.dumps([1, 2])):
        f = tmp_path / "x.json"
        f.write_text(text)
        rc, err = _export(str(f), "csv", tmp_path / "o.csv", capsys)
        assert rc == 2 and "not a source aamverify export reads" in err
        assert len(err.strip().splitlines()) == 1
    rc, err = _export(str(tmp_path / "missing.json"), "csv", tmp_path / "o.csv", capsys)
    assert rc == 2 and "no such file" in err
    rc, err = _export(str(tmp_path / "x.json"), "gpx", tmp_path / "o", capsys)
    assert rc == 2 and "format" in err


# --- BlueSky ---------------------------------------------------------------------------------

BLUESKY = importlib.util.find_spec("bluesky") is not None
_BS_SCRIPT = textwrap.dedent("""
    import json, sys
    import bluesky as bs
    bs.init(mode="sim", detached=True)
    from bluesky import sim, stack, traf
    stack.stack("IC " + sys.argv[1])
    stack.stack("OP")
    times = [float(t) for t in sys.argv[2].split(",")]
    seen, out = set(), {}
    while times:
        sim.step()
        seen |= set(traf.id)
        if sim.simt >= times[0] - 1e-6:
            out[repr(times.pop(0))] = {a: [float(traf.lat[i]), float(traf.lon[i]),
                                           float(traf.tas[i]), float(traf.hdg[i])]
                                       for i, a in enumerate(traf.id)}
    print("RESULT " + json.dumps({"seen": sorted(seen), "at": out}))
""")


def _bluesky(scn: str, times: list[float], cwd, relative: bool = False) -> dict:
    """Load a scenario into BlueSky (headless, its own process) and fly it to ``times``;
    ``relative``: by its path relative to BlueSky's scenario folder, where ``IC`` looks for a
    relative path (not the current folder)."""
    script = _BS_SCRIPT
    if relative:
        script = script.replace('stack.stack("IC " + sys.argv[1])', textwrap.dedent("""\
            import os
            from bluesky import settings
            folder = os.path.abspath(str(bs.resource(settings.scenario_path)))
            stack.stack("IC " + os.path.relpath(sys.argv[1], folder))"""))
    p = subprocess.run([sys.executable, "-c", script, scn, ",".join(map(str, times))],
                       capture_output=True, text=True, cwd=cwd, timeout=900)
    assert p.returncode == 0, p.stderr[-2000:]
    line = [ln for ln in p.stdout.splitlines() if ln.startswith("RESULT ")][-1]
    return json.loads(line[len("RESULT "):])


@pytest.mark.skipif(not BLUESKY, reason="bluesky-simulator is not installed")
@pytest.mark.slow  # 10-25 s each: BlueSky's start-up
@pytest.mark.parametrize(("name", "relative"), [("fuzz", False), ("plan", False),
                                              ("fuzz", True)])
def test_scn_loads_and_flies_in_bluesky(name, relative, sources, tmp_path, capsys):
    import pyproj

    out = tmp_path / "t.scn"
    assert _export(sources[name], "scn", out, capsys)[0] == 0
    lines = out.read_text().splitlines()
    assert lines[0].count("(aamverify)") == 1
    assert all(ln.startswith("#") or ln[:12].count(":") == 2 and ln[11] == ">" for ln in lines)
    flown = fly_source(MODEL, _source(sources[name]))
    traj = flown.trajectory
    dt = traj.params.decision_period_s
    times = [30.0, 110.0, 150.0]
    res = _bluesky(str(out), times, tmp_path, relative)
    assert set(res["seen"]) == set(flown.names)  # every aircraft was created
    geod = pyproj.Geod(ellps="WGS84")
    from aamverify.exchange.formats import samples

    by = {(s.time_s, s.aircraft): s for s in samples(traj, flown.names)}
    for t in times:
        here = res["at"][repr(t)]
        want = {a for (tt, a) in by if abs(tt - round(t / dt) * dt) < 1e-9}
        assert set(here) == want, t  # the same aircraft present (created, not yet deleted)
        for a, (lat, lon, tas, _) in here.items():
            s = by[(round(t / dt) * dt, a)]
            _, _, dist = geod.inv(lon, lat, s.lon_deg, s.lat_deg)
            # BlueSky turns at its own bank angle: its flight follows ours within the lag
            assert dist < 400.0, (t, a, dist)
            assert abs(tas - float(traj.speed[flown.names.index(a)])) < 1.0


def test_simulate_without_a_method_or_replay_is_one_clear_error(capsys, tmp_path):
    rc, _, err = _run(["simulate"], capsys)
    assert rc == 2 and "--replay" in err and len(err.strip().splitlines()) == 1
    f = tmp_path / "x.json"
    f.write_text(json.dumps({"case": FUZZ_CASE.to_json()}))  # a source, but no replay file
    rc, _, err = _run(["simulate", "--replay", str(f)], capsys)
    assert rc == 2 and "not a replay file" in err


@pytest.mark.skipif(not BLUESKY, reason="bluesky-simulator is not installed")
@pytest.mark.slow  # BlueSky's start-up
def test_a_path_relative_to_the_current_folder_loads_nothing_in_bluesky(sources, tmp_path,
                                                                         capsys):
    """BlueSky's ``IC`` reads a relative path from its scenario folder: ``IC t.scn`` from the
    file's own folder creates no aircraft (hence the absolute ``IC`` line export prints)."""
    out = tmp_path / "t.scn"
    rc, said, _ = _run(["export", sources["fuzz"], "--format", "scn", "--out", str(out)],
                       capsys)
    assert rc == 0 and f"IC {out.resolve()}" in said
    res = _bluesky("t.scn", [30.0], tmp_path)
    assert res["seen"] == []


def _is_replay(p: Path) -> bool:
    data = json.loads(p.read_text())
    return isinstance(data, dict) and data.get("format") == "aamverify-replay/1"


COMMITTED_REPLAYS = [p for p in sorted((Path(__file__).resolve().parents[1] / "reports")
                                       .rglob("*.json")) if _is_replay(p)]


@pytest.mark.parametrize("path", COMMITTED_REPLAYS, ids=[p.name for p in COMMITTED_REPLAYS])
def test_the_committed_replay_files_replay_from_a_moved_tree(path, tmp_path, capsys):
    """Written in a checkout elsewhere (an absolute model path of another machine), a replay
    file finds its model file by its path below ``models/`` here, and its hash holds it."""
    rec = json.loads(path.read_text())
    below = rec["model"]["file"].split("/models/", 1)[1]
    rec["model"]["file"] = f"/nowhere/else/models/{below}"
    moved = tmp_path / path.name
    moved.write_text(json.dumps(rec))
    rc, out, err = _run(["simulate", "--replay", str(moved)], capsys)
    assert rc == 0, err
    assert "the same trajectory bit for bit" in out


def test_a_replay_file_exports_with_its_own_model(tmp_path, capsys):
    """A replay file written with a coordination model exports (here to ``.daa``) the flight
    it records, not the default model's: the same files as with ``--model`` named."""
    toward = load_model(Path(__file__).resolve().parents[1] / "models" /
                        "coordination-yield-toward.toml")
    case = Case("daa", "daa_u1.00nmi", 140, (0, 1, 2), {"delay_s": (0.0, 56.0, 0.0)})
    src = tmp_path / "case.json"
    src.write_text(json.dumps({"case": case.to_json(), "property": "hmd", "mutant": None}))
    rec = tmp_path / "r.json"
    assert _run(["export", str(src), "--model", toward.source, "--format", "json", "--out",
                 str(rec)], capsys)[0] == 0
    plain, named = tmp_path / "plain-{ownship}.daa", tmp_path / "named-{ownship}.daa"
    assert _run(["export", str(rec), "--format", "daa", "--out", str(plain)], capsys)[0] == 0
    assert _run(["export", str(rec), "--model", toward.source, "--format", "daa", "--out",
                 str(named)], capsys)[0] == 0
    paper = tmp_path / "paper-{ownship}.daa"
    assert _run(["export", str(src), "--format", "daa", "--out", str(paper)], capsys)[0] == 0
    for own in ("V0", "V1", "V2"):
        a, b = (Path(str(p).replace("{ownship}", own)).read_text() for p in (plain, named))
        assert a == b
    assert any(Path(str(plain).replace("{ownship}", o)).read_text()
               != Path(str(paper).replace("{ownship}", o)).read_text() for o in ("V0", "V1"))
    # a model file that is not the replay's is one clear error
    rc, _, err = _run(["export", str(rec), "--format", "daa", "--model", MODEL.source,
                       "--out", str(plain)], capsys)
    assert rc == 2 and "sha256" in err and len(err.strip().splitlines()) == 1
