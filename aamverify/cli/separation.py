"""``aamverify prove separation``: the separation bound of the flown cell methods
(docs/separation.md). Parses and prints only."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from aamverify.cli.common import (
    EPILOG,
    VERDICT_EXIT,
    load_model_arg,
    positive_int,
    progress_bar,
    workers_of,
)
from aamverify.errors import InputError

SETS = ("strategic_u", "collab_u", "collab_rec")


def register(groups: dict) -> None:
    """Add ``prove separation``."""
    p = groups["prove"].add_parser(
        "separation", epilog=EPILOG,
        help="a guaranteed least distance D between the flown aircraft of a cell method's set")
    p.add_argument("--set", required=True, choices=SETS, metavar="NAME",
                   help="strategic_u, collab_u or collab_rec")
    p.add_argument("--model", metavar="FILE", help="model file (default: models/paper.toml)")
    p.add_argument("--protocol", metavar="FILE",
                   help="Collaborative protocol file built on the model file (default "
                        "models/collaborative-safe.toml; collab_u and collab_rec only)")
    p.add_argument("--d-ref", type=float, default=1999.9, metavar="M",
                   help="the reference-path distance to prove, m (default 1999.9: 0.1 m "
                        "under the 2,000 m the lattice attains)")
    p.add_argument("--z3-budget", type=float, default=900.0, metavar="S",
                   help="seconds Z3 may spend on each lemma's pairs (default 900: the "
                        "same-phase lemma takes about 20 s, collab_rec's offset lemma 4 to 8 "
                        "minutes); pairs it does not reach stay UNKNOWN")
    p.add_argument("--tube-width", type=float, default=None, metavar="M",
                   help="a tracking-tube width to check, m (default: the engines' own bound; "
                        "a route flown farther refutes it)")
    p.add_argument("--tube-engines", default="arb,acb", metavar="E,E",
                   help="the tube's engines, comma-separated, of arb, acb and iv (default "
                        "arb,acb; iv is mpmath, about 15 times slower; a tube one engine "
                        "decides is UNKNOWN)")
    p.add_argument("--limit", type=positive_int, default=None, metavar="N",
                   help="only the first N pairs and the routes of the first N scenarios (a "
                        "small instance; the coverage line says so)")
    p.add_argument("--perturb", action="append", default=[], metavar="NAME=LO:HI",
                   help="prove under a perturbation: delay_s=LO:HI, every aircraft departing "
                        "late by a whole number of decision periods in [LO, HI] s (the "
                        "falsifier's delay_s; strategic_u and collab_u). A decision period "
                        "is proved one value at a time, by --model; the other perturbations "
                        "of the falsifier's vocabulary are not proved yet")
    p.add_argument("--out", metavar="DIR", default=None,
                   help="with --perturb delay_s: write the flown crossing (the case past the "
                        "proved delay that loses 0.66 nmi) as DIR/delay-crossing.json, "
                        "replayable by 'aamverify export --case'")
    p.add_argument("--workers", type=positive_int, default=None, metavar="K",
                   help="worker processes for the routes and the tube (default: every core)")
    p.set_defaults(func=_prove)


def _prove(args: argparse.Namespace) -> int:
    from aamverify.flight.kinds import setup_of
    from aamverify.separation.delay import prove_delay, require_delay_set
    from aamverify.separation.prove import intruder_timing, prove_separation
    from aamverify.separation.routes import set_routes
    from aamverify.separation.shapes import geometry_of
    from aamverify.separation.tube_model import Tracker
    from aamverify.separation.tube_routes import ENGINES
    from aamverify.separation.witness import delay_crossing

    if args.d_ref <= 0:
        raise InputError("--d-ref must be > 0 m")
    if args.tube_width is not None and args.tube_width <= 0:
        raise InputError("--tube-width must be > 0 m")
    engines = tuple(e.strip() for e in args.tube_engines.split(",") if e.strip())
    bad = [e for e in engines if e not in ENGINES]
    if bad or not engines or len(set(engines)) != len(engines):
        raise InputError(f"--tube-engines {args.tube_engines!r}: allowed distinct names of "
                         f"{', '.join(ENGINES)}")
    m = load_model_arg(args)
    g = geometry_of(m.airspace.cell_spacing_m, m.aircraft.ground_speed_mps,
                    m.aircraft.turn_rate_rad_s, m.simulation.decision_period_s)
    tr = Tracker(m.aircraft.ground_speed_mps, m.aircraft.turn_rate_rad_s,
                 m.simulation.decision_period_s)
    delay = _delay_range(args.perturb, m.simulation.decision_period_s)
    if delay is not None:
        require_delay_set(args.set)  # before the routes, which take minutes
    elif args.out is not None:
        raise InputError("--out writes the flown crossing of a delay proof: allowed only "
                         "with --perturb delay_s=LO:HI")
    setup = setup_of(m, args.set, protocol_file=args.protocol)
    ids = range(min(args.limit, setup.family.count)) if args.limit else None
    count = setup.family.count if ids is None else len(ids)
    with progress_bar(count, "scenario", f"routes of {args.set}") as bar:
        routes = set_routes(setup, ids, workers_of(args), lambda n: bar.update(n),
                            pairs=delay is not None)
    total = len(routes.routes) * len(engines)
    if delay is not None:
        with progress_bar(total, "route", f"tube of {args.set}, then the delays") as bar:
            res = prove_delay(args.set, g, m.aircraft.ground_speed_mps,
                              m.simulation.decision_period_s, delay, routes, tr,
                              args.z3_budget, engines, workers_of(args),
                              progress=lambda n: bar.update(n))
        code = _print_delay(res, routes)
        _print_crossing(res, delay_crossing(m, setup, res, g, m.aircraft.ground_speed_mps,
                                            routes.pairs or {}), args.out)
        return code
    with progress_bar(total, "route", f"lemma, then tube of {args.set}") as bar:
        r = prove_separation(args.set, g, args.d_ref, routes, tr, args.z3_budget, args.limit,
                             intruder_timing(setup), args.tube_width, engines,
                             workers_of(args), lambda n: bar.update(n))
    print(f"separation {r.set_name}: {r.verdict.value}")
    for lem in r.lemmas:
        cov = ", ".join(f"{k} {v}/{lem.pairs} ({lem.seconds[k]:.1f} s)"
                        for k, v in lem.decided.items())
        inside = ", ".join(f"{k} {'yes' if v else 'no'}" for k, v in lem.contained.items())
        print(f"  lemma {lem.relation}: D_ref >= {lem.d:.1f} m {lem.verdict.value}; "
              f"pairs decided: {cov}; inside the inscribed disc: {inside}")
        if lem.counterexample:
            a, b, s, dist = lem.counterexample
            print(f"    counterexample: shapes {a} / {b} at phase {s:.3f} m: {dist:.3f} m")
    t = r.tube
    width = "—" if t.width is None else f"{t.width:.3f} m"
    label = "width" if t.verdict.value == "PROVED" else "claimed width"
    print(f"  tube: {t.verdict.value} ({label} {width}; {len(routes.routes)} routes of "
          f"{routes.flights:,} flights in {routes.scenarios:,} scenarios)")
    for name, e in t.engines.items():
        got = "undecided" if e.width is None else f"bound {e.width:.3f} m"
        print(f"    engine {name}: {got}; routes bounded {len(e.bounds)}/{len(routes.routes)}, "
              f"{e.nodes} route cells flown, {e.seconds:.1f} worker-seconds")
    if t.worst is not None and t.flown_m is not None:
        print(f"    worst route: turns {list(t.worst[1])} (x60 deg), appearing "
              f"{t.worst[0]:.3f} s into its period; the float tracker flies it "
              f"{t.flown_m:.3f} m from its reference")
    if r.d is not None:
        print(f"  D = D_ref - 2 w = {r.d:.3f} m")
    for f in r.facts:
        print(f"  fact used: {f}")
    for u in r.unknown:
        print(f"  UNKNOWN: {u}")
    return VERDICT_EXIT[r.verdict]


def _delay_range(specs: list[str], period_s: float) -> float | None:
    """The largest relative delay (s) of ``--perturb delay_s=LO:HI``; None without one."""
    if not specs:
        return None
    out = None
    for spec in specs:
        name, _, rng = spec.partition("=")
        lo_s, _, hi_s = rng.partition(":")
        if name.strip() == "decision_period_s":
            raise InputError(f"--perturb {spec!r}: an interval of decision periods is not "
                             "proved; prove each value with --model FILE, a model file with "
                             "that decision_period_s (and --protocol FILE built on it for "
                             "the Collaborative sets); allowed --perturb delay_s=LO:HI")
        if name.strip() != "delay_s":
            raise InputError(f"--perturb {spec!r}: allowed delay_s=LO:HI (whole decision "
                             "periods); speed, heading and wind perturbations are not "
                             "proved yet")
        try:
            lo, hi = float(lo_s), float(hi_s)
        except ValueError:
            raise InputError(f"--perturb {spec!r}: LO and HI must be numbers of seconds, "
                             "as delay_s=0:30") from None
        whole = all(abs(x / period_s - round(x / period_s)) < 1e-9 for x in (lo, hi))
        if not (0 <= lo <= hi) or not whole or out is not None:
            raise InputError(f"--perturb {spec!r}: allowed once, 0 <= LO <= HI, both whole "
                             f"multiples of the decision period ({period_s:g} s): a "
                             "fraction of a period changes the routes, not proved yet")
        out = hi - lo
    return out


def _print_crossing(r, c, out: str | None) -> None:
    """The flown crossing past the proved delay (separation.witness), and the ratio."""
    if c is None:
        print("  the proof's witness flown: no flown pair past the proved delay loses "
              f"{r.target_m:.1f} m in the delays tried")
        return
    a, b, north, slots = c.pair
    where = "in A's cell" if north == 0 else "in the next cell"
    when = ("the same slot as A's" if slots == 0 else
            f"{abs(slots)} slot{'s' if abs(slots) > 1 else ''} "
            f"{'before' if slots > 0 else 'after'} A's")
    print(f"  the proof's witness flown: scenario {c.scenario}, V{c.late} late (with "
          f"V{c.other}; shapes A {a}, B {b} {where}, B's window planned {when}): "
          f"at {c.delay_s:g} s reference {c.reference_m:.1f} m, HMD "
          f"{c.hmd_m:.1f} m; bisected, HMD >= {r.target_m:.1f} m at {c.below_s:.3f} s, "
          f"{c.hmd_above_m:.1f} m at {c.above_s:.3f} s")
    if c.proved_hmd_m is not None:
        print(f"  the flown witness at the proved {r.survives_s:g} s keeps {c.proved_hmd_m:.1f} m "
              "(not under the proof's D there: checked)")
    if r.survives_s is not None and r.survive_lemma is not None:
        print(f"  proved (whole periods) {r.survives_s:g} s / falsified {c.above_s:.3f} s = "
              f"{r.survives_s / c.above_s:.3f} (goal >= 0.9)")
    if out is not None:
        path = Path(out)
        path.mkdir(parents=True, exist_ok=True)
        (path / "delay-crossing.json").write_text(
            json.dumps(c.to_json(r.target_m), indent=2) + "\n", encoding="utf-8")
        print(f"  written: {path / 'delay-crossing.json'} (aamverify export --case FILE "
              "--format F replays it)")


def _print_delay(r, routes) -> int:
    t = r.tube
    width = "—" if t.width is None else f"{t.width:.3f} m"
    print(f"separation {r.set_name} under departure delays of whole decision periods, "
          f"relative delays up to {r.max_delay_s:g} s: {r.verdict.value}")
    print(f"  tube: {t.verdict.value} (width {width}; {len(routes.routes)} routes: a whole-"
          f"period delay keeps every route)")
    for name, e in t.engines.items():
        got = "undecided" if e.width is None else f"bound {e.width:.3f} m"
        print(f"    engine {name}: {got}; {e.seconds:.1f} worker-seconds")
    print("  delay (s)  least reference distance (arb; met at)   D = that - 2w")
    for row in r.rows:
        met = "—" if row.refuted_m is None else f"{row.refuted_m:.3f} m"
        d_at = r.d_at(row)
        print(f"  {row.delay_s:9g}  {row.proved_m:10.3f} m ({met:>12})   "
              f"{'—' if d_at is None else f'{d_at:.3f} m'}")
    lem = r.lemma
    cov = ", ".join(f"{k} {v}/{lem.pairs} ({lem.seconds[k]:.1f} s)"
                    for k, v in lem.decided.items())
    print(f"  lemma {lem.relation}: D_ref >= {lem.d:.1f} m {lem.verdict.value}; pairs "
          f"decided: {cov}")
    if lem.counterexample:
        a, b, s, dist = lem.counterexample
        print(f"    counterexample: shapes {a} / {b} at phase {s:.3f} m: {dist:.3f} m")
    if r.d is not None:
        print(f"  D = D_ref - 2 w = {r.d:.3f} m for every delay up to {r.max_delay_s:g} s")
    target = f"{r.target_m:.1f} m (0.66 nmi)"
    if r.survives_s is None or r.survive_lemma is None:
        print(f"  D >= {target}: not proved at any delay")
    else:
        sl = r.survive_lemma
        print(f"  D >= {target}: {sl.verdict.value} for relative delays up to "
              f"{r.survives_s:g} s (lemma at {sl.d:.1f} m: "
              + ", ".join(f"{k} {v}/{sl.pairs}" for k, v in sl.decided.items()) + ")")
    print("  not covered: delays of a fraction of a period (another phase: other routes), "
          "and the other perturbations")
    return VERDICT_EXIT[r.verdict]
