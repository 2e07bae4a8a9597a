"""Where the test suite's time goes: runs pytest once (``--junitxml``) and prints the wall time
beside its goal and the time of every test file (the sum of its tests' calls, set-ups and
tear-downs), largest first, with the machine's load.

    python benchmarks/test_suite.py                  # the edit loop: -m "not slow"
    python benchmarks/test_suite.py --all            # everything CI runs
    python benchmarks/test_suite.py -- -n 2          # extra pytest arguments after --

Goals: the not-slow suite within 5 minutes, the whole suite within 30 minutes, on 2 cores.
"""

from __future__ import annotations

import argparse
import collections
import os
import subprocess
import sys
import tempfile
import time
import xml.etree.ElementTree as ET
from pathlib import Path

GOALS_S = {"not slow": 300.0, "all": 1800.0}


def per_file(junit: Path) -> dict[str, float]:
    """Seconds per test file from a JUnit XML report."""
    out: dict[str, float] = collections.defaultdict(float)
    for case in ET.parse(junit).getroot().iter("testcase"):
        cls = case.get("classname", "")
        path = cls.replace(".", "/") + ".py"
        # classname is module[.Class]: keep the module part that exists as a file
        while path.count("/") and not Path(path).exists():
            path = path.rsplit("/", 1)[0] + ".py"
        out[path] += float(case.get("time", 0.0))
    return dict(out)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--all", action="store_true", help="the whole suite, slow tests included")
    ap.add_argument("--top", type=int, default=25, help="files to list (default 25)")
    ap.add_argument("extra", nargs="*", help="more pytest arguments (after --)")
    args = ap.parse_args()
    which = "all" if args.all else "not slow"
    with tempfile.TemporaryDirectory() as d:
        junit = Path(d) / "junit.xml"
        cmd = [sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider",
               f"--junitxml={junit}", *([] if args.all else ["-m", "not slow"]), *args.extra]
        load0 = os.getloadavg()[0]
        start = time.perf_counter()
        done = subprocess.run(cmd)
        wall = time.perf_counter() - start
        files = per_file(junit) if junit.exists() else {}
    print(f"\n{which} suite: {wall:.0f} s wall (goal <= {GOALS_S[which]:.0f} s on 2 cores), "
          f"exit {done.returncode}; load {load0:.1f} at start, {os.getloadavg()[0]:.1f} at end; "
          f"{os.cpu_count()} cores; pytest {' '.join(cmd[3:])}")
    total = sum(files.values())
    print(f"per file (sum of test times {total:.0f} s; with -n the files overlap):")
    for path, s in sorted(files.items(), key=lambda kv: -kv[1])[:args.top]:
        print(f"  {s:8.1f} s  {100 * s / total if total else 0:5.1f} %  {path}")
    return done.returncode


if __name__ == "__main__":
    sys.exit(main())
