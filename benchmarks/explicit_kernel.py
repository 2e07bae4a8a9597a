"""Time of the explicit kernel alone over collab_u, one thread (numba compiled beforehand).

    NUMBA_NUM_THREADS=1 python benchmarks/explicit_kernel.py [--configs 15000] [--repeats 3]
        [--model models/collaborative-safe.toml]

Times ``explore`` (every configuration x timing x priority played by ``semantics.run``) on
collab_u ids ``0..configs-1``; prints every run, the median, configurations per second and the
load average before and after (the figures are only comparable within one time window).
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import numba  # noqa: E402
import numpy as np  # noqa: E402

from aamverify.collaborative import configs  # noqa: E402
from aamverify.collaborative.explicit.engine import explore  # noqa: E402
from aamverify.collaborative.protocol import load_protocol  # noqa: E402


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--configs", type=int, default=15000)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--model", default=str(ROOT / "models" / "collaborative-safe.toml"))
    args = ap.parse_args()
    numba.set_num_threads(1)
    protocol = load_protocol(args.model)
    cfg = configs.build(protocol, "collab_u", ids=np.arange(args.configs))

    def once(k: int | None = None):
        m = cfg.missions if k is None else cfg.missions[:k]
        return explore(protocol, m, cfg.attempts, cfg.is_intruder, cfg.ranks, None)

    t0 = time.perf_counter()
    once(20)  # compile (or load from the cache) outside the timed runs
    compile_s = time.perf_counter() - t0
    load0 = os.getloadavg()
    times, cpus = [], []
    for _ in range(args.repeats):
        c0, t0 = time.process_time(), time.perf_counter()
        ex = once()
        times.append(time.perf_counter() - t0)
        cpus.append(time.process_time() - c0)
    med = statistics.median(times)
    plays = ex.status.size
    print(f"{ROOT.name}: {args.configs} configs x {cfg.attempts.shape[0]} timings "
          f"({plays:,} plays), {numba.get_num_threads()} thread; warm-up {compile_s:.1f} s")
    print("  wall s: " + " ".join(f"{t:.2f}" for t in times)
          + "; cpu s: " + " ".join(f"{t:.2f}" for t in cpus))
    print(f"  median {med:.2f} s wall, {statistics.median(cpus):.2f} s cpu; "
          f"{args.configs / med:,.0f} configurations/s; "
          f"load {load0[0]:.2f} -> {os.getloadavg()[0]:.2f}")


if __name__ == "__main__":
    main()
