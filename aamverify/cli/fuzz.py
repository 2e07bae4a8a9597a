"""``aamverify fuzz``: search perturbed scenarios of any set (the DAA sets, the DAA recovery
sets, the cell sets flown continuously) for a property violation with Hypothesis; the shrunk
counterexamples go to ``--out`` (exit 1), none found is exit 0."""

from __future__ import annotations

import argparse
import json
import sys

from aamverify.cli.common import (
    EPILOG,
    EXIT_COUNTEREXAMPLE,
    EXIT_OK,
    add_common,
    load_model_arg,
    positive_int,
    print_json,
)
from aamverify.errors import InputError


def register(groups: dict) -> None:
    """Add ``fuzz`` (its arguments when it is the command: their help imports the flight
    kinds)."""
    p = groups["root"].add_parser(
        "fuzz", epilog=EPILOG,
        help="search perturbed scenarios of a set for a violation (Hypothesis)")
    p.fill_when_used(lambda: _add_arguments(p))


def _add_arguments(p: argparse.ArgumentParser) -> None:
    from aamverify.flight.kinds import KINDS
    from aamverify.flight.perturbations import CELLS, CELLS_WITH_INTRUDER, DAA, RECOVERY

    def ranges(vocab) -> str:
        return "; ".join(f"{s.name} {s.lo:g}:{s.hi:g} {s.unit} (paper {s.zero:g})"
                         for s in vocab.values())

    p.epilog = (f"perturbations and their documented ranges: daa_u* sets: "
                f"{ranges(DAA)}. daa_rec* sets: {ranges(RECOVERY)}. "
                f"Cell sets (strategic_u, collab_u, collab_rec): "
                f"{ranges(CELLS)}; collab_rec also "
                f"{ranges({k: CELLS_WITH_INTRUDER[k] for k in ['appear_time_s']})}"
                f". {EPILOG}")
    p.add_argument("--property", default="hmd", metavar="P",
                   help=f"property to falsify (default hmd): {'|'.join(KINDS['daa'].properties)}"
                        f", and for the cell sets also {KINDS['cells'].properties[-1]} (the "
                        "held-cell contract)")
    p.add_argument("--perturb", action="append", default=[], metavar="NAME=LO:HI",
                   help="search NAME (one of the set's perturbations) within LO:HI (inside "
                        "its documented range; LO = HI = its paper value switches it off); "
                        "default: every documented range of the set")
    budget = p.add_mutually_exclusive_group()
    budget.add_argument("--budget", default=None, metavar="TIME",
                        help="wall-time budget such as 90s, 10m, 1h (default 60s)")
    budget.add_argument("--examples", type=positive_int, default=None, metavar="N",
                        help="number of examples instead of a time budget")
    p.add_argument("--scenarios", type=_ids, default=None, metavar="ID,ID,...",
                   help="only these scenario ids (e.g. a campaign's worst); default: the set")
    p.add_argument("--seed", type=int, default=0, help="search seed (default 0)")
    p.add_argument("--workers", type=positive_int, default=1, metavar="K",
                   help="worker processes, each with its own database (default 1)")
    p.add_argument("--round-size", type=positive_int, default=200, metavar="N",
                   help="examples per Hypothesis run (targeting starts half-way; default 200)")
    p.add_argument("--out", required=True, metavar="DIR",
                   help="folder for counterexamples, summary.json and the merged database")
    add_common(p, "daa_u0.66nmi")
    p.set_defaults(func=cmd_fuzz)


