"""DAIDALUS traffic files (``.daa``): read, and split into the calls DAIDALUS makes.

A ``.daa`` file is a header row of column names, an optional units row in brackets, then one
row per aircraft per time, comma- and/or blank-separated (``#`` starts a comment). Positions
are Euclidean (``sx sy sz``) or geodetic (``lat lon alt``), velocities ``trk gs vs`` or
``vx vy vz``, in any units the units row names (DAIDALUS's defaults without one). At each time
the first aircraft listed is the ownship (or the one ``--ownship`` names), the others traffic,
as DaidalusFileWalker reads it.

Geodetic states are placed as DAIDALUS places them: on its spherical Earth (radius
6,366,707.0195 m), in the East-North-Up plane tangent at the ownship (ENUProjection); a
velocity is projected by flying it 10 s along the great circle, as ENUProjection does.

Columns DAIDALUS reads but whose answer here does not depend on them are ignored: sensor
uncertainty (``*_std``, only used by SUM detectors, which :mod:`aamverify.daa.conf` refuses),
heading and airspeed (alerting uses ground velocity). An ``alerter`` column naming an alerter
other than the first is one :class:`~aamverify.errors.InputError`: other alerters are not
modelled.
"""

from __future__ import annotations

import gzip
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from aamverify.daa.conf import units_factor
from aamverify.errors import InputError

__all__ = [
    "EARTH_RADIUS_M",
    "Frame",
    "TrafficFile",
    "enu_project",
    "euclidean_frame",
    "frames",
    "read_daa",
    "to_series",
]

EARTH_RADIUS_M = 6366707.0195
"""DAIDALUS's spherical Earth radius (GreatCircle.spherical_earth_radius)."""

_ALIASES = {
    "name": ("name", "aircraft", "id"),
    "lat": ("lat", "lat_deg", "latitude"), "lon": ("lon", "lon_deg", "long", "longitude"),
    "alt": ("alt", "alt_ft", "altitude"),
    "sx": ("sx", "x"), "sy": ("sy", "y"), "sz": ("sz", "z"),
    "trk": ("trk", "track"), "gs": ("gs", "groundspeed", "ground_speed"),
    "vs": ("vs", "verticalspeed", "vertical_speed", "hdot"),
    "vx": ("vx",), "vy": ("vy",), "vz": ("vz",),
    "time": ("time", "tm", "clock", "st"),
    "alerter": ("alerter",),
}
_DEFAULT_UNIT = {"lat": "deg", "lon": "deg", "alt": "ft", "sx": "nmi", "sy": "nmi", "sz": "ft",
                 "trk": "deg", "gs": "knot", "vs": "fpm", "vx": "knot", "vy": "knot",
                 "vz": "fpm", "time": "s"}
_ALLOWED_COLUMNS = ("NAME, then lat lon alt or sx sy sz, then trk gs vs or vx vy vz, and time "
                    "(extra columns are ignored)")


@dataclass(frozen=True)
class TrafficFile:
    """The rows of one ``.daa`` file in file order (SI: m, m/s, s; radians for lat/lon)."""
    path: str
    names: tuple[str, ...]
    time: np.ndarray
    """(n,) seconds."""
    pos: np.ndarray
    """(n, 3): ``x, y, z`` (m) or, when ``latlon``, ``lat, lon`` (rad) and ``alt`` (m)."""
    vel: np.ndarray
    """(n, 3): ``vx`` East, ``vy`` North, ``vz`` up (m/s)."""
    latlon: bool
    lines: tuple[int, ...]
    """Line number of each row, for messages."""


@dataclass(frozen=True)
class Frame:
    """One DAIDALUS call: the rows of the ownship and of its traffic at one time."""
    time: float
    own: int
    traffic: tuple[int, ...]


def _open_text(path: str) -> str:
    try:
        raw = Path(path).read_bytes()
    except OSError as e:
        raise InputError(f"{path}: cannot be read ({e.strerror}): allowed a readable DAIDALUS "
                         f"traffic file (.daa, plain or gzipped)") from None
    if raw[:2] == b"\x1f\x8b":
        try:
            raw = gzip.decompress(raw)
        except (OSError, EOFError):
            raise InputError(f"{path}: is a damaged gzip file: allowed a DAIDALUS traffic "
                             f"file (.daa, plain or gzipped)") from None
    try:
        return raw.decode("utf-8")
    except UnicodeDecodeError:
        raise InputError(f"{path}: is not text: allowed a DAIDALUS traffic file (.daa)") \
            from None


