"""The ``aamverify`` command line: it parses arguments and prints; the library decides.

Exit codes: 0 success (PROVED), 1 COUNTEREXAMPLE, 2 bad input or usage, 3 UNKNOWN.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import random
import sys
from collections.abc import Sequence

from aamverify.errors import InputError
from aamverify.verdict import Verdict

EXIT_OK, EXIT_COUNTEREXAMPLE, EXIT_INPUT, EXIT_UNKNOWN = 0, 1, 2, 3
VERDICT_EXIT = {Verdict.PROVED: EXIT_OK, Verdict.COUNTEREXAMPLE: EXIT_COUNTEREXAMPLE,
                Verdict.UNKNOWN: EXIT_UNKNOWN}

DESCRIPTION = ("Proofs, simulation and search for traffic coordination in hexagonal-cell "
               "low-altitude airspace.")
EPILOG = """exit codes: 0 success / PROVED, 1 COUNTEREXAMPLE, 2 bad input or usage, 3 UNKNOWN
(a solver limit; never reported as PROVED)."""


class _Parser(argparse.ArgumentParser):
    """argparse that reports a usage error as one line and exit code 2."""

    def error(self, message: str) -> None:  # type: ignore[override]
        raise InputError(f"{self.prog}: {message} (see --help)")


def _positive_int(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not an integer") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"{value} is out of range: allowed >= 1")
    return value


def _scenario_id(text: str) -> int:
    try:
        return int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"scenario id {text!r} is not an integer") from None


def build_parser() -> argparse.ArgumentParser:
    """The whole command tree."""
    parser = _Parser(prog="aamverify", description=DESCRIPTION, epilog=EPILOG,
                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--version", action="version", version=_version())
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)

    def common(p: argparse.ArgumentParser, set_default: str | None = "strategic_u") -> None:
        p.add_argument("--model", metavar="FILE", help="model file (default: models/paper.toml)")
        p.add_argument("--json", action="store_true", help="print JSON instead of text")
        if set_default is not None:
            p.add_argument("--set", default=set_default, metavar="NAME",
                           help=f"scenario set of the model file (default: {set_default})")
            p.add_argument("--aircraft", type=_positive_int, metavar="N",
                           help="aircraft per scenario, overriding the model file's count "
                                "(a recovery set has N-1 regular aircraft and an intruder)")

    sc = sub.add_parser("scenarios", help="count, show and list scenario sets")
    sc_sub = sc.add_subparsers(dest="action", required=True, parser_class=_Parser)
    p = sc_sub.add_parser("count", help="number of scenarios in a set")
    common(p)
    p = sc_sub.add_parser("show", help="one scenario's missions")
    p.add_argument("id", type=_scenario_id)
    common(p)
    p = sc_sub.add_parser("list", help="scenarios in id order")
    p.add_argument("--offset", type=int, default=0)
    p.add_argument("--limit", type=_positive_int, default=20)
    common(p)
    p = sc_sub.add_parser("sets", help="the scenario sets of a model file")
    common(p, None)

    pl = sub.add_parser("plan", help="plan one scenario")
    pl_sub = pl.add_subparsers(dest="method", required=True, parser_class=_Parser)
    p = pl_sub.add_parser("strategic", help="an optimal strategic plan with its proof",
                          epilog=EPILOG)
    p.add_argument("--scenario", type=_scenario_id, required=True, metavar="ID")
    p.add_argument("--plot", metavar="OUT.png", help="draw the plan over the cell lattice")
    common(p)

    pr = sub.add_parser("prove", help="prove properties over a whole scenario set")
    pr_sub = pr.add_subparsers(dest="method", required=True, parser_class=_Parser)
    p = pr_sub.add_parser("strategic", epilog=EPILOG,
                          help="every scenario planned feasible, exclusive and optimal")
    cover = p.add_mutually_exclusive_group()
    cover.add_argument("--all", action="store_true", help="cover every scenario (the default)")
    cover.add_argument("--sample", type=_positive_int, metavar="N",
                       help="cover N scenarios drawn with --seed")
    p.add_argument("--seed", type=int, default=0, help="seed of --sample (default 0)")
    p.add_argument("--workers", type=_positive_int, default=None, metavar="K",
                   help="worker processes (default: all cores)")
    p.add_argument("--time-limit", type=float, default=30.0, metavar="S",
                   help="CP-SAT limit per solve in seconds; hitting it is UNKNOWN (default 30)")
    p.add_argument("--out", metavar="FILE",
                   help="write one JSON line per scenario: verdict, objective, evidence, plan")
    common(p)

    ck = sub.add_parser("check", help="re-check exported results without trusting the prover")
    ck_sub = ck.add_subparsers(dest="method", required=True, parser_class=_Parser)
    p = ck_sub.add_parser("strategic", epilog=EPILOG,
                          help="audit a plan file written by prove strategic --out")
    p.add_argument("--plans", required=True, metavar="FILE", help="JSON lines file of plans")
    p.add_argument("--validity-only", action="store_true",
                   help="audit only that each plan is valid with its claimed objective "
                        "(skips the Z3 re-proofs of optimality)")
    p.add_argument("--workers", type=_positive_int, default=None, metavar="K")
    common(p)
    return parser


def _version() -> str:
    from aamverify import __version__

    return f"aamverify {__version__}"


def _print_json(data: object) -> None:
    print(json.dumps(data, indent=2))


def _workers(args: argparse.Namespace) -> int:
    """``--workers``, or every core."""
    return args.workers or os.cpu_count() or 1


def _progress(total: int, unit: str, desc: str):
    """A progress bar with ETA on stderr, shown only on a terminal."""
    from tqdm import tqdm

    return tqdm(total=total, unit=unit, desc=desc, file=sys.stderr, disable=None, smoothing=0.05)


def _check_writable(path: str, flag: str = "--out") -> None:
    """Fail before any work when ``path`` cannot be written."""
    from pathlib import Path

    target = Path(path)
    parent = target.parent if str(target.parent) else Path(".")
    if target.is_dir() or not parent.is_dir() or not os.access(parent, os.W_OK):
        raise InputError(f"{flag} {path}: cannot write there: allowed a file in an existing, "
                         "writable folder")


def _write_lines(path: str, lines) -> None:
    """Write whole or not at all: to a temporary file beside ``path``, then rename."""
    tmp = f"{path}.partial"
    with open(tmp, "w", encoding="utf-8") as fh:
        for line in lines:
            fh.write(line + "\n")
    os.replace(tmp, path)


# --- commands ----------------------------------------------------------------------------------


def _load(args: argparse.Namespace):
    from aamverify.model import load_model

    return load_model(args.model)


def cmd_scenarios(args: argparse.Namespace) -> int:
    from aamverify.scenarios import RECOVERY_RULES, family_for, family_of

    model = _load(args)
    if args.action == "sets":
        rows = {name: {"method": s.method, "family": s.family, "description": s.description,
                       "paper_count": s.paper_count} for name, s in model.sets.items()}
        if args.json:
            _print_json(rows)
        else:
            for name, row in rows.items():
                print(f"{name:16} {row['method']:14} {row['family']:9} {row['description']}")
        return EXIT_OK
    family = family_of(model, args.set, args.aircraft)
    spec = model.set(args.set)
    if args.aircraft not in (None, model.aircraft.count):  # the paper's figure is for its count
        spec = dataclasses.replace(spec, paper_count=None)
    if args.action == "count":
        rule = getattr(family, "rule", None)
        if args.json:
            _print_json({"set": args.set, "count": family.count, "paper_count": spec.paper_count,
                         "rule": rule})
            return EXIT_OK
        print(family.count)
        if rule is not None:
            others = {r: family_for(family.lattice, "recovery", family.n_aircraft,
                                    family.min_distance, r).count for r in RECOVERY_RULES}
            told = ", ".join(f"{r!r} {n:,}" for r, n in others.items())
            paper = f"{spec.paper_count:,}" if spec.paper_count is not None else "no figure"
            print(f"recovery rule {rule!r}; the paper reports {paper}; rules: {told}",
                  file=sys.stderr)
        elif spec.paper_count is not None and spec.paper_count != family.count:
            print(f"(the paper reports {spec.paper_count:,})", file=sys.stderr)
        return EXIT_OK
    if args.action == "show":
        scenario = family.unrank(args.id)
        orbit = family.orbit(args.id)
        data = {"set": args.set, "id": args.id, **scenario.to_json(),
                "rotations": {f"{60 * k}deg": sid for k, sid in enumerate(orbit)},
                "canonical": min(orbit)}
        if args.json:
            _print_json(data)
        else:
            for a in data["aircraft"]:
                print(f"{a['id']}: {a['origin']:>3} -> {a['destination']:<3} {a['role']}")
            print(f"rotations (0, 60, ..., 300 deg clockwise): {list(orbit)}; canonical "
                  f"{data['canonical']}")
        return EXIT_OK
    if not 0 <= args.offset < family.count:
        raise InputError(f"--offset {args.offset} is out of range: allowed 0..{family.count - 1}")
    ids = range(args.offset, min(family.count, args.offset + args.limit))
    rows = [{"id": i, **family.unrank(i).to_json()} for i in ids]
    if args.json:
        _print_json(rows)
    else:
        for row in rows:
            missions = "  ".join(f"{a['id']} {a['origin']}->{a['destination']}"
                                 for a in row["aircraft"])
            print(f"{row['id']:>7}  {missions}")
    return EXIT_OK


def _strategic_family(args: argparse.Namespace):
    from aamverify.scenarios import UniformFamily, family_of

    model = _load(args)
    spec = model.set(args.set)
    family = family_of(model, args.set, args.aircraft)
    if spec.method != "strategic" or not isinstance(family, UniformFamily):
        strategic = [n for n, s in model.sets.items() if s.method == "strategic"]
        raise InputError(f"set {args.set!r} is a {spec.method} {spec.family} set: allowed "
                         f"strategic uniform sets ({', '.join(strategic)})")
    return model, family


def cmd_plan(args: argparse.Namespace) -> int:
    from aamverify.strategic.prove import plan_scenario

    model, family = _strategic_family(args)
    scenario = family.unrank(args.scenario)
    if args.plot:
        _check_writable(args.plot, "--plot")
    outcome = plan_scenario(family.lattice, scenario)
    cell_s = model.cell_time_s
    aircraft = []
    for i, m in enumerate(scenario.missions):
        path = outcome.plan.paths[i] if outcome.plan else ()
        aircraft.append({
            "id": f"V{i}", "origin": m.origin, "destination": m.destination,
            "hex_distance": family.lattice.distance(m.origin, m.destination),
            "path": [{"slot": t, "time_s": round(t * cell_s, 3), "cell": c}
                     for t, c in enumerate(path)],
            "flight_slots": len(path) - 1, "flight_time_s": round((len(path) - 1) * cell_s, 3),
        })
    data = {"set": args.set, "scenario": args.scenario, "verdict": outcome.verdict,
            "objective_slots": outcome.objective, "lower_bound_slots": outcome.lower_bound,
            "objective_s": None if outcome.objective is None
            else round(outcome.objective * cell_s, 3),
            "cell_time_s": round(cell_s, 4), "optimality": outcome.method,
            "evidence": outcome.detail, "aircraft": aircraft}
    if args.plot and outcome.plan is not None:
        from aamverify.report import plot_plan

        plot_plan(family.lattice, scenario, outcome.plan, args.plot, cell_time_s=cell_s,
                  title=f"{args.set} scenario {args.scenario}: objective {outcome.objective} "
                        f"cell times ({outcome.method})")
        data["plot"] = args.plot
    if args.json:
        _print_json(data)
    else:
        print(f"scenario {args.scenario} of {args.set}: {outcome.verdict}")
        for a in aircraft:
            cells = " ".join(f"{p['cell']}@{p['time_s']:.0f}s" for p in a["path"])
            print(f"  {a['id']} {a['origin']}->{a['destination']} "
                  f"({a['flight_slots']} cells, {a['flight_time_s']:.1f} s): {cells}")
        print(f"objective {outcome.objective} cell times ({data['objective_s']} s), "
              f"lower bound {outcome.lower_bound}")
        print(f"optimality: {outcome.method} — {outcome.detail}")
    return VERDICT_EXIT[outcome.verdict]


def cmd_prove(args: argparse.Namespace) -> int:
    from aamverify.strategic.prove import prove_set

    _, family = _strategic_family(args)
    ids = None
    if args.sample is not None:
        if args.sample > family.count:
            raise InputError(f"--sample {args.sample} is out of range: allowed 1..{family.count}")
        ids = random.Random(args.seed).sample(range(family.count), args.sample)
    workers = _workers(args)
    if args.out:
        _check_writable(args.out)
    if not args.time_limit > 0:
        raise InputError(f"--time-limit {args.time_limit} is out of range: allowed > 0 seconds")
    total = family.count if ids is None else len(ids)
    with _progress(total, "scn", f"prove strategic {args.set}") as bar:
        report = prove_set(family, ids, workers=workers, set_name=args.set,
                           progress=bar.update, time_limit_s=args.time_limit)
    summary = report.summary()
    summary["coverage"] = ("all scenarios" if ids is None
                           else f"sample of {len(ids)} (seed {args.seed})")
    if args.out:
        _write_lines(args.out, (json.dumps(dataclasses.asdict(r)) for r in report.records))
        summary["out"] = args.out
    if args.json:
        _print_json(summary)
    else:
        _print_prove(summary)
    return VERDICT_EXIT[report.verdict]


def _print_prove(s: dict) -> None:
    print(f"prove strategic --set {s['set']}: {s['verdict']}")
    print(f"  property    {s['property']}")
    print(f"  covers      {s['scenarios']} scenarios ({s['coverage']}); horizon {s['horizon']}")
    print(f"  engines     {'; '.join(f'{k}: {v}' for k, v in s['engines'].items())}")
    print(f"  verdicts    {s['verdicts']}")
    print(f"  optimality  {s['optimality']}  (lower-bound: objective = sum of hex distances; "
          f"cpsat+z3: CP-SAT OPTIMAL and Z3 UNSAT below)")
    print(f"  objective   {s['objective_histogram_slots']}  (cell times)")
    print(f"  excess      {s['excess_over_lower_bound_histogram']}  (over the lower bound)")
    if "mean_extra_cells_per_aircraft" in s:
        print(f"  cost        {s['mean_extra_cells_per_aircraft']} extra cells per aircraft "
              f"(mean), {s['mean_std_extra_cells']} mean std across aircraft, worst "
              f"{s['max_extra_cells_one_aircraft']}")
    print(f"  solver      {s['representatives_needing_solver']} of "
          f"{s['orbit_representatives']} orbit representatives ({s['symmetry']})")
    print(f"  wall time   {s['wall_time_s']} s on {s['workers']} workers")
    for r in s["not_proved"]:
        print(f"  ! scenario {r['scenario']}: {r['verdict']} — {r['detail']}")


def cmd_check(args: argparse.Namespace) -> int:
    from aamverify.strategic.audit import audit, audit_summary, read_plan_file

    _, family = _strategic_family(args)
    claims = read_plan_file(args.plans, family)
    z3 = not args.validity_only
    with _progress(len(claims), "plan", "check strategic") as bar:
        findings = audit(claims, family, z3=z3, workers=_workers(args), progress=bar.update)
    summary = audit_summary(findings, z3)
    if args.json:
        _print_json(summary)
    else:
        print(f"check strategic {args.plans}: {summary['verdict']} ({summary['property']})")
        print(f"  plans       {summary['plans']}")
        print(f"  verdicts    {summary['verdicts']}")
        print(f"  by          {summary['established_by']}")
        for r in summary["not_proved"]:
            print(f"  ! line {r['line']} scenario {r['scenario']}: {r['verdict']} — {r['detail']}")
    return VERDICT_EXIT[Verdict(summary["verdict"])]


COMMANDS = {"scenarios": cmd_scenarios, "plan": cmd_plan, "prove": cmd_prove, "check": cmd_check}


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the console script; returns the exit code."""
    try:
        args = build_parser().parse_args(argv)
        return COMMANDS[args.command](args)
    except InputError as err:
        print(f"aamverify: error: {err}", file=sys.stderr)
        return EXIT_INPUT
    except KeyboardInterrupt:
        print("aamverify: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
