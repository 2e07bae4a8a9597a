"""``aamverify compile``: after it, the commands a user waits on compile nothing."""

from __future__ import annotations

import json
import os
import subprocess
import sys

import pytest

# each command run in one process after ``compile``: numba's compile events of aamverify's
# kernels (the event fires only on a cache miss)
_CHECK = """
import contextlib, io, json, sys
from numba.core import event
seen = []
class Seen(event.Listener):
    def on_start(self, ev):
        f = ev.data["dispatcher"].py_func
        seen.append(f.__module__ + "." + f.__qualname__)
    def on_end(self, ev):
        pass
event.register("numba:compile", Seen())
from aamverify.cli import main
out = sys.argv[1]
commands = [
    ["simulate", "daa", "--scenario", "5721", "--set", "daa_u1.00nmi"],
    ["simulate", "daa", "--scenario", "7", "--set", "daa_rec1.00nmi"],
    ["export", "--scenario", "5721", "--set", "daa_u1.00nmi", "--format", "json", "--out",
     out + "/replay.json"],
    ["campaign", "run", "--set", "daa_u1.00nmi", "--limit", "3", "--workers", "1", "--out",
     out + "/campaign"],
    ["simulate", "strategic", "--scenario", "3"],
]
report = {}
for argv in commands:
    with contextlib.redirect_stdout(io.StringIO()):
        code = main(argv)
    report[" ".join(argv[:2])] = [code, sorted({s for s in seen if s.startswith("aamverify")})]
    seen.clear()
print(json.dumps(report))
"""


@pytest.mark.slow
def test_after_compile_the_first_commands_compile_nothing(tmp_path):
    env = dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path / "numba"))
    done = subprocess.run([sys.executable, "-m", "aamverify", "compile", "--json"], env=env,
                          capture_output=True, text=True, check=False, timeout=1800)
    assert done.returncode == 0, done.stderr
    summary = json.loads(done.stdout)
    assert summary["cache"] == str(tmp_path / "numba")
    assert len(summary["parts"]) == 3
    done = subprocess.run([sys.executable, "-c", _CHECK, str(tmp_path)], env=env,
                          capture_output=True, text=True, check=False, timeout=600)
    assert done.returncode == 0, done.stderr
    report = json.loads(done.stdout)
    assert report and all(code == 0 and compiled == [] for code, compiled in report.values()), \
        report
