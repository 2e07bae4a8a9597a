"""``aamverify simulate|prove collaborative``: the discrete trace of one configuration, and the
proof of exclusivity, termination and legality over a whole set."""

from __future__ import annotations

import argparse
import sys

from aamverify.cli.common import (
    EPILOG,
    EXIT_OK,
    VERDICT_EXIT,
    add_executor,
    check_executor,
    check_writable,
    positive_int,
    print_json,
    progress_bar,
    scenario_id,
    workers_of,
)
from aamverify.errors import InputError

EXIT_DISAGREE = 4
PROVE_EPILOG = EPILOG.replace("PROVED), 70", "PROVED), 4 the engines disagree, 70")


def _add_size(p: argparse.ArgumentParser) -> None:
    """``--radius`` and ``--aircraft``: judge the protocol on another lattice or fleet size than
    its model file's (checked against the allowed ranges when the protocol is loaded)."""
    p.add_argument("--radius", type=int, default=None, metavar="R",
                   help="lattice radius in rings, 2..4 (default: the model file's, 2)")
    p.add_argument("--aircraft", type=int, default=None, metavar="N",
                   help="aircraft per scenario, 2..8; a recovery set has N-1 regulars and an "
                        "intruder (default: the model file's, 4)")


def register(groups: dict) -> None:
    """Add ``simulate collaborative``, ``prove collaborative`` and ``check collaborative``."""
    p = groups["simulate"].add_parser(
        "collaborative", epilog=EPILOG,
        help="the discrete trace of one configuration (or replay a trace file)")
    src = p.add_mutually_exclusive_group(required=True)
    src.add_argument("--scenario", type=scenario_id, metavar="ID")
    src.add_argument("--trace", metavar="FILE", help="replay a trace file written by prove")
    p.add_argument("--set", default="collab_u", metavar="NAME",
                   help="collab_u (default) or collab_rec")
    p.add_argument("--offsets", metavar="S,S,...",
                   help="departure offsets in seconds, one per regular aircraft, each in "
                        "[0, T) with T the cell time (default: all 0)")
    p.add_argument("--priority", metavar="ID,ID,...",
                   help="priority order, highest first (default: the protocol file's)")
    p.add_argument("--phase", choices=("interleaved", "aligned"), default="interleaved",
                   help="collab_rec: the intruder's phase against cell boundaries")
    p.add_argument("--model", metavar="FILE",
                   help="protocol file (default: models/collaborative.toml)")
    _add_size(p)
    p.add_argument("--out", metavar="FILE", help="also write the trace as a JSON trace file")
    p.add_argument("--plot", metavar="OUT.png",
                   help="also fly the play continuously, cell to cell, and draw it (Fig. 7 "
                        "style); prints the flight's metrics after the trace")
    p.add_argument("--json", action="store_true", help="print the trace as JSON")
    p.set_defaults(func=cmd_simulate)

    p = groups["prove"].add_parser(
        "collaborative", epilog=PROVE_EPILOG,
        help="exclusivity, termination and legality over every configuration and timing")
    p.add_argument("--model", metavar="FILE",
                   help="protocol file (default: models/collaborative.toml)")
    _add_size(p)
    p.add_argument("--set", default="collab_u", metavar="NAME",
                   help="collab_u (default) or collab_rec")
    p.add_argument("--engine", choices=("explicit", "lockstep", "z3", "cpsat", "reference",
                                        "all"), default=None,
                   help="default: explicit and lockstep (two explicit engines of different "
                        "techniques, each deciding every part); all = explicit, lockstep, z3 "
                        "and cpsat; reference = the slow plain-Python audit. Every part of "
                        "every property needs two deciding engines to be PROVED")
    p.add_argument("--priorities", choices=("file", "all"), default="file",
                   help="the file's priority order, or all permutations of the aircraft ids")
    p.add_argument("--time-limit", type=float, default=600.0, metavar="S",
                   help="limit per symbolic engine in seconds; hitting it is UNKNOWN")
    p.add_argument("--out-dir", default="counterexamples", metavar="DIR",
                   help="where counterexample traces are written (default ./counterexamples)")
    p.add_argument("--workers", type=positive_int, default=None, metavar="K",
                   help="worker processes of the lockstep and reference engines (default: "
                        "every core)")
    p.add_argument("--max-plays", type=positive_int, default=None, metavar="P",
                   help="a set of more plays than this is searched, not played in full: a "
                        "random sample of about P plays and --examples Hypothesis-drawn plays, "
                        "UNKNOWN unless a counterexample is found (default 30,000,000)")
    p.add_argument("--seed", type=int, default=0, metavar="S",
                   help="seed of the bounded search's sample and draws")
    p.add_argument("--examples", type=int, default=300, metavar="E",
                   help="Hypothesis-drawn plays of the bounded search (0: none)")
    add_executor(p, "--executor dask: configurations per explicit-engine task (default "
                    "20,000); the bounded searches run one timing row or property per task")
    p.add_argument("--json", action="store_true", help="print JSON instead of text")
    p.set_defaults(func=cmd_prove)

    p = groups["check"].add_parser(
        "collaborative", epilog=EPILOG,
        help="play configurations with the reference interpreter and compare every play's "
             "events and outcome with the kernel's")
    p.add_argument("--model", metavar="FILE",
                   help="protocol file (default: models/collaborative.toml)")
    _add_size(p)
    p.add_argument("--set", default="collab_u", metavar="NAME",
                   help="collab_u (default) or collab_rec")
    which = p.add_mutually_exclusive_group()
    which.add_argument("--all", action="store_true", help="every configuration (the default)")
    which.add_argument("--sample", type=positive_int, metavar="N",
                       help="N configurations drawn at random (with --seed)")
    p.add_argument("--seed", type=int, default=0, metavar="S", help="seed of --sample")
    p.add_argument("--priorities", choices=("file", "all"), default="file",
                   help="the file's priority order, or all permutations of the aircraft ids")
    p.add_argument("--workers", type=positive_int, default=None, metavar="K",
                   help="worker processes (default: every core)")
    p.add_argument("--json", action="store_true", help="print JSON instead of text")
    p.set_defaults(func=cmd_check)


