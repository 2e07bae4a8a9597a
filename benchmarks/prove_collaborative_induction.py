"""Wall time of the induction proofs of exclusivity and legality (four aircraft, every state
satisfying W: every configuration, real timing and priority order at once) per engine and
protocol file.

    python benchmarks/prove_collaborative_induction.py [--runs N] [--engines z3,cpsat]
        [--files collaborative-safe.toml,collaborative.toml] [--props exclusivity,legality,no-stuck]

``no-stuck`` runs with the sets' mission cells (the outer ring) and takes minutes per run.

Prints, per engine, file and property, the verdict and the median wall time over the runs.
"""

from __future__ import annotations

import argparse
import importlib
import os
import statistics

from aamverify.collaborative.protocol import load_protocol
from aamverify.model import default_models_dir

OUTER = tuple(range(7, 19))  # both sets' origin and destination cells


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--runs", type=int, default=3)
    ap.add_argument("--engines", default="z3,cpsat")
    ap.add_argument("--files", default="collaborative-safe.toml,collaborative.toml")
    ap.add_argument("--props", default="exclusivity,legality")
    args = ap.parse_args()
    print(f"induction benchmark on {os.cpu_count()} cores; load average "
          f"{os.getloadavg()[0]:.2f}")
    for engine in args.engines.split(","):
        try:
            mod = importlib.import_module(f"aamverify.collaborative.induction.{engine}_step")
        except ImportError as exc:
            print(f"{engine}: not available ({exc})")
            continue
        for name in args.files.split(","):
            protocol = load_protocol(default_models_dir() / name)
            for prop in args.props.split(","):
                kw = {"origins": OUTER, "dests": OUTER} if prop == "no-stuck" else {}
                runs = [mod.prove_step(protocol, prop, 4, 1800.0, **kw)
                        for _ in range(args.runs)]
                walls = [r.wall_s for r in runs]
                verdicts = sorted({str(r.verdict) for r in runs})
                print(f"{engine:6} {name:26} {prop:12} {'/'.join(verdicts):8} median "
                      f"{statistics.median(walls):6.1f} s  (runs: "
                      + ", ".join(f"{w:.1f}" for w in walls) + ")", flush=True)


if __name__ == "__main__":
    main()
