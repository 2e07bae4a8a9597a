"""``aamverify compile``: every numba kernel compiled for this machine, ahead of use."""

from __future__ import annotations

import argparse
import time

from aamverify.cli.common import (
    EXIT_OK,
    add_common,
    load_model_arg,
    print_json,
    progress_bar,
    worker_count,
)


def register(groups: dict) -> None:
    """Add ``compile``."""
    p = groups["root"].add_parser(
        "compile", help="compile the numba kernels for this machine, once after an install",
        description="Compile (or load from numba's cache) every kernel the closed loops, the "
                    "cell flights and the DAIDALUS-file commands use, on forked workers with "
                    "a progress bar, so that the first simulate, export or campaign run does "
                    "not spend its first minutes compiling. Run again, it loads the cache and "
                    "ends in seconds. An edit of aamverify/daa or aamverify/flight makes it "
                    "compile again.")
    p.add_argument("--workers", type=worker_count, default=2, metavar="K",
                   help="worker processes (default 2; the parts are 3)")
    add_common(p, None)
    p.set_defaults(func=cmd_compile)


def cmd_compile(args: argparse.Namespace) -> int:
    from aamverify.daa import cache_folder
    from aamverify.flight.warmup import PARTS, compile_parts

    model = load_model_arg(args)
    start = time.perf_counter()
    parts = {}
    with progress_bar(len(PARTS), "part", "compiling kernels") as bar:
        for name, seconds in compile_parts(model, args.workers):
            parts[name] = round(seconds, 1)
            bar.update(1)
    total = time.perf_counter() - start
    if args.json:
        print_json({"parts": parts, "seconds": round(total, 1), "cache": cache_folder()})
        return EXIT_OK
    for name, seconds in parts.items():
        print(f"{name}: {seconds:.1f} s")
    print(f"kernels ready in {total:.1f} s (numba's cache: {cache_folder()})")
    return EXIT_OK