def read_daa(path: str, first_alerter: str = "1") -> TrafficFile:
    """Read a ``.daa`` traffic file; one InputError naming the file, line and what is allowed
    on anything malformed or not modelled. ``first_alerter`` is the name of the configuration's
    first alerter (an ``alerter`` column may give it by name or as 1)."""
    text = _open_text(path)
    rows: list[tuple[int, list[str]]] = []
    comments = "#" in text
    for n, raw in enumerate(text.splitlines(), start=1):
        line = raw.split("#", 1)[0] if comments else raw
        fields = line.replace(",", " ").split()
        if fields or line.strip():  # a line of commas only is a row without fields
            rows.append((n, fields))
    if not rows:
        raise InputError(f"{path}: is empty: allowed a header row ({_ALLOWED_COLUMNS})")
    header = [h.lower() for h in rows[0][1]]
    col: dict[str, int] = {}
    for key, aliases in _ALIASES.items():
        for i, h in enumerate(header):
            if h in aliases:
                col.setdefault(key, i)
    body = rows[1:]
    units = ["unspecified"] * len(header)
    if body and body[0][1] and body[0][1][0].startswith("["):
        fields = [u.strip("[]") for u in body[0][1]]
        if len(fields) != len(header):
            raise InputError(f"{path} line {body[0][0]}: {len(fields)} units for "
                             f"{len(header)} columns: allowed one [unit] per column")
        units = fields
        body = body[1:]
    geo = "lat" in col and "lon" in col and "alt" in col
    euc = "sx" in col and "sy" in col and "sz" in col
    trk = "trk" in col and "gs" in col and "vs" in col
    vxyz = "vx" in col and "vy" in col and "vz" in col
    if "name" not in col or "time" not in col or not (geo or euc) or not (trk or vxyz):
        raise InputError(f"{path} line {rows[0][0]}: header {' '.join(rows[0][1])!r} lacks "
                         f"columns: allowed {_ALLOWED_COLUMNS}")
    pos_keys = ("lat", "lon", "alt") if geo else ("sx", "sy", "sz")
    vel_keys = ("trk", "gs", "vs") if trk else ("vx", "vy", "vz")
    keys = (*pos_keys, *vel_keys, "time")
    factor = {}
    for key in keys:
        u = units[col[key]]
        u = _DEFAULT_UNIT[key] if u in ("unspecified", "", "none") else u
        factor[key] = units_factor(u, f"{path}: column {header[col[key]]}")
    if not body:
        raise InputError(f"{path}: has no aircraft rows: allowed one row per aircraft and time")
    n = len(body)
    idx = [col[k] for k in keys]
    width = len(header)
    counts = [len(fields) for _, fields in body]
    if any(c != width for c in counts):
        ln, fields = next(b for b in body if len(b[1]) != width)
        raise InputError(f"{path} line {ln}: {len(fields)} fields for {width} columns: "
                         f"allowed one value per column")
    try:
        vals = np.array([[fields[i] for i in idx] for _, fields in body], dtype=np.float64)
    except ValueError:
        for ln, fields in body:
            try:
                [float(fields[i]) for i in idx]
            except ValueError:
                raise InputError(f"{path} line {ln}: a value of {', '.join(keys)} is not a "
                                 f"number: allowed numbers") from None
        raise
    alerter_col = col.get("alerter")
    if alerter_col is not None:
        for ln, fields in body:
            if fields[alerter_col] not in ("1", first_alerter):
                raise InputError(f"{path} line {ln}: alerter {fields[alerter_col]!r}: only "
                                 f"the configuration's first alerter is modelled: allowed 1 "
                                 f"or {first_alerter}")
    name_col = col["name"]
    names = [fields[name_col] for _, fields in body]
    lines = [ln for ln, _ in body]
    if not np.all(np.isfinite(vals)):
        bad = int(np.argmax(~np.all(np.isfinite(vals), axis=1)))
        raise InputError(f"{path} line {lines[bad]}: a value is not finite: allowed finite "
                         f"numbers")
    for j, key in enumerate(keys):
        vals[:, j] *= factor[key]
    time = vals[:, 6].copy()
    back = np.nonzero(np.diff(time) < 0)[0]
    if back.size:
        i = int(back[0]) + 1
        raise InputError(f"{path} line {lines[i]}: time {time[i]:g} s comes after "
                         f"{time[i - 1]:g} s: allowed times that never decrease")
    if geo:
        pos = vals[:, 0:3].copy()
        if np.any(np.abs(pos[:, 0]) > math.pi / 2):
            raise InputError(f"{path}: a latitude is beyond ±90 deg: allowed -90 to 90")
    else:
        pos = vals[:, 0:3].copy()
    if trk:
        t, gs, vs = vals[:, 3], vals[:, 4], vals[:, 5]
        vel = np.column_stack([gs * np.sin(t), gs * np.cos(t), vs])
    else:
        vel = vals[:, 3:6].copy()
    return TrafficFile(path=path, names=tuple(names), time=time, pos=pos, vel=vel,
                       latlon=geo, lines=tuple(lines))


