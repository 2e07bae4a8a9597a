"""The size table of reports/collaborative/README.md: for each lattice radius R and fleet N, which
engine decides which part of which property of a uniform set, in how long, and the projected
cost where it does not finish.

    python benchmarks/collaborative_sizes.py [--radius 2,3] [--aircraft 2,3,4,5,6]
        [--model models/collaborative-safe.toml] [--set collab_u] [--budget 30000000]
        [--parts explicit,reference,bmc,induction] [--props exclusivity,legality,no-stuck]
        [--sample-plays 500000] [--bmc-plays 10] [--bmc-limit 60] [--induction-limit 300]

Per size, each measured on its own (wall seconds on the machine as loaded; the load average is
printed on every line):

- explicit: the whole set when its plays are within ``--budget`` (``prove collaborative``'s
  default ``--max-plays``), else a seeded sample of about ``--sample-plays`` plays
  (configurations under every timing row), projected to the whole set at the sample's plays
  per second;
- reference: the reference interpreter (arrival's second engine) on a sample of about 2,000
  plays, one worker, projected likewise;
- bmc: CP-SAT's bounded model checking of termination (exclusivity and legality being
  inductive) on ``--bmc-plays`` configurations of timing row 0, projected per play (a lower
  bound when the limit is hit);
- induction: CP-SAT's inductive steps of ``--props`` over the whole family (W-mission the
  outer ring), each within ``--induction-limit``.

Projections are linear in the plays (the engines play or encode each play on its own).
"""

from __future__ import annotations

import argparse
import itertools
import os
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from aamverify.collaborative.bounded_fallback import MAX_PLAYS, set_plays  # noqa: E402
from aamverify.collaborative.configs import build  # noqa: E402
from aamverify.collaborative.protocol import load_protocol  # noqa: E402
from aamverify.verdict import Verdict  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]


def load() -> str:
    return f"load {os.getloadavg()[0]:.1f}"


def human(seconds: float) -> str:
    """A duration in the unit that reads best."""
    for unit, size in (("years", 365.25 * 86400), ("days", 86400), ("h", 3600), ("min", 60)):
        if seconds >= 2 * size:
            return f"{seconds / size:,.1f} {unit}"
    return f"{seconds:.1f} s"


def sample(protocol, set_name: str, k: int, seed: int = 0):
    count = set_plays(protocol, set_name, "file")[0]
    rng = np.random.default_rng(seed)
    ids = np.unique(rng.integers(0, count, size=min(k, count), dtype=np.int64))
    return build(protocol, set_name, "file", np.arange(count) if k >= count else ids)


