"""``aamverify export``: one flight's trajectories — a scenario of a set, a fuzz counterexample,
a strategic plan, a collaborative trace, or a replay file, flown again — as a replay file
(``json``), CSV, KML, DAIDALUS ``.daa``, GeoJSON, a BlueSky ``.scn`` or a PNG picture."""

from __future__ import annotations

import argparse
import os

from aamverify.cli.common import EPILOG, EXIT_OK, add_common, check_writable, load_model_arg
from aamverify.cli.common import scenario_id as scenario_arg
from aamverify.errors import InputError


def _lat_lon(text: str) -> tuple[float, float]:
    from aamverify.exchange.formats import degrees_ok

    try:
        lat, lon = (float(v) for v in text.split(","))
    except ValueError:
        lat = lon = float("nan")
    if not degrees_ok(lat, lon):
        raise argparse.ArgumentTypeError(f"--reference {text!r}: allowed LAT,LON in degrees "
                                         "(|LAT| <= 89, |LON| <= 180)")
    return lat, lon


FORMATS_HELP = "json, csv, kml, daa, geojson, scn, png, gif"
"""``aamverify.exchange.export.EXPORT_FORMATS`` for ``aamverify --help``, written out: that
module flies flights and is too slow to import for every command (tests/test_cli.py checks
they agree)."""


def register(groups: dict) -> None:
    """Add ``export`` (its arguments when it is the command: their help imports the sources
    it flies)."""
    p = groups["root"].add_parser("export", epilog=EPILOG,
                                  help=f"a flight's trajectories as {FORMATS_HELP}")
    p.fill_when_used(lambda: _add_arguments(p))


def _add_arguments(p: argparse.ArgumentParser) -> None:
    from aamverify.exchange.export import EXPORT_FORMATS
    from aamverify.exchange.sources import ALLOWED_FILES

    src = p.add_mutually_exclusive_group(required=True)
    src.add_argument("source", nargs="?", metavar="SOURCE",
                     help=f"a file: {ALLOWED_FILES}")
    src.add_argument("--scenario", type=scenario_arg, metavar="ID",
                     help="a scenario of --set, unperturbed (any set: the cell methods are "
                          "flown cell to cell)")
    src.add_argument("--case", metavar="FILE.json",
                     help="a counterexample file written by aamverify fuzz (as SOURCE)")
    p.add_argument("--format", required=True, metavar="F",
                   help=f"one of {', '.join(EXPORT_FORMATS)}")
    p.add_argument("--reference", type=_lat_lon, default=None, metavar="LAT,LON",
                   help="geodetic anchor of the lattice centre, overriding the model file's "
                        "[airspace] anchor_lat_deg, anchor_lon_deg (paper.toml: 47.6,-122.3)")
    p.add_argument("--out", required=True, metavar="FILE",
                   help="the file; for --format daa, {ownship} in it writes one file per "
                        "aircraft (e.g. --out 'dir/s7-{ownship}.daa')")
    p.add_argument("--ownship", metavar="ID",
                   help="--format daa: the ownship of the file (default the first aircraft, "
                        "V0 unless delayed; DAIDALUS analyses one ownship per file)")
    p.add_argument("--daa-frame", choices=("euclidean", "geodetic"), default="euclidean",
                   help="--format daa: sx sy sz in the lattice frame (default: the loop's "
                        "own numbers, exact) or lat lon alt on DAIDALUS's sphere with true "
                        "tracks (DAIDALUS re-projects about each ownship: cm, not bits)")
    add_common(p, "daa_u1.00nmi")
    p.set_defaults(func=cmd_export)


def cmd_export(args: argparse.Namespace) -> int:
    from aamverify.exchange.export import EXPORT_FORMATS, export_source
    from aamverify.exchange.replay import is_replay_file, replay
    from aamverify.exchange.sources import load_source, scenario_source, title_of

    if args.format not in EXPORT_FORMATS:
        raise InputError(f"--format {args.format!r}: allowed {', '.join(EXPORT_FORMATS)}")
    if args.format != "daa" and (args.ownship is not None or args.daa_frame != "euclidean"):
        raise InputError("--ownship, --daa-frame: allowed only with --format daa")
    check_writable(args.out.replace("{ownship}", "V0"))
    path = args.case if args.case is not None else args.source
    if args.scenario is None and path is not None and is_replay_file(path):
        # a replay file is flown with the model it was written with, checked bit for bit
        model = replay(path, args.model)[1].setup.model
    else:
        model = load_model_arg(args)
    if args.scenario is not None:
        source = scenario_source(model, args.set, args.scenario)
    else:
        source = load_source(path)
    flight, paths = export_source(model, source, args.format, args.out, args.reference,
                                  args.ownship, args.daa_frame)
    m = flight.metrics
    where = ", ".join(f if own is None else f"{f} (ownship {own})" for f, own in paths.items())
    print(f"{title_of(source, flight)}: HMD {m.hmd_m:.3f} m; {args.format} written to {where}")
    if args.format == "scn":
        # BlueSky reads a relative IC path from its own scenario folder, not the current one
        print(f"load in BlueSky with: IC {os.path.abspath(args.out)}")
    return EXIT_OK