def _protocol(args: argparse.Namespace):
    from aamverify.collaborative.protocol import load_protocol

    return load_protocol(args.model, args.radius, args.aircraft)


def _parse_list(text: str, flag: str, kind=float) -> list:
    try:
        return [kind(x) for x in text.split(",")]
    except ValueError:
        raise InputError(f"{flag} {text!r}: allowed a comma-separated list of "
                         f"{'numbers' if kind is float else 'integers'}") from None


def cmd_simulate(args: argparse.Namespace) -> int:
    from aamverify.collaborative.explicit.instance import one_configuration
    from aamverify.collaborative.explicit.trace import (
        load_trace,
        make_trace,
        recorded_differences,
        write_trace,
    )

    if args.out:
        check_writable(args.out)
    if args.plot:
        if args.trace:
            raise InputError("--plot: allowed with --scenario only")
        check_writable(args.plot, "--plot")
    if args.trace:
        trace, data = load_trace(args.trace)
        differ = recorded_differences(trace, data)
        if differ:  # not a counterexample: the file does not say what its replay does
            verb = "DIFFERS" if len(differ) == 1 else "DIFFER"
            raise InputError(f"replay of {args.trace}: the recorded {' and '.join(differ)} "
                             f"{verb} from the replay's: allowed a trace file as written "
                             "(unedited, by this version of aamverify)")
        _print_trace(trace, args.json)
        print(f"replay of {args.trace}: the same {len(data['events'])} events and result"
              f"{'' if trace.violated is None else ', the same violation'}", file=sys.stderr)
        return EXIT_OK if trace.violated is None else 1
    protocol = _protocol(args)
    scenario, inst = one_configuration(
        protocol, args.set, args.scenario,
        None if args.offsets is None else _parse_list(args.offsets, "--offsets"),
        None if args.priority is None else _parse_list(args.priority, "--priority", int),
        args.phase)
    regular = scenario.n_aircraft - (1 if scenario.intruder else 0)
    timing = ("offsets (ticks) " + ",".join(str(int(a[0])) for a in inst.attempts[:regular])
              + (f"; intruder {args.phase}" if scenario.intruder else ""))
    trace = make_trace(protocol, args.set, args.scenario, timing, inst)
    if args.out:
        write_trace(trace, args.out)
    flight = _fly_trace(args, protocol, scenario, trace) if args.plot else None
    if args.json and flight is not None:
        print_json({**trace.to_json(), "flight": flight})
    else:
        _print_trace(trace, args.json)
        if flight is not None:
            from aamverify.cli.simulate_cells import print_flight

            print_flight(flight)
            print(f"plot: {args.plot}")
    if args.out:
        print(f"trace written to {args.out}", file=sys.stderr)
    return EXIT_OK if trace.violated is None else 1


