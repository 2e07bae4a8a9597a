"""Trajectory export in the formats air-traffic tools open: plain CSV, KML (Google Earth) and
DAIDALUS's ``.daa`` traffic files.

Rows are the states at the decision instants (every ``Δt``, 1 s in the paper) of every aircraft
present then (from its departure to its arrival or the timeout). Geodesy: the simulator's plane
(x East, y North, metres) is mapped to WGS 84 latitude/longitude by an azimuthal equidistant
projection centred on a reference point (:data:`REFERENCE_LAT_LON`, the lattice's centre cell;
pyproj/PROJ ``+proj=aeqd``): the local tangent-plane map whose distances and bearings from the
centre are exact, with a scale error below 1e-5 within the 10.4 km airspace. The reference point
is arbitrary (the paper gives none); every writer takes another one.

Track is the ground track (clockwise from North, degrees) and ground speed the norm of the
ground velocity (airspeed along the heading plus the wind), as DAIDALUS expects them.
"""

from __future__ import annotations

import csv
import io
import math
from collections.abc import Sequence
from dataclasses import dataclass
from datetime import UTC, datetime, timedelta
from xml.sax.saxutils import escape

import numpy as np

from aamverify.sim import Trajectory

__all__ = [
    "CSV_COLUMNS",
    "DAA_COLUMNS",
    "DAA_UNITS",
    "EPOCH",
    "FORMATS",
    "REFERENCE_LAT_LON",
    "Sample",
    "export_scenario",
    "projection",
    "samples",
    "to_csv",
    "to_daa",
    "to_kml",
    "write",
]

REFERENCE_LAT_LON = (47.6, -122.3)
"""Default geodetic anchor of the lattice centre (deg): an arbitrary point, documented."""
EPOCH = datetime(2000, 1, 1, tzinfo=UTC)
"""KML ``<when>`` of simulated time 0."""
FORMATS = ("csv", "kml", "daa")
CSV_COLUMNS = ("time_s", "aircraft", "x_m", "y_m", "lat_deg", "lon_deg", "track_deg",
               "ground_speed_mps", "alert")
DAA_COLUMNS = ("NAME", "lat", "lon", "alt", "trk", "gs", "vs", "time")
DAA_UNITS = ("[none]", "[deg]", "[deg]", "[ft]", "[deg]", "[knot]", "[fpm]", "[s]")
KML_NS = "http://www.opengis.net/kml/2.2"
GX_NS = "http://www.google.com/kml/ext/2.2"
FT_M = 0.3048
KNOT_MPS = 1852.0 / 3600.0


def projection(reference: tuple[float, float] = REFERENCE_LAT_LON):
    """A pyproj ``Transformer`` from WGS 84 (lon, lat) to the plane (x, y) about ``reference``;
    ``.transform(..., direction="INVERSE")`` goes back."""
    from pyproj import CRS, Transformer

    lat0, lon0 = reference
    plane = CRS.from_proj4(f"+proj=aeqd +lat_0={lat0!r} +lon_0={lon0!r} +x_0=0 +y_0=0 "
                           "+ellps=WGS84 +units=m +no_defs")
    return Transformer.from_crs(CRS.from_epsg(4326), plane, always_xy=True)


@dataclass(frozen=True)
class Sample:
    """One aircraft at one decision instant."""

    time_s: float
    aircraft: str
    x_m: float
    y_m: float
    lat_deg: float
    lon_deg: float
    track_deg: float
    ground_speed_mps: float
    alert: int


def samples(traj: Trajectory, names: Sequence[str] | None = None,
            reference: tuple[float, float] = REFERENCE_LAT_LON) -> list[Sample]:
    """Every present aircraft's state at every decision instant, in time then aircraft order."""
    n = traj.n_aircraft
    names = list(names) if names is not None else [f"V{i}" for i in range(n)]
    dt = traj.params.decision_period_s
    start, end = traj.start_step, traj.end_step
    ks, ids = [], []
    for k in range(traj.state.shape[0]):
        for i in range(n):
            if start[i] <= k <= end[i]:
                ks.append(k)
                ids.append(i)
    ks_a, ids_a = np.array(ks, dtype=np.int64), np.array(ids, dtype=np.int64)
    x = traj.state[ks_a, ids_a, 0]
    y = traj.state[ks_a, ids_a, 1]
    psi = traj.state[ks_a, ids_a, 2]
    vx = traj.speed[ids_a] * np.sin(psi) + traj.wind[0]
    vy = traj.speed[ids_a] * np.cos(psi) + traj.wind[1]
    lon, lat = projection(reference).transform(x, y, direction="INVERSE")
    trk = np.degrees(np.arctan2(vx, vy)) % 360.0
    gs = np.hypot(vx, vy)
    return [Sample(float(k * dt), names[i], float(x[q]), float(y[q]), float(lat[q]),
                   float(lon[q]), float(trk[q]), float(gs[q]), int(traj.alert[k, i]))
            for q, (k, i) in enumerate(zip(ks, ids, strict=True))]


