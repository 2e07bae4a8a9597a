"""``aamverify prove separation``: the separation bound of the flown cell methods
(docs/separation.md). Parses and prints only."""

from __future__ import annotations

import argparse

from aamverify.cli.common import EPILOG, VERDICT_EXIT, load_model_arg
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
    p.add_argument("--d-ref", type=float, default=1999.9, metavar="M",
                   help="the reference-path distance to prove, m (default 1999.9: 0.1 m "
                        "under the 2,000 m the lattice attains)")
    p.add_argument("--z3-budget", type=float, default=120.0, metavar="S",
                   help="seconds Z3 may spend on each lemma's pairs (default 120: the "
                        "same-phase lemma takes about 20 s CPU, up to a minute on a loaded "
                        "machine); pairs it does not reach stay UNKNOWN")
    p.add_argument("--tube-width", type=float, default=None, metavar="M",
                   help="a tracking-tube width to check, m (the falsifier refutes one the "
                        "tracker exceeds; no width is proved yet)")
    p.add_argument("--limit", type=int, default=None, metavar="N",
                   help="only the first N pairs (a small instance; the coverage line says so)")
    p.set_defaults(func=_prove)


def _horizon() -> int:
    """H of the Collaborative protocol files (R9; 12 cells in both)."""
    from aamverify.collaborative.protocol import load_protocol

    return int(load_protocol(None).rules.horizon_cells)


def _prove(args: argparse.Namespace) -> int:
    from aamverify.separation.prove import prove_separation
    from aamverify.separation.shapes import geometry_of
    from aamverify.separation.tube_model import Tracker

    if args.d_ref <= 0:
        raise InputError("--d-ref must be > 0 m")
    m = load_model_arg(args)
    g = geometry_of(m.airspace.cell_spacing_m, m.aircraft.ground_speed_mps,
                    m.aircraft.turn_rate_rad_s, m.simulation.decision_period_s)
    intruder = (m.cell_time_s, m.aircraft.ground_speed_mps, m.intruder.appear_time_s,
                m.intruder.retry_wait_s, _horizon())
    if args.tube_width is not None and args.tube_width <= 0:
        raise InputError("--tube-width must be > 0 m")
    tr = Tracker(m.aircraft.ground_speed_mps, m.aircraft.turn_rate_rad_s,
                 m.simulation.decision_period_s)
    r = prove_separation(args.set, g, args.d_ref, args.z3_budget, args.limit, intruder,
                         args.tube_width, tr)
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
    width = "—" if t.width is None else f"{t.width:.2f} m"
    label = "width" if t.verdict.value == "PROVED" else "claimed width"
    print(f"  tube: {t.verdict.value} ({label} {width}; engines {', '.join(t.engines) or 'none'})")
    if t.found_m is not None:
        print(f"    largest distance the falsifier flew: {t.found_m:.3f} m ({t.where}); "
              f"{t.seconds:.1f} s")
    if r.verdict.value == "PROVED":
        assert t.width is not None
        print(f"  D = D_ref - 2 w = {r.d_ref - 2 * t.width:.1f} m")
    for f in r.facts:
        print(f"  fact used: {f}")
    for u in r.unknown:
        print(f"  UNKNOWN: {u}")
    return VERDICT_EXIT[r.verdict]
