"""``prove separation`` per set: wall and CPU time of the nominal proof beside the goal
(≤ 60 s on 2 cores), the proved bound beside the committed flights' least HMD.

    PYTHONPATH=$PWD python benchmarks/prove_separation.py [--sets S ...] [--d-ref M]

For each set: the verdict, the lemma's D_ref with each engine's coverage and seconds, the tube,
and the committed study rows (``reports/study/<set>/chunks``): their count and least HMD. The
goals of issue 25: time ≤ 60 s; D within the stated margin of the simulated minimum 1,998.6 m
and never above a committed HMD (only a PROVED D is compared; a D_ref of reference paths is not
a bound on flown aircraft).
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

from aamverify.collaborative.protocol import load_protocol
from aamverify.model import load_model
from aamverify.separation.prove import committed_hmd, prove_separation
from aamverify.separation.shapes import geometry_of

ROOT = Path(__file__).resolve().parents[1]
GOAL_S = 60.0
SIMULATED_MIN_M = 1998.6


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--sets", nargs="+", default=["strategic_u", "collab_u", "collab_rec"])
    ap.add_argument("--d-ref", type=float, default=1999.9)
    ap.add_argument("--z3-budget", type=float, default=120.0)
    args = ap.parse_args()
    m = load_model(None)
    g = geometry_of(m.airspace.cell_spacing_m, m.aircraft.ground_speed_mps,
                    m.aircraft.turn_rate_rad_s, m.simulation.decision_period_s)
    for name in args.sets:
        w0, c0 = time.perf_counter(), time.process_time()
        intruder = (m.cell_time_s, m.aircraft.ground_speed_mps, m.intruder.appear_time_s,
                    m.intruder.retry_wait_s, load_protocol(None).rules.horizon_cells)
        r = prove_separation(name, g, args.d_ref, args.z3_budget, intruder=intruder)
        wall, cpu = time.perf_counter() - w0, time.process_time() - c0
        n, least = committed_hmd(str(ROOT), name)
        print(f"{name}: {r.verdict.value}; time {wall:.1f} s wall, {cpu:.1f} s CPU "
              f"(goal <= {GOAL_S:.0f} s: {'met' if wall <= GOAL_S else 'NOT met'})")
        for lem in r.lemmas:
            cov = ", ".join(f"{k} {v}/{lem.pairs} in {lem.seconds[k]:.1f} s"
                            for k, v in lem.decided.items())
            print(f"  lemma {lem.relation}: D_ref >= {lem.d} m {lem.verdict.value} ({cov})")
        print(f"  tube: {r.tube.verdict.value} in {r.tube.seconds:.1f} s: {r.tube.reason}")
        if r.tube.found_m is not None:
            floor = r.d_ref - 2 * r.tube.found_m
            print(f"  best D this composition can prove (one width, w >= the falsifier's "
                  f"{r.tube.found_m:.3f} m): {floor:.1f} m, <= every committed HMD: "
                  f"{floor <= least}")
        print(f"  committed rows: {n:,}, least HMD {least:.3f} m (simulated minimum of the "
              f"three sets {SIMULATED_MIN_M} m)")
        if r.verdict.value == "PROVED" and r.tube.width is not None:
            d = r.d_ref - 2 * r.tube.width
            print(f"  D = {d:.1f} m: margin to {SIMULATED_MIN_M} m {SIMULATED_MIN_M - d:.1f} m; "
                  f"D <= every committed HMD: {d <= least}")
        else:
            print(f"  no proved D; the reference bound D_ref {args.d_ref} m exceeds the least "
                  f"committed HMD by {args.d_ref - least:.3f} m (what a tube must cover, at "
                  f"least {(args.d_ref - least) / 2:.3f} m per aircraft)"
                  if args.d_ref > least else "")


if __name__ == "__main__":
    main()
