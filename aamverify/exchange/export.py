"""``aamverify export``: fly a source (:mod:`aamverify.exchange.sources`) and write it in one of
:data:`EXPORT_FORMATS` — ``json`` (the replay file, :mod:`aamverify.exchange.replay`), the text
formats of :mod:`aamverify.exchange.formats` (``csv``, ``kml``, ``daa``, ``geojson``, ``scn``),
``png`` (the paper's Fig. 5 picture) or ``gif`` (the same flight animated,
:mod:`aamverify.exchange.figures`). ``daa`` (DAIDALUS's traffic file) is for DAA flights only.
"""

from __future__ import annotations

import json
import os
from pathlib import Path

from aamverify.errors import InputError
from aamverify.exchange.formats import TEXT_FORMATS, write
from aamverify.exchange.replay import replay_record
from aamverify.exchange.sources import Source, fly_source, title_of
from aamverify.flight.kinds import Flight
from aamverify.model import Model

__all__ = ["EXPORT_FORMATS", "export_source", "formats_of"]

EXPORT_FORMATS = ("json", "csv", "kml", "daa", "geojson", "scn", "png", "gif")


def formats_of(source: Source) -> tuple[str, ...]:
    """The formats a source can give."""
    return EXPORT_FORMATS if source.is_daa else tuple(f for f in EXPORT_FORMATS if f != "daa")


def export_source(model: Model, source: Source, fmt: str, path: str,
                  reference: tuple[float, float] | None = None) -> Flight:
    """Fly a source and write it as ``fmt`` (geodesy about ``reference``, default the model
    file's ``[airspace]`` anchor); InputError for a format it cannot give."""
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
    return flight


def _cell_paths(flight: Flight) -> tuple[tuple[int, ...], ...] | None:
    s = flight.schedules
    return None if s is None else tuple(tuple(x.cells) for x in s)
