"""The CP-SAT inductive step of each protocol file, one line per property (and the CTI as JSON
with ``--cti``): the figures of ``reports/collaborative/README.md``.

    python benchmarks/induction_cpsat_step.py FILE... [--prop no-stuck] [--mission 7..18]
        [--aircraft 4] [--time-limit 60] [--cti] [--coarse] [--workers 1]

``--mission 7..18`` sets no-stuck's origin and destination cells (both sets use the outer ring).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from aamverify.collaborative.induction.cpsat_step import PROPS, prove_step  # noqa: E402
from aamverify.collaborative.protocol import load_protocol  # noqa: E402
from aamverify.errors import InputError  # noqa: E402


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python benchmarks/induction_cpsat_step.py")
    ap.add_argument("files", nargs="+")
    ap.add_argument("--aircraft", type=int, default=4)
    ap.add_argument("--time-limit", type=float, default=60.0)
    ap.add_argument("--cti", action="store_true", help="print each CTI as JSON")
    ap.add_argument("--prop", action="append", choices=PROPS)
    ap.add_argument("--mission", help="no-stuck's origin and destination cells, e.g. 7..18")
    ap.add_argument("--coarse", action="store_true", help="no-stuck with the coarse pick")
    ap.add_argument("--workers", type=int, default=1)
    args = ap.parse_args(argv)
    cells = None
    if args.mission:
        lo, _, hi = args.mission.partition("..")
        cells = tuple(range(int(lo), int(hi or lo) + 1))
    for path in args.files:
        try:
            protocol = load_protocol(path)
        except InputError as exc:
            print(f"{path}: {exc}")
            continue
        for prop in args.prop or PROPS:
            res = prove_step(protocol, prop, args.aircraft, args.time_limit,
                             workers=args.workers, origins=cells, dests=cells,
                             exact_modes=not args.coarse)
            why = res.cti["violation"] if res.cti else res.detail.rsplit(": ", 1)[-1]
            print(f"{path}  {prop:<11}  {res.verdict:<7}  {res.wall_s:6.2f} s  {why}", flush=True)
            if args.cti and res.cti:
                print(json.dumps(res.cti, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
