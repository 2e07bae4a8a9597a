"""Trajectory export, each format read back by a reader that is not our writer: the csv module,
xml.etree (KML 2.2 structure and namespaces), and a parser of DAIDALUS's ``.daa`` format; the
positions are mapped back with a geodesic (pyproj.Geod) and must land on the simulated x, y."""

import csv
import io
import math
import xml.etree.ElementTree as ET
from datetime import datetime

import numpy as np
import pytest

from aamverify.daa.kernels import params_array
from aamverify.exchange.formats import (
    CSV_COLUMNS,
    REFERENCE_LAT_LON,
    samples,
    to_csv,
    to_kml,
    write,
)
from aamverify.flight.daa_loop import simulate
from aamverify.flight.kinematics import Guidance, Perturbation, flight_params
from aamverify.model import load_model

pyproj = pytest.importorskip("pyproj")
MODEL = load_model(None)
FP = flight_params(MODEL)
P100 = params_array(MODEL.daa, 1.0, MODEL.aircraft.ground_speed_mps,
                    MODEL.aircraft.turn_rate_deg_s)
O3 = np.array([[0.0, -8000.0], [0.0, 8000.0], [-8000.0, 0.0]])
D3 = np.array([[0.0, 8000.0], [0.0, -8000.0], [8000.0, 0.0]])
TRAJ = simulate(O3, D3, FP, Guidance.DAA, P100,
                Perturbation(delay_s=(0.0, 12.0, 0.0), wind_mps=(3.0, -2.0)))
NAMES = ["V0", "V1", "V2"]
GEOD = pyproj.Geod(ellps="WGS84")
KNOT = 1852.0 / 3600.0


def _xy_of(lat: float, lon: float) -> tuple[float, float]:
    """The plane point of a geodetic position: azimuthal equidistant about the reference, i.e.
    the geodesic distance and azimuth from the reference point (independent of the writer)."""
    lat0, lon0 = REFERENCE_LAT_LON
    az, _, dist = GEOD.inv(lon0, lat0, lon, lat)
    return dist * math.sin(math.radians(az)), dist * math.cos(math.radians(az))


def _expected_states():
    """(time, name) -> (x, y) of every present aircraft at every decision instant."""
    out = {}
    for i, name in enumerate(NAMES):
        for k in range(int(TRAJ.start_step[i]), int(TRAJ.end_step[i]) + 1):
            out[(round(k * FP.decision_period_s, 3), name)] = TRAJ.state[k, i, :2]
    return out


def test_csv_reads_back_with_the_csv_module():
    text = to_csv(samples(TRAJ, NAMES))
    rows = list(csv.DictReader(io.StringIO(text)))
    assert tuple(rows[0].keys()) == CSV_COLUMNS
    want = _expected_states()
    assert len(rows) == len(want)
    for r in rows:
        x, y = want[(float(r["time_s"]), r["aircraft"])]
        assert abs(float(r["x_m"]) - x) < 1e-4 and abs(float(r["y_m"]) - y) < 1e-4
        gx, gy = _xy_of(float(r["lat_deg"]), float(r["lon_deg"]))
        assert math.hypot(gx - x, gy - y) < 1e-3
    # the wind is in the ground speed: not the airspeed
    assert any(abs(float(r["ground_speed_mps"]) - FP.speed_mps) > 0.5 for r in rows)


def test_kml_is_kml_2_2_with_one_gx_track_per_aircraft():
    root = ET.fromstring(to_kml(samples(TRAJ, NAMES)))
    ns = {"k": "http://www.opengis.net/kml/2.2", "gx": "http://www.google.com/kml/ext/2.2"}
    assert root.tag == "{http://www.opengis.net/kml/2.2}kml"
    marks = root.findall("k:Document/k:Placemark", ns)
    tracks = [m for m in marks if m.find("gx:Track", ns) is not None]
    lines = [m for m in marks if m.find("k:LineString", ns) is not None]
    assert sorted(m.find("k:name", ns).text for m in tracks) == NAMES and len(lines) == 3
    # 1,000 ft above the ground, as the .daa and .scn: every track and path
    modes = [e.text for e in root.iter("{http://www.opengis.net/kml/2.2}altitudeMode")]
    assert modes == ["relativeToGround"] * 6
    assert {c.text.split()[2] for c in root.iter("{http://www.google.com/kml/ext/2.2}coord")} \
        == {"304.80"}
    want = _expected_states()
    for m in tracks:
        name = m.find("k:name", ns).text
        whens = [datetime.fromisoformat(w.text.replace("Z", "+00:00"))
                 for w in m.findall("gx:Track/k:when", ns)]
        coords = [c.text.split() for c in m.findall("gx:Track/gx:coord", ns)]
        assert len(whens) == len(coords) > 100
        t0 = whens[0]
        for w, (lon, lat, _alt) in zip(whens, coords, strict=True):
            x, y = want[(round((w - t0).total_seconds() + (12.0 if name == "V1" else 0.0), 3),
                         name)]
            gx, gy = _xy_of(float(lat), float(lon))
            assert math.hypot(gx - x, gy - y) < 1e-3


