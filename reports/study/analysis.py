"""Where the study's figures differ from the paper's, and why its timeouts happen, in figures
read from the per-scenario rows of a study folder:

- the cell methods: the share of scenarios whose closest pair sits at the lattice's
  border-sharing distance and, for collab_rec, whether the intruder is in the closest pair;
- daa_u1.00nmi: whether its closest encounters are timeouts (the paper's four below 0.66 nmi
  all are);
- the DAA sets' timeout chains: how many have two unarrived aircraft bound for the same cell,
  the timeout rate with and without a shared destination, how far the linear ones fly out.

    python reports/study/analysis.py [DIR]      (DIR: reports/study)

A set's rows are ``DIR/<set>/scenarios.parquet`` or, before a resume has rebuilt that table,
the committed chunks ``DIR/<set>/chunks/part-*.parquet``.
"""

from __future__ import annotations

import sys
from functools import cache
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

CELL_SETS = ("strategic_u", "collab_u", "collab_rec")
DAA_SETS = ("daa_u0.66nmi", "daa_u1.00nmi", "daa_rec0.66nmi", "daa_rec1.00nmi")
AIRCRAFT = 4
#: Two aircraft crossing the borders of a shared neighbour at once pass about 2,000 m apart
#: (the cell inradius twice); every closer-than-that HMD of a cell set is this one event.
BORDER_M = 2010.0
INTRUDER = 3


@cache  # daa_u1.00nmi is read by two sections
def rows(folder: Path) -> pa.Table:
    table = folder / "scenarios.parquet"
    files = [table] if table.exists() else sorted((folder / "chunks").glob("part-*.parquet"))
    if not files:
        sys.exit(f"no rows in {folder}: expected scenarios.parquet or chunks/part-*.parquet")
    return pa.concat_tables(pq.read_table(f).replace_schema_metadata(None) for f in files)


def col(t: pa.Table, name: str) -> np.ndarray:
    return t[name].to_numpy(zero_copy_only=False)


def closest_pair_has(t: pa.Table, vehicle: int) -> np.ndarray:
    """Per scenario: does a closest pair (an aircraft whose CPA is the scenario's HMD, and the
    aircraft it was closest to) include ``vehicle``?"""
    hmd = col(t, "hmd_m")
    hit = np.zeros(len(hmd), bool)
    for i in range(AIRCRAFT):
        at = col(t, f"v{i}_cpa_m") == hmd
        hit |= at & ((i == vehicle) | (col(t, f"v{i}_cpa_other") == vehicle))
    return hit


def shared_destinations(t: pa.Table) -> tuple[np.ndarray, np.ndarray]:
    """Per scenario: do two aircraft share a destination; do two that have not arrived?"""
    dest = [col(t, f"v{i}_destination") for i in range(AIRCRAFT)]
    arrived = [col(t, f"v{i}_arrived") for i in range(AIRCRAFT)]
    shared = np.zeros(t.num_rows, bool)
    stranded = np.zeros(t.num_rows, bool)
    for i in range(AIRCRAFT):
        for j in range(i + 1, AIRCRAFT):
            same = dest[i] == dest[j]
            shared |= same
            stranded |= same & ~arrived[i] & ~arrived[j]
    return shared, stranded


def cell_sets(root: Path) -> None:
    print(f"{'set':12} {'scenarios':>9} {'HMD mean':>9} {'at border':>9} "
          f"{'mean of the rest':>16}")
    for name in CELL_SETS:
        t = rows(root / name)
        hmd = col(t, "hmd_m")
        border = hmd < BORDER_M
        print(f"{name:12} {len(hmd):9,} {hmd.mean():9.1f} {100 * border.mean():8.1f}% "
              f"{hmd[~border].mean():16.1f}")
        if name == "collab_rec":
            v3 = closest_pair_has(t, INTRUDER)
            print(f"  closest pair includes the intruder V3: {100 * v3.mean():.1f} % of the "
                  f"scenarios (HMD mean {hmd[v3].mean():.1f} m; at border "
                  f"{100 * border[v3].mean():.1f} %); without it: HMD mean "
                  f"{hmd[~v3].mean():.1f} m, at border {100 * border[~v3].mean():.1f} %; the "
                  f"intruder's CPA at least {col(t, 'v3_cpa_m').min():.1f} m")


def closest_encounters(root: Path, name: str = "daa_u1.00nmi") -> None:
    t = rows(root / name)
    hmd, timeout = col(t, "hmd_m"), col(t, "timeout")
    order = np.argsort(hmd, kind="stable")
    print(f"{name}: timeouts {100 * timeout.mean():.1f} % of all scenarios; HMD min "
          f"{hmd[order[0]]:.1f} m")
    for k in (6, 10, 100, 1000):
        first = timeout[order[:k]]
        print(f"  the {k:4} smallest HMDs (up to {hmd[order[k - 1]]:.1f} m): "
              f"{int(first.sum()):3} timeouts ({100 * first.mean():.1f} %)")


def timeouts(root: Path) -> None:
    print("timeout chains; 'same dest.': two unarrived aircraft bound for the same cell")
    for name in DAA_SETS:
        if not (root / name).is_dir():
            print(f"{name}: not in {root}")
            continue
        t = rows(root / name)
        chain, timeout = col(t, "chain"), col(t, "timeout")
        shared, stranded = shared_destinations(t)
        parts = []
        for kind in ("linear", "loop", "other"):
            m = chain == kind
            parts.append(f"{kind} {int(m.sum()):,} ({100 * stranded[m].mean():.1f} % same dest.)")
        linear = col(t, "max_radius_m")[chain == "linear"]
        print(f"{name}: {int(timeout.sum()):,} timeouts of {t.num_rows:,}: {', '.join(parts)}")
        print(f"  timeout rate {100 * timeout[shared].mean():.2f} % of the "
              f"{100 * shared.mean():.1f} % of scenarios where two aircraft share a "
              f"destination, {100 * timeout[~shared].mean():.2f} % of the others; linear "
              f"chains fly out to a median {np.median(linear):,.0f} m from the centre "
              f"(quartiles {np.percentile(linear, 25):,.0f} / {np.percentile(linear, 75):,.0f})")


def main(argv: list[str]) -> int:
    root = Path(argv[0]) if argv else Path(__file__).resolve().parent
    cell_sets(root)
    closest_encounters(root)
    timeouts(root)
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
