"""``prove separation`` per set: wall and CPU time of the nominal proof beside the goal
(≤ 60 s on 2 cores), the proved bound beside the committed flights' least HMD.

    PYTHONPATH=$PWD python benchmarks/prove_separation.py [--sets S ...] [--d-ref M]

For each set: the verdict, the lemma's D_ref with each engine's coverage and seconds, the tube
over the set's routes per engine, and the committed study rows (``reports/study/<set>/chunks``):
their count, least HMD and largest tracking error. The goals of issue 25: time ≤ 60 s; D within
the stated margin (10 m) of the simulated minimum 1,998.6 m and never above a committed HMD
(every row checked), and every committed tracking error within the proved w.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

from aamverify.flight.kinds import setup_of
from aamverify.model import load_model
from aamverify.separation.prove import committed_hmd, intruder_timing, prove_separation
from aamverify.separation.routes import set_routes
from aamverify.separation.shapes import geometry_of
from aamverify.separation.tube_model import Tracker

ROOT = Path(__file__).resolve().parents[1]
GOAL_S = 60.0
SIMULATED_MIN_M = 1998.6
#: The stated margin: a proved D within this much of the simulated minimum is "tight".
MARGIN_M = 10.0


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--sets", nargs="+", default=["strategic_u", "collab_u", "collab_rec"])
    ap.add_argument("--d-ref", type=float, default=1999.9)
    ap.add_argument("--z3-budget", type=float, default=900.0)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--tube-engines", default="arb,acb")
    args = ap.parse_args()
    m = load_model(None)
    g = geometry_of(m.airspace.cell_spacing_m, m.aircraft.ground_speed_mps,
                    m.aircraft.turn_rate_rad_s, m.simulation.decision_period_s)
    tr = Tracker(m.aircraft.ground_speed_mps, m.aircraft.turn_rate_rad_s,
                 m.simulation.decision_period_s)
    engines = tuple(args.tube_engines.split(","))
    for name in args.sets:
        w0, c0 = time.perf_counter(), _cpu()
        setup = setup_of(m, name)
        routes = set_routes(setup, workers=args.workers)
        w1, c1 = time.perf_counter(), _cpu()
        r = prove_separation(name, g, args.d_ref, routes, tr, args.z3_budget,
                             intruder=intruder_timing(setup), tube_engines=engines,
                             workers=args.workers)
        wall, cpu = time.perf_counter() - w0, _cpu() - c0
        n, least, track = committed_hmd(str(ROOT), name)
        print(f"{name}: {r.verdict.value}; time {wall:.1f} s wall, {cpu:.1f} s CPU on "
              f"{args.workers} workers (goal <= {GOAL_S:.0f} s: "
              f"{'met' if wall <= GOAL_S else 'NOT met'}); of it the routes "
              f"{w1 - w0:.1f} s wall, {c1 - c0:.1f} s CPU")
        for lem in r.lemmas:
            cov = ", ".join(f"{k} {v}/{lem.pairs} in {lem.seconds[k]:.1f} s"
                            for k, v in lem.decided.items())
            print(f"  lemma {lem.relation}: D_ref >= {lem.d} m {lem.verdict.value} ({cov})")
        t = r.tube
        print(f"  tube: {t.verdict.value}, w = {t.width} m, {len(routes.routes)} routes of "
              f"{routes.flights:,} flights, {t.seconds:.1f} s wall: {t.reason}")
        for en, e in t.engines.items():
            print(f"    {en}: bound {e.width} m, {e.nodes} route cells, {e.seconds:.1f} "
                  "worker-seconds")
        if t.worst is not None:
            print(f"    worst route {list(t.worst[1])}: the float tracker flies it "
                  f"{t.flown_m:.3f} m from its reference")
        print(f"  committed rows: {n:,}, least HMD {least:.3f} m, largest tracking error "
              f"{track:.3f} m (simulated minimum of the three sets {SIMULATED_MIN_M} m)")
        if r.d is not None:
            assert t.width is not None
            print(f"  D = {r.d:.3f} m: margin to {SIMULATED_MIN_M} m "
                  f"{SIMULATED_MIN_M - r.d:.3f} m (stated margin {MARGIN_M:.0f} m: "
                  f"{'met' if SIMULATED_MIN_M - r.d <= MARGIN_M else 'NOT met'}); "
                  f"D <= every committed HMD: {r.d <= least}; every committed tracking "
                  f"error <= w: {track <= t.width}")
        else:
            print("  no proved D: " + "; ".join(r.unknown))


def _cpu() -> float:
    """CPU seconds of this process and its finished workers."""
    import resource

    own = resource.getrusage(resource.RUSAGE_SELF)
    kids = resource.getrusage(resource.RUSAGE_CHILDREN)
    return own.ru_utime + own.ru_stime + kids.ru_utime + kids.ru_stime


if __name__ == "__main__":
    main()