def explicit(protocol, set_name: str, budget: int, sample_plays: int = 500_000) -> str:
    from aamverify.collaborative.explicit.engine import explicit_engine

    count, rows, _ = set_plays(protocol, set_name, "file")
    plays = count * rows
    tiny = sample(protocol, set_name, 2)
    explicit_engine(protocol, tiny)  # compile outside the timing
    if plays <= budget:
        t, c = time.perf_counter(), time.process_time()
        res, _ = explicit_engine(protocol, build(protocol, set_name))
        wall, cpu = time.perf_counter() - t, time.process_time() - c
        v = ", ".join(f"{p} {res.verdicts[p]}" for p in res.verdicts)
        return f"all {plays:,} plays in {wall:.1f} s, {cpu:.1f} s CPU ({v})"
    cfg = sample(protocol, set_name, max(1, sample_plays // rows))
    t, c = time.perf_counter(), time.process_time()
    res, _ = explicit_engine(protocol, cfg)
    wall, cpu = time.perf_counter() - t, time.process_time() - c
    done = cfg.coverage()["plays"]
    bad = [p for p, v in res.verdicts.items() if v == Verdict.COUNTEREXAMPLE]
    return (f"beyond the budget: {done:,} sampled plays in {wall:.1f} s, {cpu:.1f} s CPU"
            f"{'; violations of ' + ', '.join(bad) if bad else ', no violation'}; the whole "
            f"{plays:,} plays projected {human(plays / done * wall)} at this load, "
            f"{human(plays / done * cpu)} of CPU")


def reference(protocol, set_name: str) -> str:
    from aamverify.collaborative.reference.engine import reference_engine

    count, rows, _ = set_plays(protocol, set_name, "file")
    cfg = sample(protocol, set_name, max(1, 2_000 // rows), seed=1)
    t, c = time.perf_counter(), time.process_time()
    reference_engine(protocol, cfg, workers=1)
    wall, cpu = time.perf_counter() - t, time.process_time() - c
    scale = count * rows / cfg.coverage()["plays"]
    return (f"{cfg.coverage()['plays']:,} plays in {wall:.1f} s, {cpu:.1f} s CPU, on 1 worker:"
            f" the whole set projected {human(scale * wall)} at this load, "
            f"{human(scale * cpu)} of CPU")


def bmc(protocol, set_name: str, plays: int, limit: float) -> str:
    from aamverify.collaborative.bounded import cpsat_engine
    from aamverify.collaborative.scale_out import timing_row

    count, rows, _ = set_plays(protocol, set_name, "file")
    cfg = timing_row(sample(protocol, set_name, plays, seed=2), 0)
    t, c = time.perf_counter(), time.process_time()
    res = cpsat_engine.check(protocol, cfg, limit, skip=("exclusivity", "legality"))
    wall, cpu = time.perf_counter() - t, time.process_time() - c
    n = cfg.coverage()["plays"]
    verdict = res.verdicts["termination"]
    bound = "at least " if verdict == Verdict.UNKNOWN else ""
    return (f"termination {verdict} on {n} plays of row 0 in {wall:.1f} s, {cpu:.1f} s CPU "
            f"({res.queries} queries): the whole {count * rows:,} plays projected "
            f"{bound}{human(wall / n * count * rows)} at this load, "
            f"{bound}{human(cpu / n * count * rows)} of CPU")


def induction(protocol, set_name: str, props: list[str], limit: float) -> list[str]:
    from aamverify.collaborative.induction.invariant import by_induction

    cfg = sample(protocol, set_name, 2)
    out = []
    for prop in props:
        res = by_induction("cpsat", protocol, cfg, limit, (prop,), whole_family=True)[prop]
        why = "" if res.verdict == Verdict.PROVED else f" ({res.detail[:120]})"
        out.append(f"{prop} {res.verdict} in {res.wall_s:.1f} s{why}")
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--radius", default="2,3")
    ap.add_argument("--aircraft", default="2,3,4,5,6")
    ap.add_argument("--model", default=str(ROOT / "models" / "collaborative-safe.toml"))
    ap.add_argument("--set", default="collab_u")
    ap.add_argument("--budget", type=int, default=MAX_PLAYS)
    ap.add_argument("--parts", default="explicit,reference,bmc,induction")
    ap.add_argument("--props", default="exclusivity,legality,no-stuck")
    ap.add_argument("--sample-plays", type=int, default=500_000)
    ap.add_argument("--bmc-plays", type=int, default=10)
    ap.add_argument("--bmc-limit", type=float, default=60.0)
    ap.add_argument("--induction-limit", type=float, default=300.0)
    args = ap.parse_args()
    parts = args.parts.split(",")
    print(f"{os.cpu_count()} cores; {load()}; {args.model} --set {args.set}", flush=True)
    for radius, n in itertools.product(map(int, args.radius.split(",")),
                                       map(int, args.aircraft.split(","))):
        p = load_protocol(args.model, radius=radius, aircraft=n)
        count, rows, _ = set_plays(p, args.set, "file")
        head = f"R={radius} N={n}"
        print(f"{head} {count:,} configurations x {rows:,} timings = {count * rows:,} plays; "
              f"{p.ticks.q} ticks per cell", flush=True)
        if "explicit" in parts:
            line = explicit(p, args.set, args.budget, args.sample_plays)
            print(f"{head} explicit   {line}; {load()}", flush=True)
        if "reference" in parts:
            print(f"{head} reference  {reference(p, args.set)}; {load()}", flush=True)
        if "bmc" in parts:
            print(f"{head} cpsat-bmc  {bmc(p, args.set, args.bmc_plays, args.bmc_limit)}; "
                  f"{load()}", flush=True)
        if "induction" in parts:
            for line in induction(p, args.set, args.props.split(","), args.induction_limit):
                print(f"{head} induction cpsat {line}; {load()}", flush=True)


if __name__ == "__main__":
    main()
