"""Falsifier benchmarks (issue 12's goals), each search from an empty database:

    python benchmarks/fuzz.py [--goal g066|g100|cells|all] [--seeds 0,1,2] [--workers K]

* ``g066``: time to find *and shrink* a ``daa_u0.66nmi`` HMD violation over the documented
  perturbation ranges (goal: <= 60 s on 2 cores); one search per seed, wall time and examples
  of each, and the median.
* ``g100``: a ``daa_u1.00nmi`` HMD below 0.66 nmi under *small* perturbations (delay <= 30 s,
  speed error <= 2 m/s, heading error <= 5 deg, position noise <= 30 m, velocity noise <= 1 m/s,
  wind <= 5 m/s, decision period 1 s) within 10 minutes (``--budget``), or the smallest margin
  reached.
* ``cells``: for ``strategic_u``, ``collab_u`` and ``collab_rec`` flown continuously, the
  smallest size of each perturbation (departure delay, airspeed error, initial heading error,
  wind, the decision period's distance from 1 s, and for ``collab_rec`` the intruder's
  appearance time's distance from 30 s; the others at their zero points) at which HMD falls
  below 0.66 nmi: a seeded Hypothesis search
  (``--cell-examples`` per search, targeting the margin, shrinking), then a bisection on the
  violating case's perturbation size, then a search below it, until one finds nothing
  (:func:`aamverify.falsify.threshold.threshold`). The crossing's delay for ``strategic_u`` is
  goal 6's "smallest departure delay at which Strategic plans lose 0.66 nmi". ``--cell-sets``
  and ``--cell-perturbations`` narrow it.
* ``coordination``: the falsification track's figures (ARCH-COMP style) for the coordination
  variants against the paper's DAA (``--models``, on ``--coord-set``): for each property
  (``timeout``, ``hmd``) and seed, a search over every documented DAA perturbation range (a
  recovery set's: its own vocabulary, the intruder's appearance and fewer regulars too), from
  an empty database, stopping at its first counterexample or after ``--coord-examples``
  examples; falsified runs out of the seeds, mean and median simulations to the first
  counterexample (counted to the end of the Hypothesis round of ``--round-size`` examples that
  found it).
"""

from __future__ import annotations

import argparse
import statistics
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from aamverify.falsify.search import search  # noqa: E402
from aamverify.falsify.strategies import parse_ranges  # noqa: E402
from aamverify.falsify.threshold import SIZED, sized_perturbations, threshold  # noqa: E402
from aamverify.flight.kinds import sets_of, setup_of  # noqa: E402
from aamverify.flight.perturbations import DAA  # noqa: E402
from aamverify.model import load_model  # noqa: E402

SMALL = ["delay_s=0:30", "speed_error_mps=-2:2", "heading_error_deg=-5:5",
         "position_noise_m=0:30", "velocity_noise_mps=0:1", "wind_speed_mps=0:5",
         "decision_period_s=1:1"]


