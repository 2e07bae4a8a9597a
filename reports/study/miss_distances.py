"""Where the study's miss distances differ from the paper's, in figures: for the cell methods,
the share of scenarios whose closest pair sits at the lattice's border-sharing distance and,
for collab_rec, whether the intruder is in the closest pair; for daa_u1.00nmi, whether its
closest encounters are timeouts (the paper's four below 0.66 nmi all are). Reads the
per-scenario rows of a study folder.

    python reports/study/miss_distances.py [DIR]      (DIR: reports/study)

A set's rows are ``DIR/<set>/scenarios.parquet`` or, before a resume has rebuilt that table,
the committed chunks ``DIR/<set>/chunks/part-*.parquet``.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

SETS = ("strategic_u", "collab_u", "collab_rec")
#: Two aircraft crossing the borders of a shared neighbour at once pass about 2,000 m apart
#: (the cell inradius twice); every closer-than-that HMD of a cell set is this one event.
BORDER_M = 2010.0
INTRUDER = 3
DAA = "daa_u1.00nmi"


def rows(folder: Path) -> pa.Table:
    table = folder / "scenarios.parquet"
    files = [table] if table.exists() else sorted((folder / "chunks").glob("part-*.parquet"))
    if not files:
        sys.exit(f"no rows in {folder}: expected scenarios.parquet or chunks/part-*.parquet")
    return pa.concat_tables(pq.read_table(f).replace_schema_metadata(None) for f in files)


def closest_pair_has(t: pa.Table, vehicle: int) -> np.ndarray:
    """Per scenario: does a closest pair (an aircraft whose CPA is the scenario's HMD, and the
    aircraft it was closest to) include ``vehicle``?"""
    hmd = t["hmd_m"].to_numpy()
    hit = np.zeros(len(hmd), bool)
    for i in range(4):
        at = t[f"v{i}_cpa_m"].to_numpy(zero_copy_only=False) == hmd
        other = t[f"v{i}_cpa_other"].to_numpy(zero_copy_only=False)
        hit |= at & ((i == vehicle) | (other == vehicle))
    return hit


def main(argv: list[str]) -> int:
    root = Path(argv[0]) if argv else Path(__file__).resolve().parent
    print(f"{'set':12} {'scenarios':>9} {'HMD mean':>9} {'at border':>9} "
          f"{'mean of the rest':>16}")
    for name in SETS:
        t = rows(root / name)
        hmd = t["hmd_m"].to_numpy()
        border = hmd < BORDER_M
        print(f"{name:12} {len(hmd):9,} {hmd.mean():9.1f} {100 * border.mean():8.1f}% "
              f"{hmd[~border].mean():16.1f}")
        if name == "collab_rec":
            v3 = closest_pair_has(t, INTRUDER)
            print(f"  closest pair includes the intruder V3: {100 * v3.mean():.1f} % of the "
                  f"scenarios (HMD mean {hmd[v3].mean():.1f} m; at border "
                  f"{100 * border[v3].mean():.1f} %); without it: HMD mean "
                  f"{hmd[~v3].mean():.1f} m, at border {100 * border[~v3].mean():.1f} %")
    t = rows(root / DAA)
    hmd, timeout = t["hmd_m"].to_numpy(), t["timeout"].to_numpy(zero_copy_only=False)
    order = np.argsort(hmd, kind="stable")
    print(f"{DAA}: timeouts {100 * timeout.mean():.1f} % of all scenarios; HMD min "
          f"{hmd[order[0]]:.1f} m")
    for k in (6, 10, 100, 1000):
        first = timeout[order[:k]]
        print(f"  the {k:4} smallest HMDs (up to {hmd[order[k - 1]]:.1f} m): "
              f"{int(first.sum()):3} timeouts ({100 * first.mean():.1f} %)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
