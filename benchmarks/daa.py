"""Benchmark of the DAA stack.

    python benchmarks/daa.py --part sim        # (b) scenarios simulated per second
    python benchmarks/daa.py --part all

Part (a), direction bands per second, belongs to the DAA kernels (branch ``daa``). Part (b)
simulates a fixed sample of scenario ids (every ``stride``-th id of the set, the same every run),
after a numba warm-up, ``--repeats`` times in one process; it prints the median scenarios per
second on one core and projects the full set's wall time on ``--workers`` processes (assuming
linear scaling; the campaign itself measures the real figure).
"""

from __future__ import annotations

import argparse
import os
import platform
import statistics
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))  # measure this checkout

from aamverify.campaign import daa_setup, simulate_scenario  # noqa: E402
from aamverify.model import load_model  # noqa: E402
from aamverify.sim import Guidance  # noqa: E402


def part_sim(set_name: str, sample: int, repeats: int, workers: int,
             guidance: Guidance = Guidance.DAA) -> dict:
    """Median scenarios/s of one process over a fixed sample, and the projected full-set time."""
    model = load_model(None)
    setup = daa_setup(model, set_name, guidance=guidance)
    count = setup.family.count
    stride = max(1, count // sample)
    ids = list(range(0, count, stride))[:sample]
    t0 = time.perf_counter()
    simulate_scenario(setup, ids[0])  # numba compile (or cache load)
    warm = time.perf_counter() - t0
    rates = []
    for _ in range(repeats):
        start = time.perf_counter()
        for i in ids:
            simulate_scenario(setup, i)
        rates.append(len(ids) / (time.perf_counter() - start))
    rate = statistics.median(rates)
    projected = count / (rate * workers)
    return {"set": set_name, "guidance": guidance.name, "sample": len(ids), "stride": stride,
            "repeats": repeats, "warmup_s": round(warm, 2),
            "scenarios_per_s_per_core": [round(r, 1) for r in rates],
            "median_scenarios_per_s_per_core": round(rate, 1),
            "ms_per_scenario": round(1000 / rate, 3), "full_set": count, "workers": workers,
            "projected_full_set_s": round(projected, 1)}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--part", choices=("bands", "sim", "all"), default="all")
    ap.add_argument("--set", default="daa_u1.00nmi")
    ap.add_argument("--sample", type=int, default=300, help="scenario ids in the fixed sample")
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--workers", type=int, default=2, help="workers for the projection")
    args = ap.parse_args()
    print(f"machine: {platform.machine()}, {os.cpu_count()} cores, Python "
          f"{platform.python_version()}")
    if args.part in ("bands", "all"):
        print("part (a) bands/s: not on this branch yet (written with the DAA kernels)")
    if args.part in ("sim", "all"):
        r = part_sim(args.set, args.sample, args.repeats, args.workers)
        print(f"part (b) {r['set']}: {r['median_scenarios_per_s_per_core']} scenarios/s per "
              f"core (median of {r['repeats']}: {r['scenarios_per_s_per_core']}; "
              f"{r['ms_per_scenario']} ms each; sample {r['sample']} ids, stride "
              f"{r['stride']}; warm-up {r['warmup_s']} s)")
        print(f"  projected full set ({r['full_set']}) on {r['workers']} workers: "
              f"{r['projected_full_set_s']} s ({r['projected_full_set_s'] / 60:.1f} min)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
