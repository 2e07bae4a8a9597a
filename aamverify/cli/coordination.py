"""``aamverify prove coordination``: freedom from timeouts (and destination exclusivity) of a
coordination variant's discrete abstraction (docs/coordination.md), by two engines or more."""

from __future__ import annotations

import argparse

from aamverify.cli.common import EPILOG, VERDICT_EXIT, positive_int, print_json
from aamverify.errors import InputError

EXIT_DISAGREE = 4
PROVE_EPILOG = EPILOG.replace("PROVED), 70", "PROVED), 4 the engines disagree, 70")


def register(groups: dict) -> None:
    """Add ``prove coordination``."""
    p = groups["prove"].add_parser(
        "coordination", epilog=PROVE_EPILOG,
        help="freedom from timeouts of a coordination variant's discrete abstraction")
    p.add_argument("--model", metavar="FILE",
                   help="model file with a [coordination] table (default: "
                        "models/coordination.toml)")
    p.add_argument("--aircraft", type=int, default=None, metavar="N",
                   help="aircraft, 1..8 (default: the model file's, 4)")
    p.add_argument("--reach", type=int, default=None, metavar="K",
                   help="cells an aircraft may be from its destination (default: the file's "
                        "[coordination] reach_cells)")
    p.add_argument("--stalls", type=int, default=None, metavar="B",
                   help="forced manoeuvres of the leader (default: the file's "
                        "[coordination] leader_stalls)")
    p.add_argument("--engine", choices=("explicit", "z3", "cpsat", "all"), default="all",
                   help="all (default) = explicit, z3 and cpsat; each claimed property needs two "
                        "deciding engines to be PROVED")
    p.add_argument("--time-limit", type=float, default=60.0, metavar="S",
                   help="limit per solver query in seconds; hitting it is UNKNOWN")
    p.add_argument("--max-states", type=positive_int, default=None, metavar="N",
                   help="states the explicit engine explores at most (default 200,000)")
    p.add_argument("--json", action="store_true", help="print JSON instead of text")
    p.set_defaults(func=cmd_prove)


def cmd_prove(args: argparse.Namespace) -> int:
    from aamverify.coordination.abstraction import abstraction_of
    from aamverify.coordination.explicit import MAX_STATES
    from aamverify.coordination.prove import ENGINES, prove
    from aamverify.model import default_models_dir, load_model

    if not args.time_limit > 0:
        raise InputError(f"--time-limit {args.time_limit}: allowed > 0 seconds")
    model = load_model(args.model or default_models_dir() / "coordination.toml")
    ab = abstraction_of(model, args.aircraft, args.reach, args.stalls)
    engines = ENGINES if args.engine == "all" else (args.engine,)
    report = prove(model, ab, engines, args.time_limit, args.max_states or MAX_STATES)
    s = report.summary()
    if args.json:
        print_json(s)
    else:
        _print(s)
    if not report.agree:
        return EXIT_DISAGREE
    return VERDICT_EXIT[report.verdict]


def _print(s: dict) -> None:
    c = s["coverage"]
    print(f"prove coordination ({s['model_file']}): {s['verdict']}")
    rules = s["coordination"]
    print(f"  variant     sequencing {rules['sequencing']}, resolutions {rules['resolutions']}, "
          f"priority {rules['priority']}, reorder {rules['reorder']}, admission "
          f"{rules['admission']}")
    holders = ("uncleared aircraft anywhere within reach, inside it too"
               if c["uncleared_inside"] else "uncleared aircraft outside it")
    print(f"  covers      {c['aircraft']} aircraft, {c['priority_orders']}, "
          f"{c['destinations']}, mission distances {c['start_cells'][0]}..{c['start_cells'][1]}"
          f" cells, reach {c['reach_cells']} cells, hold boundary {c['hold_cells']} cell(s) "
          f"({holders}), "
          f"{c['leader_stalls']} forced manoeuvre(s) of the leader")
    print(f"  bound       every aircraft arrives within {c['bound_rounds']} rounds (cell times) "
          f"= n * L - 1, L = {c['tenure_rounds']}")
    print(f"  rule        {s['rule']}")
    for prop, v in s["properties"].items():
        by = ", ".join(f"{e} {x}" for e, x in v["by_engine"].items())
        print(f"  {prop:12} {v['verdict']:15} ({by})")
        print(f"               {v['statement']}")
        print(f"               {v['explain']}")
        if v["witness"] is not None:
            w = v["witness"]
            loop = "" if w["loop"] is None else f", the last round steps back to round {w['loop']}"
            print(f"               counterexample: {len(w['rounds'])} round(s){loop}")
            for t, rnd in enumerate(w["rounds"]):
                print(f"                 {t:>2}  " + "; ".join(rnd))
    for name, e in s["engines"].items():
        print(f"  engine      {name}: {e['verdict']} in {e['wall_s']} s — {e['detail']}")
    if s["rejected_witnesses"]:
        print(f"  rejected    counterexamples that do not replay (an engine's bug): "
              f"{', '.join(s['rejected_witnesses'])}")
    agree = "no engine contradicts another" if s["engines_agree"] else "ENGINES DISAGREE"
    print(f"  agreement   {agree}")
