"""The first run after an install against a warm one: numba compiles every kernel a command
needs the first time, then loads them from its cache.

    PYTHONPATH=$PWD python benchmarks/cold_start.py [--repeats 3]

For each command (``simulate daa``, ``export --format json`` and ``campaign run --limit 10``
of a ``daa_u1.00nmi`` scenario) it runs the command with an empty numba cache
(``NUMBA_CACHE_DIR`` a new folder: what a fresh install or an edit of ``aamverify/daa`` or
``aamverify/flight`` meets), then again with that cache warm, and prints the medians of wall
and CPU time (the command's worker processes included) of ``--repeats`` such pairs, with the
goal of issue 27: the first run at most 30 s more than a warm one. Each repeat starts from its
own empty cache. The commands' outputs go to a temporary folder. Last, the set-up route of the
README: ``aamverify compile`` on an empty cache, then each command's first run after it.
"""

from __future__ import annotations

import argparse
import os
import resource
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
GOAL_EXTRA_S = 30.0
SCENARIO = "5721"


def commands(out: Path) -> dict[str, list[str]]:
    """The three waits of the issue, each as its ``aamverify`` arguments."""
    return {
        "simulate daa": ["simulate", "daa", "--scenario", SCENARIO, "--set", "daa_u1.00nmi"],
        "export --format json": ["export", "--scenario", SCENARIO, "--set", "daa_u1.00nmi",
                                 "--format", "json", "--out", str(out / "replay.json")],
        "campaign run --limit 10": ["campaign", "run", "--set", "daa_u1.00nmi", "--limit",
                                    "10", "--out", str(out / "campaign")],
    }


def timed(args: list[str], env: dict[str, str]) -> tuple[float, float]:
    """Wall and CPU seconds (children included) of one ``python -m aamverify`` call."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    start = time.perf_counter()
    done = subprocess.run([sys.executable, "-m", "aamverify", *args], env=env,
                          capture_output=True, text=True, check=False)
    wall = time.perf_counter() - start
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    if done.returncode != 0:
        raise SystemExit(f"aamverify {' '.join(args)} failed ({done.returncode}): "
                         f"{done.stderr.strip()[-500:]}")
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    return wall, cpu


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--repeats", type=int, default=3, help="cold/warm pairs (median)")
    args = ap.parse_args()
    env = dict(os.environ)
    env["PYTHONPATH"] = str(ROOT) + os.pathsep + env.get("PYTHONPATH", "")
    print(f"first run after install (empty numba cache) against a warm run; median of "
          f"{args.repeats}; {os.cpu_count()} cores; goal: first run <= warm + {GOAL_EXTRA_S:.0f} s")
    with tempfile.TemporaryDirectory() as tmp:
        for name in commands(Path(tmp)):
            cold, warm = [], []
            for r in range(args.repeats):
                run_env = dict(env, NUMBA_CACHE_DIR=str(Path(tmp) / f"numba-{name[:8]}-{r}"))
                out = Path(tmp) / f"out-{r}"
                out.mkdir(exist_ok=True)
                argv = commands(out)[name]
                cold.append(timed(argv, run_env))
                shutil.rmtree(out / "campaign", ignore_errors=True)
                warm.append(timed(argv, run_env))
            cw, cc = (statistics.median(c[i] for c in cold) for i in (0, 1))
            ww, wc = (statistics.median(w[i] for w in warm) for i in (0, 1))
            extra = cw - ww
            verdict = "met" if extra <= GOAL_EXTRA_S else "NOT met"
            print(f"  {name:24s} first run wall {cw:6.1f} s (CPU {cc:6.1f} s), warm wall "
                  f"{ww:5.1f} s (CPU {wc:5.1f} s): {extra:+.1f} s (goal <= +{GOAL_EXTRA_S:.0f} "
                  f"s: {verdict})")
        env_c = dict(env, NUMBA_CACHE_DIR=str(Path(tmp) / "numba-compile"))
        wall, cpu = timed(["compile"], env_c)
        print(f"  aamverify compile (empty cache) wall {wall:6.1f} s (CPU {cpu:6.1f} s); then the "
              f"first run of each command:")
        out = Path(tmp) / "out-compiled"
        out.mkdir()
        for name, argv in commands(out).items():
            w, c = timed(argv, env_c)
            print(f"    {name:24s} wall {w:5.1f} s (CPU {c:5.1f} s)")
    load = ", ".join(f"{x:.1f}" for x in os.getloadavg())
    print(f"  load average now: {load}")


if __name__ == "__main__":
    main()
