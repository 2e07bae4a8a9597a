"""Wall time of ``prove collaborative`` per engine and set, with the goals beside the figures
(2 cores): explicit <= 2 min over collab_u x its 75 timings; a two-engine PROVED of the safe
file on collab_u (the default engines, or ``--engine all``) <= 10 min.

    python benchmarks/prove_collaborative.py [--engine explicit|lockstep|z3|cpsat|default|all]
        [--repeats 3] [--model models/collaborative-safe.toml] [--sets collab_u,collab_rec]
        [--rows K] [--workers W]

``default`` and ``all`` run the prover as the command does (``default`` = explicit + lockstep,
``all`` = explicit, lockstep, z3, cpsat) and print its verdict under the rule, each engine's
wall time and the total. ``--rows K`` (lockstep only) times K evenly spaced timing rows and
projects the whole set from them (printed as a projection). Prints the median and every run,
and the load average before and after; the set-up (strategic plans of collab_rec's regulars,
numba compilation) is timed separately, once.
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import platform
import statistics
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from aamverify.collaborative import configs  # noqa: E402
from aamverify.collaborative.protocol import load_protocol  # noqa: E402

GOALS = {"explicit": 120.0, "default": 600.0, "all": 600.0}


def _engine(name: str, workers: int):
    if name == "explicit":
        from aamverify.collaborative.explicit.engine import explicit_engine

        return lambda protocol, cfg: explicit_engine(protocol, cfg)[0]
    if name == "lockstep":
        from aamverify.collaborative.lockstep.engine import lockstep_engine

        return lambda protocol, cfg: lockstep_engine(protocol, cfg, workers)
    if name in ("default", "all"):
        from aamverify.collaborative.prove import ALL, DEFAULT, prove

        engines = DEFAULT if name == "default" else ALL
        return lambda protocol, cfg: prove(protocol, cfg.set_name, engines, workers=workers)
    from aamverify.collaborative.prove import symbolic_engine  # induction, then bounded search

    return lambda protocol, cfg: symbolic_engine(name, protocol, cfg, no_stuck=True)


def _cpu() -> float:
    """CPU seconds of this process and of its children that have ended (the workers)."""
    t = os.times()
    return t.user + t.system + t.children_user + t.children_system


def _rows(cfg: configs.Configs, k: int) -> configs.Configs:
    """``k`` evenly spaced timing rows of ``cfg``."""
    pick = sorted({round(i * (cfg.attempts.shape[0] - 1) / max(1, k - 1)) for i in range(k)})
    return dataclasses.replace(cfg, attempts=cfg.attempts[pick],
                               timing_names=tuple(cfg.timing_names[i] for i in pick))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--engine", choices=("explicit", "lockstep", "z3", "cpsat", "default",
                                         "all"), default="explicit")
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--model", default=str(Path(__file__).resolve().parents[1] / "models"
                                           / "collaborative-safe.toml"))
    ap.add_argument("--sets", default="collab_u,collab_rec")
    ap.add_argument("--rows", type=int, default=None,
                    help="lockstep: time this many timing rows and project the set")
    ap.add_argument("--workers", type=int, default=os.cpu_count() or 1)
    args = ap.parse_args()
    protocol = load_protocol(args.model)
    run = _engine(args.engine, args.workers)
    print(f"machine: {platform.machine()}, {os.cpu_count()} cores, Python "
          f"{platform.python_version()}; protocol {protocol.name} ({args.model}); load average "
          f"{os.getloadavg()[0]:.2f}")
    for set_name in args.sets.split(","):
        t0 = time.perf_counter()
        full = configs.build(protocol, set_name)
        cfg = full if args.rows is None else _rows(full, args.rows)
        setup = time.perf_counter() - t0
        if args.engine in ("explicit", "default", "all"):  # compile outside the timed runs
            from aamverify.collaborative.explicit.engine import explore

            explore(protocol, cfg.missions[:10], cfg.attempts, cfg.is_intruder, cfg.ranks,
                    None if cfg.plans is None else cfg.plans[:10])
        times, cpus, verdict, walls = [], [], None, {}
        for _ in range(args.repeats):
            t, c = time.perf_counter(), _cpu()
            res = run(protocol, cfg)
            times.append(time.perf_counter() - t)
            cpus.append(_cpu() - c)
            verdict = res.verdict
            for r in getattr(res, "results", ()):
                walls.setdefault(r.engine, []).append(r.wall_s)
        cov, med = cfg.coverage(), statistics.median(times)
        scale = full.attempts.shape[0] / cfg.attempts.shape[0]
        goal = GOALS.get(args.engine)
        print(f"{args.engine:8} {set_name:10} {cov['plays']:>10,} plays "
              f"({cov['configurations']:,} configurations x {cov['timings']} timings): "
              f"median {med:7.1f} s over {len(times)} runs "
              f"({', '.join(f'{x:.1f}' for x in times)}), CPU {statistics.median(cpus):.1f} s "
              f"(with threads and finished workers); set-up {setup:.1f} s; {verdict}; load "
              f"{os.getloadavg()[0]:.2f}")
        if walls:
            print("         per engine (median wall): " + ", ".join(
                f"{e} {statistics.median(w):.1f} s" for e, w in walls.items()))
        if args.rows is not None:
            print(f"         PROJECTION from {cfg.attempts.shape[0]} of "
                  f"{full.attempts.shape[0]} timing rows: whole set about {med * scale:.0f} s")
        if goal is not None and set_name == "collab_u":
            whole = med * scale
            print(f"         goal: <= {goal:.0f} s on 2 cores; "
                  f"{'met' if whole <= goal else 'NOT met'} ({whole:.0f} s"
                  f"{', projected' if args.rows is not None else ''})")


if __name__ == "__main__":
    main()
