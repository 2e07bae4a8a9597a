"""What every command module of the CLI shares: the parser class, argument types, exit codes,
output helpers."""

from __future__ import annotations

import argparse
import json
import os
import sys
from collections.abc import Callable, Sequence
from typing import Any, NoReturn

from aamverify.errors import InputError
from aamverify.verdict import Verdict

EXIT_OK, EXIT_COUNTEREXAMPLE, EXIT_INPUT, EXIT_UNKNOWN = 0, 1, 2, 3
EXIT_INTERNAL = 70
"""An internal error: a bug in aamverify, never a verdict (70 is sysexits' EX_SOFTWARE)."""
MAX_WORKERS = max(64, os.cpu_count() or 1)
"""The most worker processes ``--workers`` takes: 64, or the cores if there are more."""
VERDICT_EXIT = {Verdict.PROVED: EXIT_OK, Verdict.COUNTEREXAMPLE: EXIT_COUNTEREXAMPLE,
                Verdict.UNKNOWN: EXIT_UNKNOWN}

DESCRIPTION = ("Proofs, simulation and search for traffic coordination in hexagonal-cell "
               "low-altitude airspace.")
EPILOG = """exit codes: 0 success / PROVED, 1 COUNTEREXAMPLE, 2 bad input or usage, 3 UNKNOWN
(a solver limit; never reported as PROVED), 70 internal error (a bug; --debug shows the
traceback)."""


class Parser(argparse.ArgumentParser):
    """argparse that reports a usage error as one line and exit code 2.

    A command whose arguments or help need a slow import (``fuzz``: the flight kinds'
    properties; ``export``: the sources it flies) adds them with :meth:`fill_when_used`: only
    when its own command line is parsed (run, or its ``--help``), so that every other command
    starts without that import."""

    _fill: Callable[[], None] | None = None

    def fill_when_used(self, fill: Callable[[], None]) -> None:
        """Call ``fill`` (which adds this parser's arguments) before this parser first parses."""
        self._fill = fill

    def parse_known_args(self, args: Sequence[str] | None = None,  # type: ignore[override]
                         namespace: Any = None) -> tuple[argparse.Namespace, list[str]]:
        fill, self._fill = self._fill, None
        if fill is not None:
            fill()
        return super().parse_known_args(args, namespace)

    def error(self, message: str) -> NoReturn:
        if message.startswith("argument ") and message.endswith("expected one argument"):
            message += " (a value that starts with '-' is written --flag=VALUE)"
        raise InputError(f"{self.prog}: {message} (see --help)")