def to_csv(rows: list[Sample]) -> str:
    """Plain CSV with a header row (:data:`CSV_COLUMNS`), SI units and degrees."""
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(CSV_COLUMNS)
    for r in rows:
        w.writerow([f"{r.time_s:.3f}", r.aircraft, f"{r.x_m:.4f}", f"{r.y_m:.4f}",
                    f"{r.lat_deg:.10f}", f"{r.lon_deg:.10f}", f"{r.track_deg:.6f}",
                    f"{r.ground_speed_mps:.6f}", r.alert])
    return buf.getvalue()


def to_daa(rows: list[Sample], ownship: str | None = None, alt_ft: float = 1000.0) -> str:
    """DAIDALUS's traffic-file format: the header ``NAME lat lon alt trk gs vs time``, the units
    row, then one comma-separated row per aircraft per time, the ownship first at every time
    (default: the first aircraft present at time 0). All aircraft fly level at ``alt_ft``."""
    own = ownship if ownship is not None else (rows[0].aircraft if rows else "V0")
    lines = [" ".join(DAA_COLUMNS), " ".join(DAA_UNITS)]
    by_time: dict[float, list[Sample]] = {}
    for r in rows:
        by_time.setdefault(r.time_s, []).append(r)
    for t in sorted(by_time):
        group = sorted(by_time[t], key=lambda r: r.aircraft != own)
        for r in group:
            lines.append(f"{r.aircraft}, {r.lat_deg:.10f}, {r.lon_deg:.10f}, {alt_ft:.1f}, "
                         f"{r.track_deg:.6f}, {r.ground_speed_mps / KNOT_MPS:.6f}, 0.0, {t:.3f}")
    return "\n".join(lines) + "\n"


def to_kml(rows: list[Sample], title: str = "aamverify trajectories",
           alt_ft: float = 1000.0) -> str:
    """KML 2.2 for Google Earth: per aircraft a Placemark with a ``gx:Track`` (``<when>`` times
    from :data:`EPOCH` and ``<gx:coord>`` lon lat alt) and one with a ``LineString``."""
    alt = alt_ft * FT_M
    tracks: dict[str, list[Sample]] = {}
    for r in rows:
        tracks.setdefault(r.aircraft, []).append(r)
    out = ['<?xml version="1.0" encoding="UTF-8"?>',
           f'<kml xmlns="{KML_NS}" xmlns:gx="{GX_NS}">', "<Document>",
           f"<name>{escape(title)}</name>"]
    for name, rs in tracks.items():
        out.append(f"<Placemark><name>{escape(name)}</name><gx:Track>"
                   "<altitudeMode>absolute</altitudeMode>")
        out += [f"<when>{(EPOCH + timedelta(seconds=r.time_s)).isoformat().replace('+00:00', 'Z')}"
                "</when>" for r in rs]
        out += [f"<gx:coord>{r.lon_deg:.10f} {r.lat_deg:.10f} {alt:.2f}</gx:coord>" for r in rs]
        out.append("</gx:Track></Placemark>")
        coords = " ".join(f"{r.lon_deg:.10f},{r.lat_deg:.10f},{alt:.2f}" for r in rs)
        out.append(f"<Placemark><name>{escape(name)} path</name><LineString>"
                   f"<altitudeMode>absolute</altitudeMode><coordinates>{coords}</coordinates>"
                   "</LineString></Placemark>")
    out += ["</Document>", "</kml>"]
    return "\n".join(out) + "\n"


def write(traj: Trajectory, fmt: str, path: str, names: Sequence[str] | None = None,
          reference: tuple[float, float] = REFERENCE_LAT_LON, title: str = "") -> None:
    """Write a trajectory as ``fmt`` (one of :data:`FORMATS`), whole or not at all."""
    import os

    rows = samples(traj, names, reference)
    if fmt == "csv":
        text = to_csv(rows)
    elif fmt == "kml":
        text = to_kml(rows, title or "aamverify trajectories")
    elif fmt == "daa":
        text = to_daa(rows)
    else:
        raise ValueError(f"format {fmt!r}: allowed {', '.join(FORMATS)}")
    tmp = f"{path}.partial"
    with open(tmp, "w", encoding="utf-8", newline="") as fh:
        fh.write(text)
    os.replace(tmp, path)


def degrees_ok(lat: float, lon: float) -> bool:
    """A latitude/longitude pair a reference point may take."""
    return -89.0 <= lat <= 89.0 and -180.0 <= lon <= 180.0 and math.isfinite(lat + lon)


def export_scenario(model, set_name: str, scenario_id: int, fmt: str, path: str,
                    reference: tuple[float, float] = REFERENCE_LAT_LON) -> None:
    """Simulate one scenario of a ``daa_u*`` set (unperturbed) and write it as ``fmt``."""
    from aamverify.campaign import daa_family, daa_setup, simulate_scenario
    from aamverify.errors import InputError

    if fmt not in FORMATS:
        raise InputError(f"--format {fmt!r}: allowed {', '.join(FORMATS)}")
    daa_family(model, set_name).check_id(scenario_id)
    _, traj, _ = simulate_scenario(daa_setup(model, set_name), scenario_id)
    write(traj, fmt, path, reference=reference,
          title=f"{set_name} scenario {scenario_id} (aamverify)")

