"""Where the closed loop's compiled time goes, per numba function, with ``perf``.

    perf record -F 499 -g -o perf.data python benchmarks/daa_profile.py [--set daa_u1.00nmi]
        [--sample 300] [--seed 0]
    python benchmarks/daa_profile.py --report perf.data

``perf`` cannot name numba's code by itself: the compiled functions live in memory that no
file describes. The first command compiles the kernels afresh (a new ``NUMBA_CACHE_DIR``: the
callees' dispatchers are then filled, so their names are known), writes ``perf``'s JIT symbol
map ``/tmp/perf-PID.map`` with the address of every aamverify function inside each compiled
library (a function inlined into its callers has no address and counts as its caller), then
flies ``--sample`` scenarios of the set through the campaign's row function. The second prints
each function's share of the samples taken in compiled code (the compile phase runs in LLVM's
libraries, not there). A map entry reaches the next mapped address, so a function numba did
not name would count as the one before it; their total is printed as "unmapped".
"""

from __future__ import annotations

import argparse
import os
import re
import subprocess
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))


def fly(set_name: str, sample: int, seed: int) -> None:
    os.environ["NUMBA_CACHE_DIR"] = tempfile.mkdtemp(prefix="numba-profile-")
    import numba
    import numpy as np

    from aamverify.flight.kinds import scenario_row, setup_of
    from aamverify.model import load_model

    setup = setup_of(load_model(None), set_name)
    ids = np.random.default_rng(seed).choice(setup.family.count, sample, replace=False)
    scenario_row(setup, int(ids[0]))  # compiles every kernel of the loop
    names: dict[str, str] = {}
    libraries = []
    for modname, mod in list(sys.modules.items()):
        if not modname.startswith("aamverify") or mod is None:
            continue
        for attr in dir(mod):
            f = getattr(mod, attr, None)
            if isinstance(f, numba.core.registry.CPUDispatcher):
                for cres in f.overloads.values():
                    names[cres.fndesc.llvm_func_name] = (f"{f.py_func.__module__}."
                                                         f"{f.py_func.__qualname__}")
                    libraries.append(cres.library)
    where: dict[int, str] = {}
    for library in libraries:
        for mangled, name in names.items():
            try:
                address = library.get_pointer_to_function(mangled)
            except Exception:  # noqa: BLE001 - not in this library
                address = 0
            if address:
                where.setdefault(address, name)
    order = sorted(where)
    with open(f"/tmp/perf-{os.getpid()}.map", "w") as fh:
        for k, address in enumerate(order):
            size = min(order[k + 1] - address if k + 1 < len(order) else 1 << 16, 1 << 20)
            fh.write(f"{address:x} {size:x} {where[address]}\n")
    start = time.process_time()
    for i in ids:
        scenario_row(setup, int(i))
    print(f"{set_name}: {sample} scenarios in {time.process_time() - start:.1f} CPU s; "
          f"{len(order)} compiled functions mapped for perf", file=sys.stderr)


def report(data: str) -> None:
    out = subprocess.run(["perf", "report", "-i", data, "--no-children", "--sort", "dso,sym",
                          "-g", "none", "--stdio"], capture_output=True, text=True, check=True)
    shares: dict[str, float] = {}
    for line in out.stdout.splitlines():
        m = re.match(r"\s*([\d.]+)%\s+\[JIT\][^\[]*\[\.\]\s+(\S+)", line)
        if m:
            name = m.group(2) if m.group(2).startswith("aamverify") else "unmapped"
            shares[name] = shares.get(name, 0.0) + float(m.group(1))
    total = sum(shares.values())
    if not total:
        raise SystemExit(f"{data}: no samples in compiled code (was it recorded with this "
                         f"script's first form?)")
    print(f"compiled code: {total:.1f} % of the recorded samples; per function:")
    for name, share in sorted(shares.items(), key=lambda kv: -kv[1]):
        if 100 * share / total >= 0.2:
            print(f"  {100 * share / total:5.1f} %  {name}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--set", default="daa_u1.00nmi")
    ap.add_argument("--sample", type=int, default=300)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--report", metavar="PERF.DATA")
    args = ap.parse_args()
    if args.report:
        report(args.report)
    else:
        fly(args.set, args.sample, args.seed)


if __name__ == "__main__":
    main()
