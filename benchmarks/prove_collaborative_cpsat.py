"""Wall time of the CP-SAT engine (induction, then bounded search) on collab_u and collab_rec,
safe protocol file (2 workers).

    python benchmarks/prove_collaborative_cpsat.py [--limit SECONDS] [--runs K] [--set NAME]

Prints per set the wall time, the per-property verdicts, the queries answered and how many
(timing, priority) rows were decided before the limit; UNKNOWN means the limit was reached.
"""

from __future__ import annotations

import argparse
import statistics
import time

from aamverify.collaborative.configs import build
from aamverify.collaborative.protocol import load_protocol
from aamverify.collaborative.prove import symbolic_engine
from aamverify.model import default_models_dir


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--limit", type=float, default=600.0)
    ap.add_argument("--runs", type=int, default=1)
    ap.add_argument("--set", dest="sets", action="append")
    args = ap.parse_args()
    protocol = load_protocol(default_models_dir() / "collaborative-safe.toml")
    for name in args.sets or ["collab_u", "collab_rec"]:
        t = time.perf_counter()
        configs = build(protocol, name)
        setup = time.perf_counter() - t
        walls = []
        for _ in range(args.runs):
            rows = [0]
            res = symbolic_engine("cpsat", protocol, configs, args.limit,
                                  progress=lambda k, rows=rows: rows.__setitem__(0, k))
            walls.append(res.wall_s)
        print(f"{name}: {configs.count} configurations x {configs.attempts.shape[0]} timings x "
              f"{configs.ranks.shape[0]} priorities; setup {setup:.1f} s; wall median "
              f"{statistics.median(walls):.1f} s over {args.runs} run(s); rows decided "
              f"{rows[0]}; {res.queries} queries; "
              + ", ".join(f"{p} {v}" for p, v in res.verdicts.items()) + f"; {res.detail}",
              flush=True)


if __name__ == "__main__":
    main()
