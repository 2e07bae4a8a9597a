"""``aamverify export``: fly a source (:mod:`aamverify.exchange.sources`) and write it in one of
:data:`EXPORT_FORMATS` — ``json`` (the replay file, :mod:`aamverify.exchange.replay`), the text
formats of :mod:`aamverify.exchange.formats` (``csv``, ``kml``, ``daa``, ``geojson``, ``scn``),
``png`` (the paper's Fig. 5 picture) or ``gif`` (the same flight animated,
:mod:`aamverify.exchange.figures`). ``daa`` (DAIDALUS's traffic file) is for DAA flights only:
one ownship per file (``ownship``, default the first aircraft), or one file per aircraft when
the path holds :data:`OWNSHIP_FIELD`.
"""

from __future__ import annotations

import json
import os
from pathlib import Path

from aamverify.errors import InputError
from aamverify.exchange.formats import TEXT_FORMATS, daa_samples, write
from aamverify.exchange.replay import replay_record
from aamverify.exchange.sources import Source, fly_source, title_of
from aamverify.flight.kinds import Flight
from aamverify.model import Model

__all__ = ["EXPORT_FORMATS", "OWNSHIP_FIELD", "daa_paths", "export_source", "formats_of"]

EXPORT_FORMATS = ("json", "csv", "kml", "daa", "geojson", "scn", "png", "gif")
OWNSHIP_FIELD = "{ownship}"
"""In a ``.daa`` path: one file per aircraft, the field replaced by its name."""


def daa_paths(path: str, names: list[str], present: list[str],
              ownship: str | None) -> dict[str, str]:
    """Ownship -> file of a ``.daa`` export: ``ownship`` (or the first aircraft of
    ``present``, the aircraft in order of appearance: the default of
    :func:`aamverify.exchange.formats.to_daa`) into ``path``, or every present aircraft when
    ``path`` holds :data:`OWNSHIP_FIELD`."""
    if ownship is not None and ownship not in names:
        raise InputError(f"--ownship {ownship!r}: not an aircraft of this flight: allowed "
                         f"{', '.join(names)}")
    if OWNSHIP_FIELD in path:
        if ownship is not None:
            raise InputError(f"--ownship {ownship} with {OWNSHIP_FIELD} in --out: allowed one "
                             f"of the two (one file, or one per aircraft)")
        return {n: path.replace(OWNSHIP_FIELD, n) for n in names if n in present}
    first = present[0] if present else (names[0] if names else "V0")
    return {ownship or first: path}


def formats_of(source: Source) -> tuple[str, ...]:
    """The formats a source can give."""
    return EXPORT_FORMATS if source.is_daa else tuple(f for f in EXPORT_FORMATS if f != "daa")


def export_source(model: Model, source: Source, fmt: str, path: str,
                  reference: tuple[float, float] | None = None, ownship: str | None = None,
                  daa_frame: str = "euclidean") -> tuple[Flight, dict[str, str | None]]:
    """Fly a source and write it as ``fmt`` (geodesy about ``reference``, default the model
    file's ``[airspace]`` anchor; a ``.daa``'s ownship and frame: :func:`daa_paths`,
    :func:`aamverify.exchange.formats.to_daa`); the flight and the files written (each with
    its ``.daa`` ownship, else None). InputError
    for a format it cannot give."""
    allowed = formats_of(source)
    if fmt not in allowed:
        why = (" (DAIDALUS's traffic file replays a DAA encounter; a cell-method flight has "
               "no DAA)" if fmt == "daa" and fmt in EXPORT_FORMATS else "")
        raise InputError(f"--format {fmt!r}: a {source.kind} source gives {', '.join(allowed)}"
                         f"{why}")
    flight = fly_source(model, source)
    title = title_of(source, flight)
    lattice = flight.setup.family.lattice
    ref = reference or flight.setup.model.airspace.anchor  # the model file's geodetic anchor
    if fmt == "json":
        text = json.dumps(replay_record(source, flight), indent=1) + "\n"
        tmp = f"{path}.partial"
        Path(tmp).write_text(text, encoding="utf-8")
        os.replace(tmp, path)
    elif fmt == "daa":
        present = list(dict.fromkeys(r.aircraft for r in
                                     daa_samples(flight.trajectory, flight.names, ref)))
        paths = daa_paths(path, list(flight.names), present, ownship)
        for own, out in paths.items():
            write(flight.trajectory, fmt, out, flight.names, ref, title, ownship=own,
                  daa_frame=daa_frame)
        return flight, {out: own for own, out in paths.items()}
    elif fmt in TEXT_FORMATS:
        write(flight.trajectory, fmt, path, flight.names, ref, title, lattice=lattice,
              held=flight.held())
    elif fmt == "gif":
        # matplotlib is imported only for the pictures: half a second no text export needs
        from aamverify.exchange.figures import animate_trajectories

        tmp = f"{path}.partial.gif"
        animate_trajectories(lattice, flight.trajectory, tmp, flight.names, title,
                             _cell_paths(flight))
        os.replace(tmp, path)
    else:  # png
        from aamverify.exchange.figures import plot_trajectories  # as above: matplotlib

        plot_trajectories(lattice, flight.scenario, flight.trajectory, flight.metrics, path,
                          title=title, cell_paths=_cell_paths(flight))
    return flight, {path: None}


def _cell_paths(flight: Flight) -> tuple[tuple[int, ...], ...] | None:
    s = flight.schedules
    return None if s is None else tuple(tuple(x.cells) for x in s)
