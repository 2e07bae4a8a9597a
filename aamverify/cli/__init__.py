"""The ``aamverify`` command line: it parses arguments and prints; the library decides.

Each concept's commands live in their own module here and ``register`` themselves into the
command groups below. Exit codes: 0 success (PROVED), 1 COUNTEREXAMPLE, 2 bad input or usage,
3 UNKNOWN.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence

from aamverify.cli import (
    campaign,
    collaborative,
    daa,
    scenarios,
    simulate_cells,
    simulate_daa,
    strategic,
)
from aamverify.cli.common import DESCRIPTION, EPILOG, EXIT_INPUT, Parser, version_text
from aamverify.errors import InputError

GROUPS = {
    "plan": "plan one scenario",
    "prove": "prove properties over a whole scenario set",
    "check": "re-check exported results without trusting the prover",
    "simulate": "simulate one scenario and print its trace or trajectories",
    "campaign": "batch runs over a whole scenario set",
    "daa": "DAIDALUS-compatible DAA computations on encounter files",
}
MODULES = (scenarios, strategic, collaborative, daa, simulate_daa, simulate_cells, campaign)


def build_parser() -> argparse.ArgumentParser:
    """The whole command tree."""
    parser = Parser(prog="aamverify", description=DESCRIPTION, epilog=EPILOG,
                    formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--version", action="version", version=version_text())
    root = parser.add_subparsers(dest="command", required=True, parser_class=Parser)
    groups = {"root": root}
    for name, text in GROUPS.items():
        group = root.add_parser(name, help=text)
        groups[name] = group.add_subparsers(dest="method", required=True, parser_class=Parser)
    for module in MODULES:
        module.register(groups)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the console script; returns the exit code."""
    try:
        args = build_parser().parse_args(argv)
        return args.func(args)
    except InputError as err:
        print(f"aamverify: error: {err}", file=sys.stderr)
        return EXIT_INPUT
    except KeyboardInterrupt:
        print("aamverify: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