def _fly_trace(args: argparse.Namespace, protocol, scenario, trace) -> dict:
    """Fly a play's cells continuously and draw it; the flight report."""
    from aamverify.cli.simulate_cells import flight_report, plot_flight
    from aamverify.collaborative.explicit import semantics as sem
    from aamverify.flight.kinds import fly_cell_schedules, setup_of, zero_case
    from aamverify.flight.schedules import schedules_of_play

    model = protocol.model
    setup = setup_of(model, args.set, protocol_file=protocol.source)
    schedules = schedules_of_play(trace.events, trace.instance, scenario, model.cell_time_s,
                                  protocol.ticks.q, model.intruder.appear_time_s,
                                  model.intruder.retry_wait_s, trace.status != sem.OK)
    status = "ok" if trace.status == sem.OK else sem.EVENT_NAMES[trace.status]
    flight = fly_cell_schedules(setup, zero_case(setup, args.scenario), schedules, status)
    data = flight_report(flight)
    plot_flight(flight, data, args.plot,
                f"{args.set} scenario {args.scenario} ({protocol.name} protocol), flown cell "
                "to cell")
    return data


def _print_trace(trace, as_json: bool) -> None:
    data = trace.to_json()
    if as_json:
        print_json(data)
        return
    print(f"{trace.protocol.name} protocol ({trace.protocol.source}), set {trace.set_name}, "
          f"scenario {trace.scenario_id}, {trace.timing}")
    for a in data["aircraft"]:
        plan = f" plan {a['plan']}" if a["plan"] else ""
        print(f"  {a['id']} {a['origin']:>2} -> {a['destination']:<2} {a['role']:8} priority "
              f"rank {a['priority_rank']}, entry attempts at ticks {a['attempts_ticks'][:4]}"
              f"{' ...' if len(a['attempts_ticks']) > 4 else ''}{plan}")
    print(f"  (1 tick = {data['tick_s']} s; {data['ticks_per_cell']} ticks per cell time)")
    for e in data["events"]:
        other = "" if e["other"] is None else f"  ({e['other']})"
        print(f"  {e['tick']:>4} {e['time_s']:>8.1f}s  {e['aircraft']}  {e['event']:<12} "
              f"cell {e['cell']}{other}")
    print(f"result: {data['result']['summary']}; extra cells {data['result']['extra_cells']}")


def cmd_prove(args: argparse.Namespace) -> int:
    from aamverify.collaborative.prove import ALL, DEFAULT, prove

    protocol = _protocol(args)
    if not args.time_limit > 0:
        raise InputError(f"--time-limit {args.time_limit}: allowed > 0 seconds")
    from aamverify.collaborative.bounded_fallback import MAX_PLAYS
    from aamverify.collaborative.scale_out import Executor

    engines = {None: DEFAULT, "all": ALL}.get(args.engine, (args.engine,))
    if args.examples < 0:
        raise InputError(f"--examples {args.examples}: allowed >= 0 Hypothesis-drawn plays")
    cluster = check_executor(args)
    executor = Executor(args.executor, cluster,
                        **({"batch": args.batch} if args.batch else {}))
    report = prove(protocol, args.set, engines, args.priorities, args.time_limit, args.out_dir,
                   workers=workers_of(args), max_plays=args.max_plays or MAX_PLAYS,
                   seed=args.seed, examples=args.examples, executor=executor,
                   reference_bar=lambda total: progress_bar(total, "play",
                                                            f"reference interpreter {args.set}"))
    s = report.summary()
    if args.json:
        print_json(s)
    else:
        _print_prove(s)
    if not report.agree:
        return EXIT_DISAGREE
    return VERDICT_EXIT[report.verdict]


