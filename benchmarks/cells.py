"""Cell methods flown continuously: scenarios per CPU second and the full-set projection.

    python benchmarks/cells.py [--sets strategic_u,collab_u,collab_rec] [--n 300]

For each set, ``--n`` scenario ids spread evenly over the set (the same every run) are run twice
through the campaign's per-scenario row (schedule, flight, metrics, contract check, chain) in
one process: the first pass includes planning (a strategic orbit representative's plan, read
from the plan store or planned; a Collaborative play), the second reuses the cached strategic
plans, as a full campaign does after its first 10,310 representatives. CPU time
(``time.process_time``) is printed, so the figures do not depend on what else the machine
runs; the projection is the cached rate over the whole set on one core (a campaign's own
summary gives the measured figure).
"""

from __future__ import annotations

import argparse
import time

from aamverify.campaign.engine import run_batch
from aamverify.flight.kinds import setup_of
from aamverify.model import load_model


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--sets", default="strategic_u,collab_u,collab_rec")
    ap.add_argument("--n", type=int, default=300)
    args = ap.parse_args()
    model = load_model(None)
    for name in args.sets.split(","):
        setup = setup_of(model, name)
        count = setup.family.count
        ids = list(range(0, count, max(1, count // args.n)))[: args.n]
        run_batch(setup, ids[:1])  # compile
        _, first = run_batch(setup, ids)
        start = time.perf_counter()
        _, cached = run_batch(setup, ids)
        wall = time.perf_counter() - start
        rate = len(ids) / cached
        print(f"{name:11} {len(ids)} scenarios: first pass {1000 * first / len(ids):6.2f} CPU ms"
              f" per scenario, cached {1000 * cached / len(ids):6.2f} CPU ms = {rate:6.1f} "
              f"scenarios per CPU second (wall {len(ids) / wall:.1f}/s); full set {count:,}: "
              f"{count / rate / 60:.1f} CPU min after planning")


if __name__ == "__main__":
    main()
