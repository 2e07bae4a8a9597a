"""What the repair costs: extra cells flown by the safe protocol against the faithful one.

    python reports/collaborative/compare_costs.py [--set collab_u|collab_rec]
        [--models A.toml B.toml] [--limit N]

Paired over the plays (configuration, timing) that both protocols complete (default: the
faithful file and the safe one; ``--models models/collaborative-safe.toml
models/collaborative-progress.toml`` for the progress variant's cost); also each over all its
completed plays (``--limit N``: only configurations 0, 7, 14, ... below 7N, a spread
sample). Prints the figures quoted in reports/collaborative/README.md.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT))

import numpy as np  # noqa: E402

from aamverify.collaborative import configs  # noqa: E402
from aamverify.collaborative.explicit import semantics as sem  # noqa: E402
from aamverify.collaborative.explicit.engine import explore  # noqa: E402
from aamverify.collaborative.protocol import load_protocol  # noqa: E402


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--set", default="collab_u")
    ap.add_argument("--models", nargs=2, default=[str(ROOT / "models" / "collaborative.toml"),
                                                  str(ROOT / "models" / "collaborative-safe.toml")])
    ap.add_argument("--limit", type=int, default=0)
    args = ap.parse_args()
    first, second = (load_protocol(m) for m in args.models)
    cfg = configs.build(first, args.set,
                        ids=np.arange(args.limit) * 7 if args.limit else None)
    n = cfg.missions.shape[1]
    runs = {p.name: explore(p, cfg.missions, cfg.attempts, cfg.is_intruder, cfg.ranks,
                            cfg.plans) for p in (first, second)}
    f, s = runs[first.name], runs[second.name]
    both = (f.status == sem.OK) & (s.status == sem.OK)
    print(f"{args.set}: {cfg.coverage()['plays']:,} plays; {first.name} completes "
          f"{int((f.status == sem.OK).sum()):,}, {second.name} "
          f"{int((s.status == sem.OK).sum()):,}")
    for name, r in runs.items():
        ok = r.status == sem.OK
        print(f"  {name:9} all its completed plays: mean extra cells per aircraft "
              f"{r.extra_cells[ok].mean() / n:.4f}, worst one aircraft {r.worst_cells[ok].max()}")
    for name, r in runs.items():
        print(f"  {name:9} on the {int(both.sum()):,} plays both complete: mean extra cells per "
              f"aircraft {r.extra_cells[both].mean() / n:.4f}, worst {r.worst_cells[both].max()}")
    diff = s.extra_cells[both].astype(int) - f.extra_cells[both].astype(int)
    print(f"  {second.name} - {first.name} per play (total extra cells): mean "
          f"{diff.mean():+.4f}, max {diff.max():+d}, min {diff.min():+d}; plays where "
          f"{second.name} flies more "
          f"{int((diff > 0).sum()):,}, fewer {int((diff < 0).sum()):,}")


if __name__ == "__main__":
    main()