def frames(tf: TrafficFile, ownship: str | None = None) -> list[Frame]:
    """The DAIDALUS calls of a file: rows grouped by time in file order; the ownship is the
    first aircraft of each time, or ``ownship`` (times without it are skipped; a name absent
    from the whole file is one InputError). A second row of an aircraft at one time replaces
    the first (DAIDALUS overwrites a traffic state with the same id)."""
    if ownship is not None and ownship not in tf.names:
        some = ", ".join(sorted(set(tf.names))[:10])
        raise InputError(f"--ownship {ownship!r} is not in {tf.path}: allowed one of its "
                         f"aircraft: {some}")
    out: list[Frame] = []
    names = tf.names
    times = tf.time.tolist()
    n = len(names)
    start = 0
    while start < n:
        t = times[start]
        end = start + 1
        while end < n and times[end] == t:
            end += 1
        rows = range(start, end)
        own = next((r for r in rows if names[r] == ownship), None) if ownship else start
        if own is not None:
            own_name = names[own]
            order: dict[str, int] = {}
            for r in rows:
                name = names[r]
                if name != own_name:
                    order[name] = r
            out.append(Frame(t, own, tuple(order.values())))
        start = end
    return out


def _xyz(lat: np.ndarray, lon: np.ndarray) -> np.ndarray:
    theta = math.pi / 2 - lat
    phi = math.pi - lon
    r = EARTH_RADIUS_M
    return np.stack([r * np.sin(theta) * np.cos(phi), r * np.sin(theta) * np.sin(phi),
                     r * np.cos(theta)], axis=-1)


def _plane(ref: np.ndarray, p: np.ndarray) -> np.ndarray:
    """ENUProjection.sphere_to_plane: the tangent-plane (east, north) of points ``p`` (n, 3)
    about reference points ``ref`` (3,) or (n, 3) on the sphere."""
    ref = np.broadcast_to(ref, p.shape)
    near_axis = (np.abs(ref[:, 0]) <= 1e-10) & (np.abs(ref[:, 1]) <= 1e-10)
    orth = np.stack([ref[:, 1], -ref[:, 0], np.zeros(len(ref))], axis=-1)
    orth[near_axis] = (1.0, 0.0, 0.0)
    ymult = orth / np.linalg.norm(orth, axis=-1, keepdims=True)
    zc = np.cross(ref, orth)
    zmult = zc / np.linalg.norm(zc, axis=-1, keepdims=True)
    return np.stack([np.einsum("ij,ij->i", p, ymult), -np.einsum("ij,ij->i", p, zmult)],
                    axis=-1)


def _linear_initial(lat: np.ndarray, lon: np.ndarray, vel: np.ndarray,
                    t: float) -> tuple[np.ndarray, np.ndarray]:
    """GreatCircle.linear_initial: fly each velocity ``t`` seconds along its great circle."""
    gs = np.hypot(vel[:, 0], vel[:, 1])
    trk = np.arctan2(vel[:, 0], vel[:, 1])
    d = gs * t / EARTH_RADIUS_M
    lat2 = np.arcsin(np.sin(lat) * np.cos(d) + np.cos(lat) * np.sin(d) * np.cos(trk))
    dlon = np.arctan2(np.sin(trk) * np.sin(d) * np.cos(lat), np.cos(d) - np.sin(lat) *
                      np.sin(lat2))
    return lat2, lon + dlon


