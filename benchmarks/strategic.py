"""Benchmark: strategic plans proven optimal per second, and the projected full-set time.

    python benchmarks/strategic.py                 # sample-based projection (about a minute)
    python benchmarks/strategic.py --full          # also time the whole set, end to end

The sample mode times the three kinds of work the prover does — a representative settled by the
lower bound, a representative that needs CP-SAT + Z3, and the per-scenario re-check of a mapped
plan — each on a random sample, repeated; it reports medians and projects the full set from the
exact count of each kind (orbits and lower-bound cases are counted exactly, which is cheap).
"""

from __future__ import annotations

import argparse
import os
import platform
import resource
import statistics
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))  # measure this checkout

from aamverify.airspace import HexLattice
from aamverify.scenarios import UniformFamily
from aamverify.strategic.plan import check_plan
from aamverify.strategic.prove import map_plan, plan_scenario, prove_set
from aamverify.strategic.shortest import ShortestPathTable


def median_time(fn, items, repeats: int) -> float:
    """Median over ``repeats`` of the mean seconds per item."""
    runs = []
    for _ in range(repeats):
        start = time.perf_counter()
        for item in items:
            fn(item)
        runs.append((time.perf_counter() - start) / len(items))
    return statistics.median(runs)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sample", type=int, default=60, help="representatives per kind")
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--workers", type=int, default=os.cpu_count() or 1)
    ap.add_argument("--full", action="store_true", help="also prove the whole set, timed")
    args = ap.parse_args()

    lattice = HexLattice(2)
    family = UniformFamily(lattice)
    table = ShortestPathTable(lattice, family.missions)
    print(f"machine: {platform.machine()}, {os.cpu_count()} cores, Python "
          f"{platform.python_version()}; workers {args.workers}")

    start = time.perf_counter()
    reps, gs = family.orbit_table(lattice.symmetry_table)
    orbit_s = time.perf_counter() - start
    rep_ids = np.unique(reps)
    lb_reps = [int(r) for r in rep_ids if table.find(family.unrank(int(r))) is not None]
    lb_set = set(lb_reps)
    solver_reps = [int(r) for r in rep_ids if int(r) not in lb_set]
    print(f"set strategic_u: {family.count} scenarios, {len(rep_ids)} orbit representatives "
          f"({len(lb_reps)} at the lower bound, {len(solver_reps)} need CP-SAT + Z3); "
          f"orbit table {orbit_s:.2f} s")

    rng = np.random.default_rng(0)
    pick = lambda xs: [int(x) for x in rng.choice(xs, min(args.sample, len(xs)), replace=False)]  # noqa: E731
    lb_sample, solver_sample = pick(lb_reps), pick(solver_reps)
    t_lb = median_time(lambda r: plan_scenario(lattice, family.unrank(r), table), lb_sample,
                       args.repeats)
    t_solver = median_time(lambda r: plan_scenario(lattice, family.unrank(r), table),
                           solver_sample, 1)
    inverse = np.argsort(lattice.symmetry_table, axis=1)
    plans = {r: plan_scenario(lattice, family.unrank(r), table).plan for r in lb_sample}
    members = [(int(s), int(reps[s]), int(gs[s])) for s in rng.choice(family.count, 4000)
               if int(reps[s]) in plans]

    def recheck(item):
        sid, rep, g = item
        check_plan(lattice, family.unrank(sid), map_plan(plans[rep], inverse[g]))

    t_member = median_time(recheck, members, args.repeats)
    cpu = len(lb_reps) * t_lb + len(solver_reps) * t_solver + family.count * t_member
    projected = orbit_s + cpu / args.workers
    print(f"lower-bound representative: {t_lb * 1e3:.2f} ms (median of {args.repeats})")
    print(f"CP-SAT + Z3 representative: {t_solver * 1e3:.2f} ms (mean over {len(solver_sample)})")
    print(f"mapped-plan re-check:       {t_member * 1e6:.1f} us per scenario")
    print(f"projected full set: {projected:.1f} s on {args.workers} workers "
          f"= {family.count / projected:.0f} scenarios proven per second (target <= 300 s)")

    if args.full:
        report = prove_set(family, workers=args.workers)
        print(f"measured full set: {report.wall_s:.1f} s, verdict {report.verdict}, "
              f"{family.count / report.wall_s:.0f} scenarios proven per second")
    own = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    workers = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 1024
    print(f"peak memory: {own:.0f} MiB (driver), {workers:.0f} MiB (largest worker)")


if __name__ == "__main__":
    main()