def _print_prove(s: dict) -> None:
    c = s["coverage"]
    print(f"prove collaborative --set {s['set']} ({s['protocol']}: {s['protocol_file']}): "
          f"{s['verdict']}")
    size = (f"R = {c['radius']} ({3 * c['radius'] * (c['radius'] + 1) + 1} cells), "
            f"{c['aircraft']} aircraft, {c['ticks_per_cell']} ticks per cell time")
    if c["whole_set"]:
        print(f"  covers      {c['configurations']:,} configurations x {c['timings']} timings x "
              f"{c['priority_orders']} priority order(s) = {c['plays']:,} plays; {size}; "
              f"{c['horizon']}")
    else:
        print(f"  covers      by induction only: the whole set of {c['set_configurations']:,} "
              f"configurations x {c['timings']:,} timings x {c['priority_orders']} priority "
              f"order(s); {size}; {c['horizon']}")
        print(f"  searches    {c['bounded_search']}")
    print(f"  timing      {c['timing_family']}")
    if s["executor"] != "local":
        print(f"  executor    {s['executor']} (batched tasks)")
    print(f"  rule        {s['rule']}")
    for prop, v in s["properties"].items():
        by = ", ".join(f"{e} {x}" for e, x in v["by_engine"].items())
        print(f"  {prop:12} {v['verdict']:15} ({by})")
        print(f"               {v['statement']}")
        for part, pv in v["parts"].items():
            name = {"no-stuck": "no stuck state", "arrival": "arrival within H"}.get(part, part)
            print(f"               {name}: {pv['verdict']}, {pv['explain']}")
    for name, e in s["engines"].items():
        print(f"  engine      {name}: {e['verdict']} in {e['wall_s']} s — {e['detail']}")
    if len(s["engines"]) > 1:
        open_ = "; ".join(f"{p} undecided by {', '.join(e)}"
                          for p, e in s["undecided_by"].items())
        agree = "no engine contradicts another" if s["engines_agree"] else "ENGINES DISAGREE"
        print(f"  agreement   {agree}"
              + (f" ({open_})" if open_ else " (every engine decided every property)"))
    if "explicit" in s:
        out = ", ".join(f"{k} {v['plays']:,} plays / {v['configurations']:,} configurations"
                        for k, v in s["explicit"]["outcomes"].items())
        print(f"  outcomes    {out}")
        cost = s["explicit"]["cost"]
        if cost:
            print(f"  cost        {cost['mean_extra_cells_per_aircraft']} extra cells per "
                  "aircraft (mean over completed plays), worst "
                  f"{cost['worst_extra_cells_one_aircraft']}")
    for prop, paths in s.get("counterexample_traces", {}).items():
        for path in paths:
            print(f"  trace       {prop}: {path}")


def cmd_check(args: argparse.Namespace) -> int:
    from aamverify.collaborative.crosscheck import crosscheck, select, summary

    protocol = _protocol(args)
    configs, ids = select(protocol, args.set, args.sample, args.seed, args.priorities)
    total = configs.coverage()["plays"]
    with progress_bar(total, "play", f"check collaborative {args.set}") as bar:
        check = crosscheck(protocol, configs, workers=workers_of(args), progress=bar.update,
                           ids=ids)
    s = summary(protocol, check)
    if args.json:
        print_json(s)
    else:
        _print_check(s)
    return VERDICT_EXIT[check.verdict]


def _print_check(s: dict) -> None:
    c = s["coverage"]
    what = "every configuration" if c["whole_set"] else "a sample"
    print(f"check collaborative --set {s['set']} ({s['protocol']}: {s['protocol_file']}): "
          f"{s['verdict']}")
    print(f"  property    {s['property']}")
    print(f"  covers      {c['configurations']:,} configurations ({what}) x {c['timings']} "
          f"timings x {c['priority_orders']} priority order(s) = {c['plays']:,} plays")
    print(f"  agreement   {s['agreeing_plays']:,} plays agree, {s['disagreeing_plays']:,} "
          "disagree")
    print("  outcomes    " + ", ".join(f"{k} {v:,}" for k, v in s["outcomes"].items())
          + " (reference interpreter)")
    print(f"  wall time   {s['wall_s']} s on {s['workers']} worker(s), {s['plays_per_s']} "
          "plays/s")
    d = s.get("first_disagreement")
    if d is not None:
        print(f"  first disagreement: scenario {d['scenario']} of {s['set']}, {d['timing']}, "
              f"priority ranks {d['priority_ranks']}, at event {d['event_index']}: kernel "
              f"{d['kernel']['status']}, reference {d['reference']['status']}")
        for who in ("kernel", "reference"):
            for e in d[who]["events"]:
                print(f"    {who:9} tick {e[0]:>3} V{e[1]} {e[2]:<12} cell {e[3]} other {e[4]}")