def _parse_daa(text: str):
    """DAIDALUS traffic file: a header of column names, a row of bracketed units, then
    comma-separated rows; returns (columns, units, rows as dicts)."""
    lines = [ln for ln in text.splitlines() if ln.strip() and not ln.startswith("#")]
    cols = lines[0].split()
    units = lines[1].split()
    rows = [dict(zip(cols, [f.strip() for f in ln.split(",")], strict=True))
            for ln in lines[2:]]
    return cols, units, rows


def _daa_rows_of_v0():
    """(time, name) of the rows the loop's DAA saw at the instants V0 took a decision."""
    dt = FP.decision_period_s
    rows = set()
    for i, name in enumerate(NAMES):
        gone = int(TRAJ.end_step[i]) if TRAJ.arrived[i] else -1
        for k in range(int(TRAJ.start_step[i]), int(TRAJ.end_step[i]) + 1):
            if k < TRAJ.turn.shape[0] and k != gone:
                rows.add((k * dt, name))
    v0 = {t for t, n in rows if n == "V0"}
    return {(t, n) for t, n in rows if t in v0}


def test_daa_file_follows_the_daidalus_format_in_the_lattice_frame(tmp_path):
    path = tmp_path / "case.daa"
    write(TRAJ, "daa", str(path), NAMES)
    cols, units, rows = _parse_daa(path.read_text())
    assert cols == ["NAME", "sx", "sy", "sz", "trk", "gs", "vs", "time"]
    assert units == ["[none]", "[m]", "[m]", "[ft]", "[deg]", "[m/s]", "[fpm]", "[s]"]
    want = _expected_states()
    assert {(float(r["time"]), r["NAME"]) for r in rows} == _daa_rows_of_v0()
    assert len(rows) == len(_daa_rows_of_v0())
    by_time: dict[float, list[str]] = {}
    for r in rows:
        t = float(r["time"])
        by_time.setdefault(t, []).append(r["NAME"])
        x, y = want[(t, r["NAME"])]
        assert float(r["sx"]) == x and float(r["sy"]) == y  # the loop's own numbers
        assert 0.0 <= float(r["trk"]) < 360.0 and float(r["vs"]) == 0.0
        assert float(r["sz"]) == 1000.0
        assert abs(float(r["gs"]) - FP.speed_mps) < 4.0  # 44.4 m/s with a 3.6 m/s wind
    assert all(names[0] == "V0" for names in by_time.values())  # the ownship first


def test_geodetic_daa_file_is_on_daidalus_sphere(tmp_path):
    """Read back by PROJ's orthographic projection of a sphere of DAIDALUS's radius (the
    tangent-plane projection of DAIDALUS's ENUProjection): the plane x, y."""
    path = tmp_path / "case.daa"
    write(TRAJ, "daa", str(path), NAMES, ownship="V1", daa_frame="geodetic")
    cols, units, rows = _parse_daa(path.read_text())
    assert cols == ["NAME", "lat", "lon", "alt", "trk", "gs", "vs", "time"]
    assert units == ["[none]", "[deg]", "[deg]", "[ft]", "[deg]", "[m/s]", "[fpm]", "[s]"]
    lat0, lon0 = REFERENCE_LAT_LON
    ortho = pyproj.Proj(f"+proj=ortho +R=6366707.0195 +lat_0={lat0} +lon_0={lon0}")
    want = _expected_states()
    assert rows[0]["NAME"] == "V1" and float(rows[0]["time"]) == 12.0  # V1 departs at 12 s
    for r in rows:
        x, y = want[(float(r["time"]), r["NAME"])]
        gx, gy = ortho(float(r["lon"]), float(r["lat"]))
        assert math.hypot(gx - x, gy - y) < 1e-6


def test_export_cli_writes_each_format(tmp_path, capsys):
    from aamverify.cli import main

    for fmt in ("csv", "kml", "daa"):
        out = tmp_path / f"s.{fmt}"
        assert main(["export", "--set", "daa_u1.00nmi", "--scenario", "7", "--format", fmt,
                     "--out", str(out)]) == 0
        assert out.stat().st_size > 1000
    assert main(["export", "--set", "daa_u1.00nmi", "--scenario", "7", "--format", "gpx",
                 "--out", str(tmp_path / "x")]) == 2
    assert "format" in capsys.readouterr().err
