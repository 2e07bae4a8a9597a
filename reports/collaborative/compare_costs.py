"""What the repair costs: extra cells flown by the safe protocol against the faithful one.

    python reports/collaborative/compare_costs.py [--set collab_u|collab_rec]

Paired over the plays (configuration, timing) that the faithful protocol completes; also the
safe protocol over all its plays. Prints the figures quoted in reports/collaborative/README.md.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT))

from aamverify.collaborative import configs  # noqa: E402
from aamverify.collaborative.explicit import semantics as sem  # noqa: E402
from aamverify.collaborative.explicit.engine import explore  # noqa: E402
from aamverify.collaborative.protocol import load_protocol  # noqa: E402


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--set", default="collab_u")
    args = ap.parse_args()
    faithful = load_protocol(ROOT / "models" / "collaborative.toml")
    safe = load_protocol(ROOT / "models" / "collaborative-safe.toml")
    cfg = configs.build(faithful, args.set)
    n = cfg.missions.shape[1]
    runs = {p.name: explore(p, cfg.missions, cfg.attempts, cfg.is_intruder, cfg.ranks,
                            cfg.plans) for p in (faithful, safe)}
    f, s = runs["faithful"], runs["safe"]
    both = (f.status == sem.OK) & (s.status == sem.OK)
    print(f"{args.set}: {cfg.coverage()['plays']:,} plays; faithful completes "
          f"{int((f.status == sem.OK).sum()):,}, safe {int((s.status == sem.OK).sum()):,}")
    for name, r in runs.items():
        ok = r.status == sem.OK
        print(f"  {name:9} all its completed plays: mean extra cells per aircraft "
              f"{r.extra_cells[ok].mean() / n:.4f}, worst one aircraft {r.worst_cells[ok].max()}")
    for name, r in runs.items():
        print(f"  {name:9} on the {int(both.sum()):,} plays both complete: mean extra cells per "
              f"aircraft {r.extra_cells[both].mean() / n:.4f}, worst {r.worst_cells[both].max()}")
    diff = s.extra_cells[both].astype(int) - f.extra_cells[both].astype(int)
    print(f"  safe - faithful per play (total extra cells): mean {diff.mean():+.4f}, "
          f"max {diff.max():+d}, min {diff.min():+d}; plays where safe flies more "
          f"{int((diff > 0).sum()):,}, fewer {int((diff < 0).sum()):,}")


if __name__ == "__main__":
    main()
