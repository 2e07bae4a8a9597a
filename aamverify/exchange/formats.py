"""Trajectory export in the formats air-traffic tools open: plain CSV, KML (Google Earth),
DAIDALUS's ``.daa`` traffic files, GeoJSON (RFC 7946) and BlueSky scenarios (``.scn``).
(The replayable ``json`` and the ``png`` picture are :mod:`aamverify.exchange.sources`'s.)

Rows are the states at the decision instants (every ``Δt``, 1 s in the paper) of every aircraft
present then (from its departure to its arrival or the timeout). Geodesy: the simulator's plane
(x East, y North, metres) is mapped to WGS 84 latitude/longitude by an azimuthal equidistant
projection centred on a reference point, the centre cell's centroid (the model file's
``[airspace] anchor_lat_deg``, ``anchor_lon_deg``; default :data:`REFERENCE_LAT_LON`;
pyproj/PROJ ``+proj=aeqd``): the local tangent-plane map whose distances and bearings from the
centre are exact, with a scale error below 1e-5 within the 10.4 km airspace. The anchor is
arbitrary (the paper gives none); every writer takes another one.

Track is the ground track (clockwise from North, degrees) and ground speed the norm of the
ground velocity (airspeed along the heading plus the wind), as DAIDALUS expects them.

The ``.daa`` file gives DAIDALUS the closed loop's own geometry (:func:`daa_samples`,
:func:`to_daa`): by default in DAIDALUS's Euclidean columns (``sx sy sz``: x East, y North of
the lattice frame, tracks from its north), the very numbers the loop's DAA computed with; or,
``geodetic``, as lat/lon on DAIDALUS's own sphere (:data:`~aamverify.daa.daafile.EARTH_RADIUS_M`)
placed by the inverse of the tangent-plane projection DAIDALUS applies (about the anchor), with
true-north tracks: DAIDALUS then projects about each call's ownship instead, so positions agree
to centimetres, not bits. One ownship per file, and only the rows the loop's DAA saw.
"""

from __future__ import annotations

import csv
import io
import json
import math
import os
from collections.abc import Sequence
from dataclasses import dataclass
from datetime import UTC, datetime, timedelta
from xml.sax.saxutils import escape

import numpy as np
from pyproj import CRS, Transformer

from aamverify.daa.daafile import EARTH_RADIUS_M
from aamverify.flight.kinematics import Trajectory
from aamverify.model import DEFAULT_ANCHOR

__all__ = [
    "CSV_COLUMNS",
    "DAA_COLUMNS",
    "DAA_FRAMES",
    "DAA_GEO_COLUMNS",
    "DAA_GEO_UNITS",
    "DAA_UNITS",
    "EPOCH",
    "FORMATS",
    "REFERENCE_LAT_LON",
    "SCN_TYPE",
    "TEXT_FORMATS",
    "Sample",
    "daa_samples",
    "projection",
    "samples",
    "sphere_state",
    "to_csv",
    "to_daa",
    "to_geojson",
    "to_kml",
    "to_scn",
    "write",
]

REFERENCE_LAT_LON = DEFAULT_ANCHOR
"""Default geodetic anchor of the lattice centre (deg): a model file's ``[airspace]
anchor_lat_deg``/``anchor_lon_deg`` when it names none (:data:`aamverify.model.DEFAULT_ANCHOR`);
the exports of a model's flights use that model's anchor."""
EPOCH = datetime(2000, 1, 1, tzinfo=UTC)
"""KML ``<when>`` of simulated time 0."""
FORMATS = ("csv", "kml", "daa")
"""The formats of a fuzz counterexample's folder and of ``export --scenario`` before issue 12
item 5 (their output is unchanged)."""
TEXT_FORMATS = ("csv", "kml", "daa", "geojson", "scn")
SCN_TYPE = "EC35"
"""BlueSky aircraft type of the ``.scn`` files: a light helicopter BlueSky's performance model
knows (cruise above the paper's 86 kt; an unknown type gets BlueSky's defaults)."""
CSV_COLUMNS = ("time_s", "aircraft", "x_m", "y_m", "lat_deg", "lon_deg", "track_deg",
               "ground_speed_mps", "alert")