def _ids(text: str) -> tuple[int, ...]:
    try:
        ids = tuple(int(v) for v in text.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(f"--scenarios {text!r}: allowed ID,ID,... "
                                         "(integers)") from None
    return ids


def _progress(res) -> None:
    best = "-" if res.best is None else f"{res.best.outcome.margins[res.prop]:.3f}"
    end = "\r" if sys.stderr.isatty() else "\n"
    print(f"fuzz {res.set_name} {res.prop}: {res.examples} examples, "
          f"{res.shrink_steps} shrink steps, best margin {best}, "
          f"{len(res.counterexamples)} counterexamples, {res.wall_s:.0f} s", end=end,
          file=sys.stderr, flush=True)


def cmd_fuzz(args: argparse.Namespace) -> int:
    from aamverify.cli.campaign import prepare_out_dir
    from aamverify.falsify.search import (
        CELL_CASE_FORMATS,
        DAA_CASE_FORMATS,
        check_property,
        parse_budget,
        search,
        write_counterexample,
    )
    from aamverify.falsify.strategies import parse_ranges
    from aamverify.flight.kinds import setup_of

    if args.aircraft is not None and args.aircraft != 4:
        raise InputError(f"--aircraft {args.aircraft}: allowed 4 (the sets fly 4 aircraft)")
    if args.workers > 256:
        raise InputError(f"--workers {args.workers} is out of range: allowed 1..256")
    budget_s = None if args.examples is not None else parse_budget(args.budget or "60s")
    model = load_model_arg(args)
    setup = setup_of(model, args.set)
    check_property(setup, args.property)
    ranges = parse_ranges(args.perturb, setup.vocabulary, f"set {args.set}")
    for sid in args.scenarios or ():
        setup.family.check_id(sid)
    prepare_out_dir(args.out)
    res = search(model, args.set, args.property, ranges, examples=args.examples,
                 budget_s=budget_s, seed=args.seed, workers=args.workers,
                 db_dir=f"{args.out}/database", round_size=args.round_size,
                 scenarios=args.scenarios, progress=_progress)
    if sys.stderr.isatty():
        print(file=sys.stderr)
    files = []
    for k, found in enumerate(res.counterexamples):
        files += write_counterexample(model, found, args.property, args.out, f"counterexample-{k}")
    if res.best is not None:
        files += write_counterexample(model, res.best, args.property, args.out, "worst")
    summary = {"statement": res.statement(), "set": res.set_name, "property": res.prop,
               "scenarios": None if res.scenarios is None else list(res.scenarios),
               "ranges": res.ranges, "seed": res.seed, "examples": res.examples,
               "shrink_steps": res.shrink_steps,
               "rounds": res.rounds, "wall_s": round(res.wall_s, 2),
               "best_margin": None if res.best is None else res.best.outcome.margins[res.prop],
               "counterexamples": [f.to_json(res.prop) for f in res.counterexamples],
               "worst": None if res.best is None else res.best.to_json(res.prop),
               "files": [str(f) for f in files]}
    with open(f"{args.out}/summary.json", "w", encoding="utf-8") as fh:
        json.dump(summary, fh, indent=2)
        fh.write("\n")
    if args.json:
        print_json(summary)
    else:
        print(f"searched: {res.statement()}")
        if res.best is not None:
            o = res.best.outcome
            print(f"worst case: margin {o.margins[res.prop]:.3f} (scenario {res.best.case.scenario}"
                  f", {res.best.aircraft()}, HMD {o.hmd_m:.3f} m)")
        exts = ",".join(("json",) + (DAA_CASE_FORMATS if setup.flight_kind.daa_file
                                     else CELL_CASE_FORMATS))
        for k, f in enumerate(res.counterexamples):
            o = f.outcome
            print(f"COUNTEREXAMPLE {k} (shrunk): scenario {f.case.scenario}, {f.aircraft()}, "
                  f"margin {o.margins[res.prop]:.3f}, HMD {o.hmd_m:.3f} m at "
                  f"{o.hmd_time_s:.1f} s; files {args.out}/counterexample-{k}.{{{exts}}}")
        if not res.counterexamples:
            print(f"no counterexample of {res.prop} within the budget")
    return EXIT_COUNTEREXAMPLE if res.counterexamples else EXIT_OK
