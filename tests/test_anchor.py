"""The geodetic anchor of the model file (``[airspace] anchor_lat_deg``, ``anchor_lon_deg``)
moves every export with it: the same flight exported under two anchors, read back by the
``geojson`` package (validity) and the json module, and by xml.etree (KML), maps back, about
each file's own anchor by a projection built here, to the same plane points, while its
latitudes and longitudes move with the anchor; the centre cell's polygon is centred on it."""

import json
import math
import xml.etree.ElementTree as ET

import numpy as np
import pytest

from aamverify.cli import main
from aamverify.model import default_models_dir

geojson = pytest.importorskip("geojson")
pyproj = pytest.importorskip("pyproj")
PAPER = default_models_dir() / "paper.toml"
BERLIN = (52.52, 13.405)
KML = {"k": "http://www.opengis.net/kml/2.2", "gx": "http://www.google.com/kml/ext/2.2"}


def _moved_model(tmp_path, lat: float, lon: float):
    text = PAPER.read_text(encoding="utf-8")
    text = text.replace("anchor_lat_deg = 47.6", f"anchor_lat_deg = {lat}")
    text = text.replace("anchor_lon_deg = -122.3", f"anchor_lon_deg = {lon}")
    path = tmp_path / "moved.toml"
    path.write_text(text, encoding="utf-8")
    return path


def _plane(lat0: float, lon0: float):
    """lon, lat -> x, y: azimuthal equidistant about (lat0, lon0), independent of the writer."""
    crs = pyproj.CRS.from_proj4(f"+proj=aeqd +lat_0={lat0} +lon_0={lon0} +ellps=WGS84 +units=m")
    return pyproj.Transformer.from_crs("EPSG:4326", crs, always_xy=True)


def _export(tmp_path, fmt: str, model=None, set_name="daa_u1.00nmi", sid="7") -> str:
    out = tmp_path / f"{set_name}-{'moved' if model else 'paper'}.{fmt}"
    args = ["export", "--set", set_name, "--scenario", sid, "--format", fmt, "--out", str(out)]
    assert main(args + (["--model", str(model)] if model else [])) == 0
    return out.read_text()


def _geojson_tracks(text: str) -> dict:
    assert geojson.loads(text).is_valid
    doc = json.loads(text)  # the coordinates as written (geojson rounds to 6 decimals)
    return {f["properties"]["aircraft"]: np.array(f["geometry"]["coordinates"])
            for f in doc["features"] if f["properties"]["kind"] == "track"}


def test_geojson_moves_with_the_anchor(tmp_path, capsys):
    moved = _moved_model(tmp_path, *BERLIN)
    for set_name, sid in (("daa_u1.00nmi", "7"), ("strategic_u", "12345")):
        a = _geojson_tracks(_export(tmp_path, "geojson", None, set_name, sid))
        b = _geojson_tracks(_export(tmp_path, "geojson", moved, set_name, sid))
        assert a.keys() == b.keys() and a
        pa, pb = _plane(47.6, -122.3), _plane(*BERLIN)
        for name in a:
            xa, ya = pa.transform(a[name][:, 0], a[name][:, 1])
            xb, yb = pb.transform(b[name][:, 0], b[name][:, 1])
            assert np.allclose(xa, xb, atol=0.05) and np.allclose(ya, yb, atol=0.05)
            assert abs(np.mean(b[name][:, 1]) - BERLIN[0]) < 0.2  # within the airspace
            assert abs(np.mean(a[name][:, 1]) - 47.6) < 0.2
    doc = json.loads(_export(tmp_path, "geojson", moved, "strategic_u", "12345"))
    centre = next(f for f in doc["features"] if f["properties"].get("cell") == 0
                  and f["properties"]["kind"] == "cell")
    ring = np.array(centre["geometry"]["coordinates"][0][:-1])
    x, y = _plane(*BERLIN).transform(ring[:, 0], ring[:, 1])
    assert math.hypot(np.mean(x), np.mean(y)) < 0.05  # the centre cell sits on the anchor


def test_kml_moves_with_the_anchor(tmp_path, capsys):
    moved = _moved_model(tmp_path, -33.87, 151.21)  # Sydney: south and east of Greenwich

    def coords(text: str) -> np.ndarray:
        root = ET.fromstring(text)
        return np.array([[float(v) for v in c.text.split()[:2]]
                         for c in root.iter(f"{{{KML['gx']}}}coord")])

    a, b = coords(_export(tmp_path, "kml")), coords(_export(tmp_path, "kml", moved))
    assert a.shape == b.shape and len(a) > 100
    xa, ya = _plane(47.6, -122.3).transform(a[:, 0], a[:, 1])
    xb, yb = _plane(-33.87, 151.21).transform(b[:, 0], b[:, 1])
    assert np.allclose(xa, xb, atol=0.05) and np.allclose(ya, yb, atol=0.05)
    assert (b[:, 1] < 0).all() and (b[:, 0] > 150).all()


def test_an_explicit_reference_still_overrides_the_model(tmp_path, capsys):
    moved = _moved_model(tmp_path, *BERLIN)
    out = tmp_path / "x.geojson"
    assert main(["export", "--set", "daa_u1.00nmi", "--scenario", "7", "--format", "geojson",
                 "--model", str(moved), "--reference", "10,20", "--out", str(out)]) == 0
    tracks = _geojson_tracks(out.read_text())
    lat = np.concatenate([t[:, 1] for t in tracks.values()])
    assert abs(lat.mean() - 10) < 0.2
    assert json.loads(out.read_text())["type"] == "FeatureCollection"
