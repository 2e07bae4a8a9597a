"""Wall time of the Z3 engine (induction, then bounded search) on the safe protocol: collab_u
(75 timing rows, every configuration symbolic per query) and collab_rec (one query per regular
triple and row).

    python benchmarks/prove_collaborative_z3.py [--limit SECONDS] [--runs N]
    python benchmarks/prove_collaborative_z3.py --cubes K [--row W] [--seed S]

Each set is given ``--limit`` seconds; what is not decided by then is UNKNOWN, and the script
prints how far it got (plays covered), so an over-budget run still gives a rate.

``--cubes K`` measures what the bounded search for termination (arrival within H) would cost on
the whole of collab_u: it splits timing row ``W`` into cubes (the missions of V0 and V1 fixed,
V2 and V3 symbolic), solves K cubes drawn at random, and prints the median time per cube and
the full-set time it extrapolates to (cubes per row x 75 rows).
"""

from __future__ import annotations

import argparse
import random
import statistics
import time

from aamverify.collaborative import configs as cfg
from aamverify.collaborative.bounded import z3_engine as ze
from aamverify.collaborative.protocol import load_protocol
from aamverify.collaborative.prove import symbolic_engine
from aamverify.model import default_models_dir


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--limit", type=float, default=600.0)
    ap.add_argument("--runs", type=int, default=1)
    ap.add_argument("--sets", default="collab_u,collab_rec")
    ap.add_argument("--cubes", type=int, default=0)
    ap.add_argument("--row", type=int, default=0)
    ap.add_argument("--seed", type=int, default=1)
    args = ap.parse_args()
    p = load_protocol(default_models_dir() / "collaborative-safe.toml")
    if args.cubes:
        cubes(p, args.cubes, args.row, args.seed)
        return
    for set_name in args.sets.split(","):
        t0 = time.monotonic()
        c = cfg.build(p, set_name)
        print(f"{set_name}: {c.coverage()['plays']:,} plays, built in "
              f"{time.monotonic() - t0:.1f} s", flush=True)
        walls = []
        for _ in range(args.runs):
            done = [0]
            res = symbolic_engine("z3", p, c, args.limit,
                                  progress=lambda k, d=done: d.__setitem__(0, d[0] + k))
            walls.append(res.wall_s)
            print(f"  {res.wall_s:.1f} s  {dict((k, str(v)) for k, v in res.verdicts.items())}  "
                  f"covered {done[0]:,} plays  {res.detail}", flush=True)
        print(f"  median {statistics.median(walls):.1f} s over {len(walls)} run(s)")


def cubes(p, k: int, w: int, seed: int) -> None:
    """Time ``k`` random termination cubes of collab_u's timing row ``w`` (see the docstring)."""
    c = cfg.build(p, "collab_u")
    t0 = time.monotonic()
    enc, cons = ze.encoding(p, c, w, 0)
    print(f"row {w}: encoding built in {time.monotonic() - t0:.1f} s", flush=True)
    table = ze._mission_table(c)
    index = {(int(o), int(d)): m for m, (o, d) in enumerate(table.tolist())}
    heads = sorted({tuple(map(tuple, r)) for r in c.missions[:, :2].tolist()})
    per_cube = c.count / len(heads)
    walls = []
    for head in random.Random(seed).sample(heads, k):
        t1 = time.monotonic()
        s = ze._solver(3600.0)
        s.add(*cons, enc.violates("termination"))
        s.add(*[enc.m[i] == index[od] for i, od in enumerate(head)])
        verdict = s.check()
        walls.append(time.monotonic() - t1)
        print(f"  cube V0, V1 = {head}: {verdict} in {walls[-1]:.1f} s", flush=True)
    med = statistics.median(walls)
    rows = c.attempts.shape[0]
    print(f"median {med:.1f} s per cube of {per_cube:.0f} configurations on average "
          f"({med / per_cube * 1000:.0f} ms per play); {len(heads)} cubes x {rows} rows: "
          f"about {med * len(heads) * rows / 3600:.0f} h of one core for the full set "
          f"(mean {statistics.mean(walls):.1f} s)")


if __name__ == "__main__":
    main()