def enu_project(ref_lat: np.ndarray | float, ref_lon: np.ndarray | float, lla: np.ndarray,
                vel: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Euclidean states (m, m/s) of geodetic rows ``lla`` (rad, rad, m) with velocities ``vel``
    in DAIDALUS's ENU plane tangent at ``(ref_lat, ref_lon)`` (its ownship; one reference, or
    one per row)."""
    ref = _xyz(np.asarray(ref_lat, dtype=np.float64), np.asarray(ref_lon, dtype=np.float64))
    xy = _plane(ref, _xyz(lla[:, 0], lla[:, 1]))
    step = 10.0
    lat2, lon2 = _linear_initial(lla[:, 0], lla[:, 1], vel, step)
    xy2 = _plane(ref, _xyz(lat2, lon2))
    pos = np.column_stack([xy, lla[:, 2]])
    v = np.column_stack([(xy2 - xy) / step, vel[:, 2]])
    return pos, v


def euclidean_frame(tf: TrafficFile, f: Frame) -> tuple[np.ndarray, np.ndarray]:
    """Positions and velocities (m, m/s) of a frame's ownship (row 0) and traffic (rows 1..),
    as DAIDALUS places them (geodetic rows projected about the ownship)."""
    idx = np.asarray((f.own, *f.traffic), dtype=np.int64)
    if tf.latlon:
        return enu_project(float(tf.pos[f.own, 0]), float(tf.pos[f.own, 1]), tf.pos[idx],
                           tf.vel[idx])
    return tf.pos[idx], tf.vel[idx]


def to_series(tf: TrafficFile, ownship: str | None = None):
    """The file as one stateful series of :mod:`aamverify.daa.conformance` (one step per time;
    ``daa bands --daa``). The bands of this DAA are horizontal: traffic at another altitude
    or with a vertical speed is one InputError (``daa alerting`` takes it)."""
    # only ``daa bands --daa`` plays a file as a series: ``daa alerting`` starts without the
    # conformance module and the bands it imports
    from aamverify.daa.conformance import Series, Step

    steps = []
    for f in frames(tf, ownship):
        pos, vel = euclidean_frame(tf, f)
        line = tf.lines[f.own]
        if np.any(pos[:, 2] != pos[0, 2]) or np.any(vel[:, 2] != 0.0):
            raise InputError(f"{tf.path} line {line}: traffic at another altitude or with a "
                             f"vertical speed at time {f.time:g} s: the bands are horizontal: "
                             f"allowed level traffic at the ownship's altitude (daa alerting "
                             f"takes any)")
        if math.hypot(vel[0, 0], vel[0, 1]) <= 0.0:
            raise InputError(f"{tf.path} line {line}: ownship ground speed is 0: allowed > 0 "
                             f"(its track must be defined)")
        rows = [tuple(float(x) for x in (p[0], p[1], v[0], v[1])) for p, v in zip(pos, vel,
                                                                                   strict=True)]
        ids = tuple(tf.names[r] for r in f.traffic)

        def state(name: str, r: tuple[float, ...]) -> dict:
            return {"id": name, "x_m": r[0], "y_m": r[1], "vx_mps": r[2], "vy_mps": r[3]}

        raw = {"time_s": f.time, "ownship": state(tf.names[f.own], rows[0]),
               "traffic": [state(n, r) for n, r in zip(ids, rows[1:], strict=True)]}
        own = rows[0]
        steps.append(Step(f.time, tf.names[f.own], (own[0], own[1], own[2], own[3]),
                          tuple((r[0], r[1], r[2], r[3]) for r in rows[1:]), ids, None, raw))
    if not steps:
        raise InputError(f"{tf.path}: no time has an ownship: allowed a file with aircraft rows")
    name = Path(tf.path).name
    return Series(line=1, name=name, config=None, steps=tuple(steps),
                  raw={"series": name, "source": tf.path})