DAA_COLUMNS = ("NAME", "sx", "sy", "sz", "trk", "gs", "vs", "time")
DAA_UNITS = ("[none]", "[m]", "[m]", "[ft]", "[deg]", "[m/s]", "[fpm]", "[s]")
"""The default ``.daa`` columns: Euclidean, in the lattice frame's metres (exact)."""
DAA_GEO_COLUMNS = ("NAME", "lat", "lon", "alt", "trk", "gs", "vs", "time")
DAA_GEO_UNITS = ("[none]", "[deg]", "[deg]", "[ft]", "[deg]", "[m/s]", "[fpm]", "[s]")
"""The ``geodetic`` ``.daa`` columns: lat/lon on DAIDALUS's sphere, true-north tracks."""
DAA_FRAMES = ("euclidean", "geodetic")
SPHERE_STEP_S = 10.0
"""DAIDALUS's ENUProjection projects a geodetic velocity by flying it this long."""
KML_NS = "http://www.opengis.net/kml/2.2"
GX_NS = "http://www.google.com/kml/ext/2.2"
FT_M = 0.3048
KNOT_MPS = 1852.0 / 3600.0


def projection(reference: tuple[float, float] = REFERENCE_LAT_LON):
    """A pyproj ``Transformer`` from WGS 84 (lon, lat) to the plane (x, y) about ``reference``;
    ``.transform(..., direction="INVERSE")`` goes back."""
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
    speed = np.asarray(traj.speed)  # set by Trajectory itself when not given
    vx = speed[ids_a] * np.sin(psi) + traj.wind[0]
    vy = speed[ids_a] * np.cos(psi) + traj.wind[1]
    lon, lat = projection(reference).transform(x, y, direction="INVERSE")
    trk = np.degrees(np.arctan2(vx, vy)) % 360.0
    gs = np.hypot(vx, vy)
    return [Sample(float(k * dt), names[i], float(x[q]), float(y[q]), float(lat[q]),
                   float(lon[q]), float(trk[q]), float(gs[q]), int(traj.alert[k, i]))
            for q, (k, i) in enumerate(zip(ks, ids, strict=True))]


def daa_samples(traj: Trajectory, names: Sequence[str] | None = None,
                reference: tuple[float, float] = REFERENCE_LAT_LON) -> list[Sample]:
    """The rows the closed loop's DAA saw: an aircraft at the decision instants it took a
    decision (from its departure; not at its arrival instant, where the loop no longer counts
    it, nor at the last instant of a timeout, where no decision is made)."""
    n = traj.n_aircraft
    names = list(names) if names is not None else [f"V{i}" for i in range(n)]
    dt = traj.params.decision_period_s
    decisions = traj.turn.shape[0]
    gone = {names[i]: int(traj.end_step[i]) for i in range(n) if traj.arrived[i]}
    out = []
    for r in samples(traj, names, reference):
        k = int(round(r.time_s / dt))
        if k < decisions and gone.get(r.aircraft, -1) != k:
            out.append(r)
    return out