def _one(model, set_name: str, ranges, seed: int, workers: int, budget_s: float) -> dict:
    with tempfile.TemporaryDirectory() as db:
        t0 = time.perf_counter()
        res = search(model, set_name, "hmd", ranges, budget_s=budget_s, seed=seed,
                     workers=workers, db_dir=db)
        wall = time.perf_counter() - t0
    shrunk = res.counterexamples[0] if res.counterexamples else None
    return {"seed": seed, "wall_s": wall, "examples": res.examples, "found": shrunk is not None,
            "shrunk_margin_m": shrunk.outcome.margins["hmd"] if shrunk else None,
            "shrunk_aircraft": len(shrunk.case.aircraft) if shrunk else None,
            "worst_margin_m": res.best.outcome.margins["hmd"] if res.best else None}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--goal", choices=("g066", "g100", "cells", "coordination", "all"),
                    default="g066")
    ap.add_argument("--models", default="models/paper.toml,models/coordination.toml",
                    help="coordination: the model files to search")
    ap.add_argument("--coord-set", default="daa_u1.00nmi")
    ap.add_argument("--coord-examples", type=int, default=400)
    ap.add_argument("--round-size", type=int, default=20)
    ap.add_argument("--cell-examples", type=int, default=1000, help="examples per search")
    ap.add_argument("--cell-sets", help="default: the model's cell sets")
    ap.add_argument("--cell-perturbations", default=",".join(SIZED))
    ap.add_argument("--seeds", default="0,1,2")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--budget", type=float, default=600.0, help="g100 budget, s")
    args = ap.parse_args()
    model = load_model(None)
    if args.cell_sets is None:
        args.cell_sets = ",".join(sets_of(model, ("cells",)))
    seeds = [int(s) for s in args.seeds.split(",")]
    if args.goal == "cells":
        return _cells(model, args, seeds)
    if args.goal == "coordination":
        return _coordination(args, seeds)
    # compile
    search(model, "daa_u0.66nmi", "hmd", parse_ranges([], DAA), examples=1, db_dir=None)
    if args.goal in ("g066", "all"):
        runs = [_one(model, "daa_u0.66nmi", parse_ranges([], DAA), s, args.workers, 120.0)
                for s in seeds]
        for r in runs:
            print(f"g066 seed {r['seed']}: found={r['found']} in {r['wall_s']:.1f} s, "
                  f"{r['examples']} examples; shrunk margin {r['shrunk_margin_m']}, "
                  f"{r['shrunk_aircraft']} aircraft; worst margin {r['worst_margin_m']}")
        print(f"g066 median wall time to a shrunk violation: "
              f"{statistics.median(r['wall_s'] for r in runs):.1f} s (goal <= 60 s)")
    if args.goal in ("g100", "all"):
        r = _one(model, "daa_u1.00nmi", parse_ranges(SMALL, DAA), seeds[0], args.workers,
                 args.budget)
        print(f"g100 seed {r['seed']}: found={r['found']} in {r['wall_s']:.1f} s, "
              f"{r['examples']} examples; shrunk margin {r['shrunk_margin_m']}; smallest "
              f"margin reached {r['worst_margin_m']} m")
    if args.goal == "all":
        _cells(model, args, seeds)
    return 0


def _cells(model, args, seeds: list[int]) -> int:
    for set_name in args.cell_sets.split(","):
        for name in args.cell_perturbations.split(","):
            if name not in sized_perturbations(setup_of(model, set_name)):
                continue  # the appearance time is collab_rec's only
            best = None
            for seed in seeds:
                t0, c0 = time.perf_counter(), time.process_time()
                r = threshold(model, set_name, name, "hmd", examples=args.cell_examples,
                              seed=seed)
                wall, cpu = time.perf_counter() - t0, time.process_time() - c0
                where = ("none within the range" if r.size is None else
                         f"fails at {r.size:.3f}, holds at {r.below:.3f} (scenario "
                         f"{r.case.scenario}, {r.case.values}, HMD margin {r.margin_at:.2f} m)")
                print(f"cells {set_name} {name} seed {seed}: {where}; {r.examples} examples, "
                      f"{r.searches} searches, {wall:.1f} s wall, {cpu:.1f} s CPU", flush=True)
                if r.size is not None and (best is None or r.size < best.size):
                    best = r
            print(f"cells {set_name} {name}: smallest crossing "
                  f"{'none' if best is None else f'{best.size:.3f}'} over seeds {seeds}",
                  flush=True)
    return 0


def _coordination(args, seeds: list[int]) -> int:
    for path in args.models.split(","):
        model = load_model(ROOT / path)
        vocab = setup_of(model, args.coord_set).vocabulary  # as `aamverify fuzz` reads it
        for prop in ("timeout", "hmd"):
            runs = []
            for seed in seeds:
                t0 = time.perf_counter()
                res = search(model, args.coord_set, prop, parse_ranges([], vocab),
                             examples=args.coord_examples, seed=seed, workers=1, db_dir=None,
                             round_size=args.round_size)
                found = bool(res.counterexamples)
                runs.append((found, res.examples))
                first = res.counterexamples[0].case.to_json() if found else None
                print(f"coordination {path} {prop} seed {seed}: "
                      f"{'falsified' if found else 'not falsified'} after {res.examples} "
                      f"examples, {time.perf_counter() - t0:.1f} s; {first}", flush=True)
            hits = [e for f, e in runs if f]
            stats = (f"mean {statistics.mean(hits):.1f}, median {statistics.median(hits):.1f}"
                     if hits else "none")
            print(f"coordination {path} {prop}: falsified {len(hits)}/{len(runs)} seeds; "
                  f"simulations to the first counterexample {stats} (budget "
                  f"{args.coord_examples} per seed)", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
