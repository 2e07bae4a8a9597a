"""Wall time of ``prove collaborative`` per engine and set (targets on 2 cores: explicit
<= 2 min over collab_u x its 75 timings; Z3 and CP-SAT all-configuration proofs <= 10 min).

    python benchmarks/prove_collaborative.py [--engine explicit|z3|cpsat] [--repeats 3]
        [--model models/collaborative-safe.toml]

Prints the median and every run; the set-up (strategic plans of collab_rec's regulars,
numba compilation) is timed separately, once.
"""

from __future__ import annotations

import argparse
import os
import platform
import statistics
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from aamverify.collaborative import configs  # noqa: E402
from aamverify.collaborative.protocol import load_protocol  # noqa: E402


def _engine(name: str):
    if name == "explicit":
        from aamverify.collaborative.explicit.engine import explicit_engine

        return lambda protocol, cfg: explicit_engine(protocol, cfg)[0]
    from aamverify.collaborative.prove import symbolic_engine  # induction, then bounded search

    return lambda protocol, cfg: symbolic_engine(name, protocol, cfg)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--engine", choices=("explicit", "z3", "cpsat"), default="explicit")
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--model", default=str(Path(__file__).resolve().parents[1] / "models"
                                           / "collaborative-safe.toml"))
    ap.add_argument("--sets", default="collab_u,collab_rec")
    args = ap.parse_args()
    protocol = load_protocol(args.model)
    run = _engine(args.engine)
    print(f"machine: {platform.machine()}, {os.cpu_count()} cores, Python "
          f"{platform.python_version()}; protocol {protocol.name} ({args.model}); load average "
          f"{os.getloadavg()[0]:.2f}")
    for set_name in args.sets.split(","):
        t0 = time.perf_counter()
        cfg = configs.build(protocol, set_name)
        setup = time.perf_counter() - t0
        if args.engine == "explicit":  # compile outside the timed runs
            from aamverify.collaborative.explicit.engine import explore

            explore(protocol, cfg.missions[:10], cfg.attempts, cfg.is_intruder, cfg.ranks,
                    None if cfg.plans is None else cfg.plans[:10])
        times, cpus, verdict = [], [], None
        for _ in range(args.repeats):
            t, c = time.perf_counter(), time.process_time()
            res = run(protocol, cfg)
            times.append(time.perf_counter() - t)
            cpus.append(time.process_time() - c)
            verdict = res.verdict
        cov = cfg.coverage()
        print(f"{args.engine:8} {set_name:10} {cov['plays']:>10,} plays "
              f"({cov['configurations']:,} configurations x {cov['timings']} timings): "
              f"median {statistics.median(times):7.1f} s over {len(times)} runs "
              f"({', '.join(f'{x:.1f}' for x in times)}), CPU {statistics.median(cpus):.1f} s (all "
              f"threads); set-up {setup:.1f} s; {verdict}; load "
              f"{os.getloadavg()[0]:.2f}")


if __name__ == "__main__":
    main()
