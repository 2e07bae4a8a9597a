"""``aamverify export``: one simulated scenario's trajectories (a scenario of a set, or a fuzz
counterexample file replayed) as CSV, KML or a DAIDALUS ``.daa`` file."""

from __future__ import annotations

import argparse

from aamverify.cli.common import EPILOG, EXIT_OK, add_common, check_writable, load_model_arg
from aamverify.cli.common import scenario_id as scenario_arg
from aamverify.errors import InputError


def _lat_lon(text: str) -> tuple[float, float]:
    from aamverify.export import degrees_ok

    try:
        lat, lon = (float(v) for v in text.split(","))
    except ValueError:
        lat = lon = float("nan")
    if not degrees_ok(lat, lon):
        raise argparse.ArgumentTypeError(f"--reference {text!r}: allowed LAT,LON in degrees "
                                         "(|LAT| <= 89, |LON| <= 180)")
    return lat, lon


def register(groups: dict) -> None:
    """Add ``export``."""
    from aamverify.export import FORMATS, REFERENCE_LAT_LON

    p = groups["root"].add_parser("export", epilog=EPILOG,
                                  help="a scenario's trajectories as csv, kml or daa")
    src = p.add_mutually_exclusive_group(required=True)
    src.add_argument("--scenario", type=scenario_arg, metavar="ID",
                     help="a scenario of --set, unperturbed")
    src.add_argument("--case", metavar="FILE.json",
                     help="a counterexample file written by aamverify fuzz (replayed)")
    p.add_argument("--format", required=True, metavar="F",
                   help=f"one of {', '.join(FORMATS)}")
    p.add_argument("--reference", type=_lat_lon, default=REFERENCE_LAT_LON, metavar="LAT,LON",
                   help="geodetic anchor of the lattice centre (default %(default)s)")
    p.add_argument("--out", required=True, metavar="FILE")
    add_common(p, "daa_u1.00nmi")
    p.set_defaults(func=cmd_export)


def cmd_export(args: argparse.Namespace) -> int:
    from aamverify.export import FORMATS, export_scenario
    from aamverify.fuzz import export_case

    if args.format not in FORMATS:
        raise InputError(f"--format {args.format!r}: allowed {', '.join(FORMATS)}")
    check_writable(args.out)
    if args.case is not None:
        what = export_case(load_model_arg(args), args.case, args.format, args.out,
                           args.reference)
    else:
        export_scenario(load_model_arg(args), args.set, args.scenario, args.format, args.out,
                        args.reference)
        what = f"{args.set} scenario {args.scenario}"
    print(f"{what}: {args.format} written to {args.out}")
    return EXIT_OK