def sphere_state(x: np.ndarray, y: np.ndarray, vx: np.ndarray, vy: np.ndarray,
                 reference: tuple[float, float]) -> tuple[np.ndarray, ...]:
    """Latitude, longitude (deg), true track (deg) and ground speed (m/s) on DAIDALUS's sphere
    of plane states: the point whose tangent-plane projection about ``reference`` (DAIDALUS's
    ENUProjection) is ``(x, y)``, and the great circle that reaches the point of
    ``(x + 10 vx, y + 10 vy)`` in 10 s (as ENUProjection projects a velocity)."""
    R = EARTH_RADIUS_M
    lat0, lon0 = (math.radians(a) for a in reference)
    up = np.array([math.cos(lat0) * math.cos(lon0), math.cos(lat0) * math.sin(lon0),
                   math.sin(lat0)])
    east = np.array([-math.sin(lon0), math.cos(lon0), 0.0])
    north = np.cross(up, east)

    def point(px: np.ndarray, py: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        pz = np.sqrt(R * R - px * px - py * py)
        p = px[:, None] * east + py[:, None] * north + pz[:, None] * up
        return np.arcsin(p[:, 2] / R), np.arctan2(p[:, 1], p[:, 0])

    x, y, vx, vy = (np.asarray(a, dtype=np.float64) for a in (x, y, vx, vy))
    lat1, lon1 = point(x, y)
    lat2, lon2 = point(x + SPHERE_STEP_S * vx, y + SPHERE_STEP_S * vy)
    dlon = lon2 - lon1
    trk = np.arctan2(np.sin(dlon) * np.cos(lat2), np.cos(lat1) * np.sin(lat2)
                     - np.sin(lat1) * np.cos(lat2) * np.cos(dlon))
    hav = (np.sin((lat2 - lat1) / 2) ** 2
           + np.cos(lat1) * np.cos(lat2) * np.sin(dlon / 2) ** 2)
    dist = 2.0 * R * np.arcsin(np.sqrt(hav))
    return (np.degrees(lat1), np.degrees(lon1), np.degrees(trk) % 360.0,
            dist / SPHERE_STEP_S)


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


def to_daa(rows: list[Sample], ownship: str | None = None, alt_ft: float = 1000.0,
           frame: str = "euclidean",
           reference: tuple[float, float] = REFERENCE_LAT_LON) -> str:
    """DAIDALUS's traffic-file format for one ``ownship`` (default: the first aircraft of
    ``rows``): a comment, the header (:data:`DAA_COLUMNS`, or :data:`DAA_GEO_COLUMNS` when
    ``frame`` is ``geodetic``), the units row, then at every time the ownship is present its
    row first and the other aircraft's, comma-separated, numbers written to round-trip
    exactly. All aircraft fly level at ``alt_ft``."""
    if frame not in DAA_FRAMES:
        raise ValueError(f"frame {frame!r}: allowed {', '.join(DAA_FRAMES)}")
    own = ownship if ownship is not None else (rows[0].aircraft if rows else "V0")
    geo = frame == "geodetic"
    cols, units = (DAA_GEO_COLUMNS, DAA_GEO_UNITS) if geo else (DAA_COLUMNS, DAA_UNITS)
    where = ("lat/lon on DAIDALUS's sphere (R 6366707.0195 m), tangent plane at "
             f"{reference[0]!r}, {reference[1]!r}, true tracks" if geo else
             "sx East, sy North of the lattice frame (m), tracks from its north")
    lines = [f"# aamverify: ownship {own}; {where}", " ".join(cols), " ".join(units)]
    by_time: dict[float, list[Sample]] = {}
    for r in rows:
        by_time.setdefault(r.time_s, []).append(r)
    times = [t for t in sorted(by_time) if any(r.aircraft == own for r in by_time[t])]
    group = [r for t in times for r in sorted(by_time[t], key=lambda r: r.aircraft != own)]
    if geo and group:
        trk_r = np.radians([r.track_deg for r in group])
        gs = np.array([r.ground_speed_mps for r in group])
        a, b, trk, spd = sphere_state(np.array([r.x_m for r in group]),
                                      np.array([r.y_m for r in group]), gs * np.sin(trk_r),
                                      gs * np.cos(trk_r), reference)
        pos = list(zip(a.tolist(), b.tolist(), trk.tolist(), spd.tolist(), strict=True))
    else:
        pos = [(r.x_m, r.y_m, r.track_deg, r.ground_speed_mps) for r in group]
    for r, (p, q, trk_d, gs_m) in zip(group, pos, strict=True):
        lines.append(f"{r.aircraft}, {p!r}, {q!r}, {alt_ft:.1f}, {trk_d!r}, {gs_m!r}, 0.0, "
                     f"{r.time_s!r}")
    return "\n".join(lines) + "\n"


def to_kml(rows: list[Sample], title: str = "aamverify trajectories",
           alt_ft: float = 1000.0) -> str:
    """KML 2.2 for Google Earth: per aircraft a Placemark with a ``gx:Track`` (``<when>`` times
    from :data:`EPOCH` and ``<gx:coord>`` lon lat alt) and one with a ``LineString``; altitudes
    ``relativeToGround`` (``alt_ft`` above the ground, as the ``.daa`` and ``.scn``)."""
    alt = alt_ft * FT_M
    tracks: dict[str, list[Sample]] = {}
    for r in rows:
        tracks.setdefault(r.aircraft, []).append(r)
    out = ['<?xml version="1.0" encoding="UTF-8"?>',
           f'<kml xmlns="{KML_NS}" xmlns:gx="{GX_NS}">', "<Document>",
           f"<name>{escape(title)}</name>"]
    for name, rs in tracks.items():
        out.append(f"<Placemark><name>{escape(name)}</name><gx:Track>"
                   "<altitudeMode>relativeToGround</altitudeMode>")
        out += [f"<when>{(EPOCH + timedelta(seconds=r.time_s)).isoformat().replace('+00:00', 'Z')}"
                "</when>" for r in rs]
        out += [f"<gx:coord>{r.lon_deg:.10f} {r.lat_deg:.10f} {alt:.2f}</gx:coord>" for r in rs]
        out.append("</gx:Track></Placemark>")
        coords = " ".join(f"{r.lon_deg:.10f},{r.lat_deg:.10f},{alt:.2f}" for r in rs)
        out.append(f"<Placemark><name>{escape(name)} path</name><LineString>"
                   f"<altitudeMode>relativeToGround</altitudeMode><coordinates>{coords}</coordinates>"
                   "</LineString></Placemark>")
    out += ["</Document>", "</kml>"]
    return "\n".join(out) + "\n"


def _iso(t: float) -> str:
    return (EPOCH + timedelta(seconds=t)).isoformat().replace("+00:00", "Z")


def _ring(xy: np.ndarray, reference: tuple[float, float]) -> list[list[float]]:
    """A closed, counter-clockwise (RFC 7946 §3.1.6) lon/lat ring of plane vertices."""
    lon, lat = projection(reference).transform(xy[:, 0], xy[:, 1], direction="INVERSE")
    pts = [[round(float(a), 8), round(float(b), 8)] for a, b in zip(lon, lat, strict=True)]
    area = sum(p[0] * q[1] - q[0] * p[1] for p, q in zip(pts, pts[1:] + pts[:1], strict=True))
    if area < 0:
        pts.reverse()
    return pts + [pts[0]]


def to_geojson(rows: list[Sample], lattice=None, held=None,
               reference: tuple[float, float] = REFERENCE_LAT_LON, title: str = "") -> str:
    """GeoJSON (RFC 7946): a FeatureCollection with, per aircraft, a ``LineString`` of its
    decision-instant positions (``[lon, lat]``, WGS 84) whose properties carry the times
    (``times_s`` from 0, ``start``/``end`` as ISO times from :data:`EPOCH`), tracks, ground
    speeds and alert levels; every cell of ``lattice`` as a ``Polygon`` (``kind: "cell"``);
    and ``held`` — ``(aircraft, cell, from_s, until_s)`` rows — as ``kind: "held"`` polygons."""
    tracks: dict[str, list[Sample]] = {}
    for r in rows:
        tracks.setdefault(r.aircraft, []).append(r)
    features: list[dict] = []
    for name, rs in tracks.items():
        geom: dict = ({"type": "LineString",
                       "coordinates": [[round(r.lon_deg, 10), round(r.lat_deg, 10)] for r in rs]}
                      if len(rs) > 1 else
                      {"type": "Point", "coordinates": [round(rs[0].lon_deg, 10),
                                                        round(rs[0].lat_deg, 10)]})
        features.append({"type": "Feature", "geometry": geom, "properties": {
            "kind": "track", "aircraft": name, "start": _iso(rs[0].time_s),
            "end": _iso(rs[-1].time_s), "times_s": [r.time_s for r in rs],
            "track_deg": [round(r.track_deg, 6) for r in rs],
            "ground_speed_mps": [round(r.ground_speed_mps, 6) for r in rs],
            "alert": [r.alert for r in rs]}})
    if lattice is not None:
        for c in range(lattice.n_cells):
            features.append({"type": "Feature", "properties": {"kind": "cell", "cell": c},
                             "geometry": {"type": "Polygon",
                                          "coordinates": [_ring(lattice.polygon(c), reference)]}})
        for name, cell, t0, t1 in held or ():
            features.append({"type": "Feature", "properties": {
                "kind": "held", "aircraft": name, "cell": int(cell), "from_s": float(t0),
                "until_s": float(t1)}, "geometry": {
                "type": "Polygon", "coordinates": [_ring(lattice.polygon(cell), reference)]}})
    doc = {"type": "FeatureCollection", "name": title or "aamverify trajectories",
           "features": features}
    return json.dumps(doc, indent=1) + "\n"


def _hms(t: float) -> str:
    cs = int(round(t * 100))
    return f"{cs // 360000:02d}:{cs // 6000 % 60:02d}:{cs // 100 % 60:02d}.{cs % 100:02d}"


def cas_knots(tas_mps: float, alt_ft: float) -> float:
    """Calibrated airspeed (kt) of a true airspeed at an altitude of the ISA troposphere, in
    the incompressible approximation (error < 0.1 % below 100 m/s): CAS = TAS·√(ρ/ρ₀) with
    ρ/ρ₀ = (1 − 6.8756e-6·h[ft])^4.2559."""
    sigma = (1.0 - 6.8756e-6 * alt_ft) ** 4.2559
    return tas_mps * math.sqrt(sigma) / KNOT_MPS


def to_scn(traj: Trajectory, rows: list[Sample], names: Sequence[str] | None = None,
           alt_ft: float = 1000.0, reference: tuple[float, float] = REFERENCE_LAT_LON,
           title: str = "", actype: str = SCN_TYPE) -> str:
    """A BlueSky scenario: ``HH:MM:SS.hh>CMD`` lines. At its departure each aircraft is created
    (``CRE id type lat lon hdg alt spd``: true heading, ft, calibrated kt at ``alt_ft``), at
    every decision instant after that it is given the heading it flies to by the next one
    (``HDG``, when it changes), and it is deleted at its arrival (``DEL``); a constant wind is a
    ``WIND`` over the whole airspace. BlueSky turns at its own bank angle, so its flight follows
    ours to within the turn's lag."""
    dt = traj.params.decision_period_s
    head: dict[str, Sample] = {}
    for r in rows:
        head.setdefault(r.aircraft, r)
    names = list(names) if names is not None else [f"V{i}" for i in range(traj.n_aircraft)]
    head_title = title or "aamverify trajectories"
    if "(aamverify)" not in head_title:
        head_title += " (aamverify)"
    lines = [f"# {head_title}",
             f"# {len(head)} aircraft, decision period {dt:g} s, {alt_ft:g} ft"]
    wx, wy = traj.wind
    if wx or wy:
        w_from = math.degrees(math.atan2(-wx, -wy)) % 360.0
        lat0, lon0 = reference
        lines.append(f"{_hms(0.0)}>WIND {lat0:.6f} {lon0:.6f} {alt_ft:.0f} {w_from:.4f} "
                     f"{math.hypot(wx, wy) / KNOT_MPS:.4f}")
    events: list[tuple[float, int, str]] = []
    start, end = traj.start_step, traj.end_step
    for i, name in enumerate(names):
        if name not in head:  # never present
            continue
        r0 = head[name]
        k0, k1 = int(start[i]), int(end[i])
        hdg = math.degrees(float(traj.state[k0, i, 2])) % 360.0
        spd = cas_knots(float(np.asarray(traj.speed)[i]), alt_ft)
        events.append((k0 * dt, 0, f"CRE {name} {actype} {r0.lat_deg:.8f} {r0.lon_deg:.8f} "
                                   f"{hdg:.4f} {alt_ft:.0f} {spd:.4f}"))
        last = hdg
        for k in range(k0, min(k1, traj.turn.shape[0])):
            nxt = math.degrees(float(traj.state[k + 1, i, 2])) % 360.0
            if abs((nxt - last + 180.0) % 360.0 - 180.0) > 1e-3:
                events.append((k * dt, 1, f"HDG {name} {nxt:.4f}"))
                last = nxt
        if traj.arrived[i]:
            events.append((k1 * dt, 2, f"DEL {name}"))
    for t, _, cmd in sorted(events, key=lambda e: (e[0], e[1])):
        lines.append(f"{_hms(t)}>{cmd}")
    return "\n".join(lines) + "\n"


def write(traj: Trajectory, fmt: str, path: str, names: Sequence[str] | None = None,
          reference: tuple[float, float] = REFERENCE_LAT_LON, title: str = "",
          lattice=None, held=None, ownship: str | None = None,
          daa_frame: str = "euclidean") -> None:
    """Write a trajectory as ``fmt`` (one of :data:`TEXT_FORMATS`), whole or not at all;
    ``lattice`` and ``held`` are the GeoJSON's cell polygons; ``ownship`` (default the first
    aircraft) and ``daa_frame`` (:data:`DAA_FRAMES`) the ``.daa``'s."""
    if fmt == "daa":
        text = to_daa(daa_samples(traj, names, reference), ownship, frame=daa_frame,
                      reference=reference)
    else:
        rows = samples(traj, names, reference)
        if fmt == "csv":
            text = to_csv(rows)
        elif fmt == "kml":
            text = to_kml(rows, title or "aamverify trajectories")
        elif fmt == "geojson":
            text = to_geojson(rows, lattice, held, reference, title)
        elif fmt == "scn":
            text = to_scn(traj, rows, names, reference=reference, title=title)
        else:
            raise ValueError(f"format {fmt!r}: allowed {', '.join(TEXT_FORMATS)}")
    tmp = f"{path}.partial"
    with open(tmp, "w", encoding="utf-8", newline="") as fh:
        fh.write(text)
    os.replace(tmp, path)


def degrees_ok(lat: float, lon: float) -> bool:
    """A latitude/longitude pair a reference point may take."""
    return -89.0 <= lat <= 89.0 and -180.0 <= lon <= 180.0 and math.isfinite(lat + lon)
