"""The ``aamverify`` command line: it parses arguments and prints; the library decides.

Each concept's commands live in their own module here and ``register`` themselves into the
command groups below. A command imports the library it uses inside its function, not at the
module's top: every command (and ``--help``) then starts without loading numba, OR-Tools, Z3,
Hypothesis or matplotlib it does not need (``tests/test_layers.py`` allows this here only).
Exit codes: 0 success (PROVED), 1 COUNTEREXAMPLE, 2 bad input or usage, 3 UNKNOWN, 70 internal
error (a bug in aamverify: one line, the traceback only with ``--debug``).
"""

from __future__ import annotations

import argparse
import os
import sys
import threading
import traceback
from collections.abc import Sequence
from typing import NoReturn

from aamverify.cli import (
    campaign,
    collaborative,
    coordination,
    daa,
    export,
    fuzz,
    replay,
    scenarios,
    separation,
    simulate_cells,
    simulate_daa,
    strategic,
    study,
    warmup,
)
from aamverify.cli.common import (
    DESCRIPTION,
    EPILOG,
    EXIT_INPUT,
    EXIT_INTERNAL,
    Parser,
    version_text,
)
from aamverify.errors import InputError

GROUPS = {
    "plan": "plan one scenario",
    "prove": "prove properties over a whole scenario set",
    "check": "re-check exported results without trusting the prover",
    "simulate": "simulate one scenario and print its trace or trajectories",
    "campaign": "batch runs over a whole scenario set",
    "daa": "DAIDALUS-compatible DAA computations on encounter files",
}
MODULES = (scenarios, strategic, collaborative, coordination, daa, simulate_daa, simulate_cells,
           campaign, fuzz, export, study, separation, warmup)


def build_parser() -> argparse.ArgumentParser:
    """The whole command tree."""
    parser = Parser(prog="aamverify", description=DESCRIPTION, epilog=EPILOG,
                    formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--version", action="version", version=version_text())
    parser.add_argument("--debug", action="store_true",
                        help="on an internal error, print the traceback (allowed anywhere on the "
                             "command line)")
    root = parser.add_subparsers(dest="command", required=True, parser_class=Parser)
    groups = {"root": root}
    for name, text in GROUPS.items():
        group = root.add_parser(name, help=text)
        replayable = name == "simulate"
        if replayable:  # ``simulate --replay FILE``: a replay file of ``export --format json``
            replay.add_group_flags(group)
        groups[name] = group.add_subparsers(dest="method", required=not replayable,
                                            parser_class=Parser)
    for module in MODULES:
        module.register(groups)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the console script; returns the exit code.

    Bad input is exit 2 with one line; anything else that escapes a command is a bug in
    aamverify: exit 70 (``EXIT_INTERNAL``) with one line, never a verdict's code, and the
    traceback only with ``--debug``."""
    args_in = list(sys.argv[1:] if argv is None else argv)
    debug = "--debug" in args_in
    args_in = [a for a in args_in if a != "--debug"]
    _show_library_notes()
    try:
        args = build_parser().parse_args(args_in)
        replay.check_group_flags(args)
        return args.func(args)
    except InputError as err:
        print(f"aamverify: error: {err}", file=sys.stderr)
        return EXIT_INPUT
    except KeyboardInterrupt:
        print("aamverify: interrupted", file=sys.stderr)
        return 130
    except SystemError as err:
        # a SIGINT/SIGTERM handler that raised while a numba kernel was being entered or left
        # surfaces as a chain of SystemErrors caused by the KeyboardInterrupt: an interrupt
        cause: BaseException | None = err
        while isinstance(cause, SystemError):
            cause = cause.__cause__
        if isinstance(cause, KeyboardInterrupt):
            print("aamverify: interrupted", file=sys.stderr)
            return 130
        return _internal_error(err, debug)
    except BrokenPipeError:  # the reader went away (``aamverify ... | head``)
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 141
    except Exception as err:  # noqa: BLE001 - the one place that turns a bug into exit 70
        return _internal_error(err, debug)


def _show_library_notes() -> None:
    """The library's INFO notes (the first kernel compilation) as one line each on stderr, on
    a terminal only, like the progress bars."""
    if not sys.stderr.isatty():
        return
    import logging

    logger = logging.getLogger("aamverify")
    if logger.handlers:
        return
    handler = logging.StreamHandler(sys.stderr)
    handler.setFormatter(logging.Formatter("aamverify: %(message)s"))
    logger.addHandler(handler)
    logger.setLevel(logging.INFO)
    logger.propagate = False


def _internal_error(err: BaseException, debug: bool) -> int:
    if debug:
        traceback.print_exception(err)
    text = " ".join(str(err).split())[:300]
    print(f"aamverify: internal error (a bug, not a verdict): {type(err).__name__}: {text} "
          "(rerun with --debug for the traceback)", file=sys.stderr)
    return EXIT_INTERNAL


def run() -> NoReturn:
    """The console script: :func:`main`, then a fast exit once the output is flushed.

    Tearing down an interpreter that holds numba's compiled kernels takes about 0.2 s, a
    fifth of a ``daa alerting`` call; with nothing left to finish (no other thread, no child
    process, the streams flushed; files are closed by the commands) the process ends at once,
    as mypy's does. Anything still running gets the ordinary exit."""
    code = main()
    try:
        sys.stdout.flush()
        sys.stderr.flush()
    except (BrokenPipeError, ValueError):
        sys.exit(code)
    children = sys.modules.get("multiprocessing")  # none were started if it was never imported
    if threading.active_count() > 1 or (children is not None and children.active_children()):
        sys.exit(code)
    os._exit(code)


if __name__ == "__main__":
    run()
