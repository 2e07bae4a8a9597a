"""``daa alerting`` against DaidalusAlerting on its own job: the 21 shared traffic files, each
with its set's ``paper-*`` configuration, in ONE ``aamverify daa alerting`` call.

DaidalusAlerting (DAIDALUS v2.0.4, C++) takes 3.3 s for those 21 runs (one process per file)
on this kind of machine; the goal is <= 1.1 s for the one call with numba's compiled-code cache
warm. Printed: the cold first run (an empty numba cache: everything compiled), then the median
of 3 warm runs, each as wall time and CPU time (user + system, the forked workers' included)
of the whole call, process start included, and the call's own time after its imports (its
``--json`` ``seconds``: the files read, the kernel loaded from numba's cache and run, the CSVs
written). The call uses every core (the command's default ``--workers``); the same median with
``--workers 1`` is printed beside it. The CSVs of every run are checked against DAIDALUS's
afterwards (not timed). Last, the CPU time of the same call (one worker) repeated inside one
process, kernels loaded: the work without the start-up (importing numba and loading the
compiled kernels from its cache).

    PYTHONPATH=$PWD python benchmarks/daa_alerting.py [--runs 3]

On a machine shared with other work the wall times are slower than the CPU times. The runs
may write Python's bytecode cache (``__pycache__``, as an installed package has it): an
environment with ``PYTHONDONTWRITEBYTECODE`` set would otherwise compile aamverify's own
modules from source on every run (about 0.05 s).
"""

from __future__ import annotations

import argparse
import gzip
import json
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
FILES = ROOT / "tests" / "data" / "daidalus" / "files"
GOAL_S = 1.1
DAIDALUS_S = 3.3


def _job() -> tuple[list[str], list[str], list[str]]:
    traffic = sorted((FILES / "traffic").glob("*.daa.gz"))
    names = [p.name[:-len(".daa.gz")] for p in traffic]
    confs = ["paper-1.00nmi" if n.startswith("u100") else "paper-0.66nmi" for n in names]
    answers = [str(FILES / "alerting" / f"{n}.{c}.csv.gz") for n, c in zip(names, confs,
                                                                             strict=True)]
    return [str(p) for p in traffic], confs, answers


def run_once(env: dict[str, str], out: str, workers: int | None = None) -> dict[str, float]:
    """One ``daa alerting`` call on the 21 files (CSVs written to ``out``, as DaidalusAlerting
    writes them): wall, CPU and the call's own seconds; then, untimed, the CSVs checked
    against DAIDALUS's."""
    from aamverify.daa.alerting_csv import compare_csv

    files, confs, answers = _job()
    cmd = [sys.executable, "-m", "aamverify", "daa", "alerting", *files, "--config", *confs,
           "--output", out, "--json", *(["--workers", str(workers)] if workers else [])]
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    start = time.perf_counter()
    proc = subprocess.run(cmd, env=env, capture_output=True, text=True, check=False)
    wall = time.perf_counter() - start
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    if proc.returncode != 0:
        raise SystemExit(f"daa alerting failed ({proc.returncode}): {proc.stderr.strip()}")
    summary = json.loads(proc.stdout)
    for path, answer in zip(files, answers, strict=True):
        name = Path(path).name[:-len(".daa.gz")]
        with gzip.open(answer, "rt") as f:
            exp = f.read().splitlines()
        got = (Path(out) / f"{name}.csv").read_text().splitlines()
        if not compare_csv(got, exp, name).all_ok:
            raise SystemExit(f"daa alerting no longer reproduces DAIDALUS's answer on {name}")
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    return {"wall_s": wall, "cpu_s": cpu, "in_call_s": float(summary["seconds"]),
            "files": summary["files"], "rows": summary["rows"]}


def in_process(out: str, runs: int) -> float:
    """Median CPU time of the same call made again in this process (numba imported and the
    kernels loaded by a first call): the work itself, without the fixed start-up."""
    import contextlib
    import io

    from aamverify.cli import main as cli

    files, confs, _ = _job()
    argv = ["daa", "alerting", *files, "--config", *confs, "--output", out, "--json",
            "--workers", "1"]
    times = []
    for _ in range(runs + 1):
        start = time.process_time()
        with contextlib.redirect_stdout(io.StringIO()):
            cli(argv)
        times.append(time.process_time() - start)
    return statistics.median(times[1:])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--runs", type=int, default=3, help="warm runs (median; default 3)")
    args = ap.parse_args()
    env = dict(os.environ)
    env["PYTHONPATH"] = str(ROOT) + os.pathsep + env.get("PYTHONPATH", "")
    env.pop("PYTHONDONTWRITEBYTECODE", None)
    with tempfile.TemporaryDirectory() as tmp:
        cold_env = dict(env, NUMBA_CACHE_DIR=str(Path(tmp) / "numba-cold"))
        cold = run_once(cold_env, str(Path(tmp) / "out"))
        warm = [run_once(cold_env, str(Path(tmp) / "out")) for _ in range(args.runs)]
        single = [run_once(cold_env, str(Path(tmp) / "out"), 1) for _ in range(args.runs)]
        again = in_process(str(Path(tmp) / "out"), args.runs)
    med = {k: statistics.median(w[k] for w in warm) for k in ("wall_s", "cpu_s", "in_call_s")}
    one = {k: statistics.median(w[k] for w in single) for k in ("wall_s", "cpu_s")}
    print(f"daa alerting: {cold['files']} DAIDALUS traffic files, {cold['rows']} rows, their "
          f"paper-* configurations, one call; every answer checked against DAIDALUS's")
    verdict = "met" if med["wall_s"] <= GOAL_S else (
        "met in CPU time only" if med["cpu_s"] <= GOAL_S else "NOT met")
    print(f"  cold first run (empty numba cache): wall {cold['wall_s']:.2f} s, "
          f"CPU {cold['cpu_s']:.2f} s")
    print(f"  warm, median of {args.runs}:              wall {med['wall_s']:.2f} s "
          f"(goal <= {GOAL_S} s: {verdict}), CPU {med['cpu_s']:.2f} s, in the call "
          f"{med['in_call_s']:.2f} s ({os.cpu_count()} cores)")
    print(f"  warm, median of {args.runs}, --workers 1:  wall {one['wall_s']:.2f} s, "
          f"CPU {one['cpu_s']:.2f} s")
    print(f"  DaidalusAlerting (C++), one process per file: {DAIDALUS_S} s")
    print(f"  the same call again in one process (kernels loaded), median CPU: {again:.2f} s")
    print(f"  load average now: {', '.join(f'{x:.1f}' for x in os.getloadavg())} on "
          f"{os.cpu_count()} cores")


if __name__ == "__main__":
    main()