def positive_int(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not an integer") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"{value} is out of range: allowed >= 1")
    return value


def worker_count(text: str) -> int:
    """``--workers K``: an integer in 1..MAX_WORKERS."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not an integer") from None
    if not 1 <= value <= MAX_WORKERS:
        raise argparse.ArgumentTypeError(f"{value} is out of range: allowed 1..{MAX_WORKERS} "
                                         "worker processes")
    return value


def scenario_id(text: str) -> int:
    try:
        return int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"scenario id {text!r} is not an integer") from None


def add_common(p: argparse.ArgumentParser, set_default: str | None = "strategic_u") -> None:
    """The flags every command shares: --model, --json and, for set commands, --set/--aircraft."""
    p.add_argument("--model", metavar="FILE", help="model file (default: models/paper.toml)")
    p.add_argument("--json", action="store_true", help="print JSON instead of text")
    if set_default is not None:
        p.add_argument("--set", default=set_default, metavar="NAME",
                       help=f"scenario set of the model file (default: {set_default})")
        p.add_argument("--aircraft", type=positive_int, metavar="N",
                       help="aircraft per scenario, overriding the model file's count "
                            "(a recovery set has N-1 regular aircraft and an intruder)")


def version_text() -> str:
    from aamverify import __version__

    return f"aamverify {__version__}"


def print_json(data: object) -> None:
    print(json.dumps(data, indent=2))


def workers_of(args: argparse.Namespace) -> int:
    """``--workers``, or every core."""
    return args.workers or os.cpu_count() or 1


def add_executor(p: argparse.ArgumentParser, batch_help: str) -> None:
    """``--executor``, ``--scheduler`` and ``--batch``: where batched work runs (one Dask
    executor for campaigns and proofs)."""
    p.add_argument("--executor", choices=("local", "dask"), default="local",
                   help="local (default) or a Dask distributed cluster")
    p.add_argument("--scheduler", metavar="ADDRESS",
                   help="--executor dask: the scheduler's address (tcp://host:8786, or "
                        "tls://host:8786 with the three --tls-* files)")
    for flag, what in (("--tls-ca-file", "the certificate authority's certificate"),
                       ("--tls-cert", "this client's certificate"),
                       ("--tls-key", "this client's private key")):
        p.add_argument(flag, metavar="PEM", help=f"a tls:// scheduler: {what} (PEM)")
    p.add_argument("--batch", type=positive_int, default=None, metavar="N", help=batch_help)


def check_executor(args: argparse.Namespace):
    """The Dask cluster to run on (``None``: the local pool); one clear error for
    ``--executor``, ``--scheduler`` and the ``--tls-*`` files given apart."""
    from aamverify.execution.dask import Cluster, TlsFiles

    if args.executor == "dask" and not args.scheduler:
        raise InputError("--executor dask needs --scheduler ADDRESS (e.g. tcp://host:8786)")
    if args.scheduler and args.executor != "dask":
        raise InputError("--scheduler: allowed only with --executor dask")
    files = (args.tls_ca_file, args.tls_cert, args.tls_key)
    if any(files) and not all(files):
        raise InputError("--tls-ca-file, --tls-cert, --tls-key: allowed all three together "
                         "(the authority's certificate, this client's certificate and key)")
    if any(files) and not str(args.scheduler or "").startswith("tls://"):
        raise InputError("--tls-*: allowed only with --executor dask --scheduler tls://...")
    if args.executor != "dask":
        return None
    tls = TlsFiles(*files) if all(files) else None
    if tls is not None:
        tls.check()
    return Cluster(args.scheduler, tls)


def progress_bar(total: int, unit: str, desc: str, initial: int = 0):
    """A progress bar with rate and ETA on stderr, shown only on a terminal; ``initial`` units
    are already done (a resumed run)."""
    from tqdm import tqdm

    return tqdm(total=total, unit=unit, desc=desc, file=sys.stderr, disable=None, smoothing=0.05,
                initial=initial)


def check_writable(path: str, flag: str = "--out") -> None:
    """Fail before any work when ``path`` cannot be written."""
    from pathlib import Path

    target = Path(path)
    parent = target.parent if str(target.parent) else Path(".")
    if target.is_dir() or not parent.is_dir() or not os.access(parent, os.W_OK):
        raise InputError(f"{flag} {path}: cannot write there: allowed a file in an existing, "
                         "writable folder")


def write_lines(path: str, lines) -> None:
    """Write whole or not at all: to a temporary file beside ``path``, then rename."""
    tmp = f"{path}.partial"
    with open(tmp, "w", encoding="utf-8") as fh:
        for line in lines:
            fh.write(line + "\n")
    os.replace(tmp, path)


def load_model_arg(args: argparse.Namespace):
    from aamverify.model import load_model

    return load_model(args.model)


class Termination:
    """SIGTERM as a KeyboardInterrupt, remembered: Python ignores an exception raised while a
    finaliser (``__del__``) runs, so a signal landing there is raised again at the next
    progress update instead of being lost."""

    def __init__(self, defer: bool = False) -> None:
        self.requested = False
        self.defer = defer

    def __call__(self, signum: int, frame: object) -> None:
        """With ``defer`` (one process, the kernels in this one) only remember it: raised inside
        numba's dispatch or cache loading, the exception could crash the interpreter (SIGSEGV
        seen); the next progress update raises it from plain Python."""
        self.requested = True
        if not self.defer:
            raise KeyboardInterrupt

    def bar(self, bar):
        """``bar`` (a progress bar) with updates that raise a remembered termination."""
        outer = self

        class Checked:
            def __enter__(self):
                bar.__enter__()
                return self

            def __exit__(self, *exc: object) -> None:
                bar.__exit__(*exc)

            def update(self, n: int) -> None:
                if outer.requested:
                    raise KeyboardInterrupt
                bar.update(n)

        return Checked()
