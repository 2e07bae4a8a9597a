"""``aamverify plan|prove|check strategic``: optimal cell plans, their proof and its audit."""

from __future__ import annotations

import argparse
import dataclasses
import json
import random

from aamverify.cli.common import (
    EPILOG,
    VERDICT_EXIT,
    add_common,
    check_writable,
    load_model_arg,
    positive_int,
    print_json,
    progress_bar,
    scenario_id,
    worker_count,
    workers_of,
    write_lines,
)
from aamverify.errors import InputError
from aamverify.verdict import Verdict


def register(groups: dict) -> None:
    """Add ``plan strategic``, ``prove strategic`` and ``check strategic``."""
    p = groups["plan"].add_parser("strategic", help="an optimal strategic plan with its proof",
                                  epilog=EPILOG)
    p.add_argument("--scenario", type=scenario_id, required=True, metavar="ID")
    p.add_argument("--plot", metavar="OUT.png", help="draw the plan over the cell lattice")
    add_common(p)
    p.set_defaults(func=cmd_plan)

    p = groups["prove"].add_parser("strategic", epilog=EPILOG,
                                   help="every scenario planned feasible, exclusive and optimal")
    cover = p.add_mutually_exclusive_group()
    cover.add_argument("--all", action="store_true", help="cover every scenario (the default)")
    cover.add_argument("--sample", type=positive_int, metavar="N",
                       help="cover N scenarios drawn with --seed")
    p.add_argument("--seed", type=int, default=0, help="seed of --sample (default 0)")
    p.add_argument("--workers", type=worker_count, default=None, metavar="K",
                   help="worker processes, 1..64 or the cores if more (default: all cores)")
    p.add_argument("--time-limit", type=float, default=30.0, metavar="S",
                   help="CP-SAT limit per solve in seconds; hitting it is UNKNOWN (default 30)")
    p.add_argument("--out", metavar="FILE",
                   help="write one JSON line per scenario: verdict, objective, evidence, plan")
    add_common(p)
    p.set_defaults(func=cmd_prove)

    p = groups["check"].add_parser("strategic", epilog=EPILOG,
                                   help="audit a plan file written by prove strategic --out")
    p.add_argument("--plans", required=True, metavar="FILE", help="JSON lines file of plans")
    p.add_argument("--validity-only", action="store_true",
                   help="audit only that each plan is valid with its claimed objective "
                        "(skips the Z3 re-proofs of optimality)")
    p.add_argument("--workers", type=worker_count, default=None, metavar="K",
                   help="worker processes, 1..64 or the cores if more (default: all cores)")
    add_common(p)
    p.set_defaults(func=cmd_check)


def _strategic_family(args: argparse.Namespace):
    from aamverify.scenarios import UniformFamily, family_of

    model = load_model_arg(args)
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
        check_writable(args.plot, "--plot")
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
        from aamverify.exchange.figures import plot_plan

        plot_plan(family.lattice, scenario, outcome.plan, args.plot, cell_time_s=cell_s,
                  title=f"{args.set} scenario {args.scenario}: objective {outcome.objective} "
                        f"cell times ({outcome.method})")
        data["plot"] = args.plot
    if args.json:
        print_json(data)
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
    workers = workers_of(args)
    if args.out:
        check_writable(args.out)
    if not args.time_limit > 0:
        raise InputError(f"--time-limit {args.time_limit} is out of range: allowed > 0 seconds")
    total = family.count if ids is None else len(ids)
    with progress_bar(total, "scn", f"prove strategic {args.set}") as bar:
        report = prove_set(family, ids, workers=workers, set_name=args.set,
                           progress=bar.update, time_limit_s=args.time_limit)
    summary = report.summary()
    summary["coverage"] = ("all scenarios" if ids is None
                           else f"sample of {len(ids)} (seed {args.seed})")
    if args.out:
        write_lines(args.out, (json.dumps(dataclasses.asdict(r)) for r in report.records))
        summary["out"] = args.out
    if args.json:
        print_json(summary)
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
    with progress_bar(len(claims), "plan", "check strategic") as bar:
        findings = audit(claims, family, z3=z3, workers=workers_of(args), progress=bar.update)
    summary = audit_summary(findings, z3)
    if args.json:
        print_json(summary)
    else:
        print(f"check strategic {args.plans}: {summary['verdict']} ({summary['property']})")
        print(f"  plans       {summary['plans']}")
        print(f"  verdicts    {summary['verdicts']}")
        print(f"  by          {summary['established_by']}")
        for r in summary["not_proved"]:
            print(f"  ! line {r['line']} scenario {r['scenario']}: {r['verdict']} — {r['detail']}")
    return VERDICT_EXIT[Verdict(summary["verdict"])]
