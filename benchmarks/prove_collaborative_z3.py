"""Wall time of the Z3 engine on the safe protocol: collab_u (75 timing rows, every
configuration symbolic per query) and collab_rec (one query per regular triple and row).

    python benchmarks/prove_collaborative_z3.py [--limit SECONDS] [--runs N]

Each set is given ``--limit`` seconds; what is not decided by then is UNKNOWN, and the script
prints how far it got (plays covered), so an over-budget run still gives a rate.
"""

from __future__ import annotations

import argparse
import statistics
import time

from aamverify.collaborative import configs as cfg
from aamverify.collaborative import z3_engine as ze
from aamverify.collaborative.protocol import load_protocol
from aamverify.model import default_models_dir


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--limit", type=float, default=600.0)
    ap.add_argument("--runs", type=int, default=1)
    ap.add_argument("--sets", default="collab_u,collab_rec")
    args = ap.parse_args()
    p = load_protocol(default_models_dir() / "collaborative-safe.toml")
    for set_name in args.sets.split(","):
        t0 = time.monotonic()
        c = cfg.build(p, set_name)
        print(f"{set_name}: {c.coverage()['plays']:,} plays, built in "
              f"{time.monotonic() - t0:.1f} s", flush=True)
        walls = []
        for _ in range(args.runs):
            done = [0]
            res = ze.check(p, c, args.limit, progress=lambda k, d=done: d.__setitem__(0, d[0] + k))
            walls.append(res.wall_s)
            print(f"  {res.wall_s:.1f} s  {dict((k, str(v)) for k, v in res.verdicts.items())}  "
                  f"covered {done[0]:,} plays  {res.detail}", flush=True)
        print(f"  median {statistics.median(walls):.1f} s over {len(walls)} run(s)")


if __name__ == "__main__":
    main()
