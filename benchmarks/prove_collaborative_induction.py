"""Wall time of the induction proofs of exclusivity and legality (four aircraft, every state
satisfying W: every configuration, real timing and priority order at once) per engine and
protocol file.

    python benchmarks/prove_collaborative_induction.py [--runs N] [--engines z3,cpsat]
        [--files collaborative-safe.toml,collaborative.toml] [--props exclusivity,legality,no-stuck]
        [--radius 2,3] [--aircraft 2,3,4,5,6] [--time-limit S]

``no-stuck`` runs with the sets' mission cells (the outer ring) and takes minutes per run.

Prints, per engine, file and property, the verdict and the median wall time over the runs.
"""

from __future__ import annotations

import argparse
import importlib
import itertools
import os
import statistics
import time

from aamverify.collaborative.protocol import load_protocol
from aamverify.model import default_models_dir


def outer(radius: int) -> tuple[int, ...]:
    """Both sets' origin and destination cells: the outer ring."""
    return tuple(range(3 * radius * (radius - 1) + 1, 3 * radius * (radius + 1) + 1))


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--runs", type=int, default=3)
    ap.add_argument("--engines", default="z3,cpsat")
    ap.add_argument("--files", default="collaborative-safe.toml,collaborative.toml")
    ap.add_argument("--props", default="exclusivity,legality")
    ap.add_argument("--radius", default="2", help="lattice radii, comma-separated")
    ap.add_argument("--aircraft", default="4", help="fleet sizes, comma-separated")
    ap.add_argument("--time-limit", type=float, default=1800.0, help="per run, seconds")
    args = ap.parse_args()
    print(f"induction benchmark on {os.cpu_count()} cores; load average "
          f"{os.getloadavg()[0]:.2f}")
    for engine in args.engines.split(","):
        try:
            mod = importlib.import_module(f"aamverify.collaborative.induction.{engine}_step")
        except ImportError as exc:
            print(f"{engine}: not available ({exc})")
            continue
        for name, radius, n in itertools.product(args.files.split(","),
                                                 map(int, args.radius.split(",")),
                                                 map(int, args.aircraft.split(","))):
            protocol = load_protocol(default_models_dir() / name, radius, n)
            for prop in args.props.split(","):
                cells = outer(radius)
                kw = {"origins": cells, "dests": cells} if prop == "no-stuck" else {}
                runs, cpus = [], []
                for _ in range(args.runs):
                    cpu = time.process_time()
                    runs.append(mod.prove_step(protocol, prop, n, args.time_limit, **kw))
                    cpus.append(time.process_time() - cpu)
                walls = [r.wall_s for r in runs]
                verdicts = sorted({str(r.verdict) for r in runs})
                print(f"{engine:6} {name:26} R={radius} N={n} {prop:12} {'/'.join(verdicts):8} "
                      f"median {statistics.median(walls):6.1f} s wall, "
                      f"{statistics.median(cpus):6.1f} s CPU (runs: "
                      + ", ".join(f"{w:.1f}" for w in walls) + f"; load "
                      f"{os.getloadavg()[0]:.1f})", flush=True)


if __name__ == "__main__":
    main()
