"""``aamverify scenarios ...``: count, show and list the scenario sets of a model file."""

from __future__ import annotations

import argparse
import dataclasses
import sys
from typing import Any

from aamverify.cli.common import (
    EXIT_OK,
    Parser,
    add_common,
    load_model_arg,
    positive_int,
    print_json,
    scenario_id,
)
from aamverify.errors import InputError


def register(groups: dict) -> None:
    """Add ``scenarios count|show|list|sets``."""
    sc = groups["root"].add_parser("scenarios", help="count, show and list scenario sets")
    sc_sub = sc.add_subparsers(dest="action", required=True, parser_class=Parser)
    p = sc_sub.add_parser("count", help="number of scenarios in a set")
    add_common(p)
    p = sc_sub.add_parser("show", help="one scenario's missions")
    p.add_argument("id", type=scenario_id)
    add_common(p)
    p = sc_sub.add_parser("list", help="scenarios in id order")
    p.add_argument("--offset", type=int, default=0)
    p.add_argument("--limit", type=positive_int, default=20)
    add_common(p)
    p = sc_sub.add_parser("sets", help="the scenario sets of a model file")
    add_common(p, None)
    sc.set_defaults(func=cmd_scenarios)


def cmd_scenarios(args: argparse.Namespace) -> int:
    from aamverify.scenarios import RECOVERY_RULES, family_for, family_of

    model = load_model_arg(args)
    if args.action == "sets":
        rows = {name: {"method": s.method, "family": s.family, "description": s.description,
                       "paper_count": s.paper_count} for name, s in model.sets.items()}
        if args.json:
            print_json(rows)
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
            print_json({"set": args.set, "count": family.count, "paper_count": spec.paper_count,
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
        data: dict[str, Any] = {"set": args.set, "id": args.id, **scenario.to_json(),
                "rotations": {f"{60 * k}deg": sid for k, sid in enumerate(orbit)},
                "canonical": min(orbit)}
        if args.json:
            print_json(data)
        else:
            for a in data["aircraft"]:
                print(f"{a['id']}: {a['origin']:>3} -> {a['destination']:<3} {a['role']}")
            print(f"rotations (0, 60, ..., 300 deg clockwise): {list(orbit)}; canonical "
                  f"{data['canonical']}")
        return EXIT_OK
    if not 0 <= args.offset < family.count:
        raise InputError(f"--offset {args.offset} is out of range: allowed 0..{family.count - 1}")
    ids = range(args.offset, min(family.count, args.offset + args.limit))
    listed = [{"id": i, **family.unrank(i).to_json()} for i in ids]
    if args.json:
        print_json(listed)
    else:
        for row in listed:
            missions = "  ".join(f"{a['id']} {a['origin']}->{a['destination']}"
                                 for a in row["aircraft"])
            print(f"{row['id']:>7}  {missions}")
    return EXIT_OK
