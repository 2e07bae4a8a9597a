"""A campaign's figures: the paper's Fig. 8–10 quantities over its rows (exact and sampled HMD
side by side, timeout chains, the recovery and cell methods' own), and its CSV and JSON files.

One function computes the figures of a set from its named columns (:func:`summarise_columns`):
the campaign's ``summary.json`` and the study's tables both read it.
"""

from __future__ import annotations

import csv
import json
import math
import os
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from aamverify.campaign.store import column_kind
from aamverify.flight.cells import CONTRACT_TOLERANCE_M
from aamverify.flight.chains import CHAIN_KINDS
from aamverify.flight.kinds import FlightSetup
from aamverify.model import FT_M, NMI_M

__all__ = ["CSV_NAME", "SUMMARY_NAME", "summarise", "summarise_columns", "table_columns",
           "write_outputs"]

CSV_NAME = "scenarios.csv"
SUMMARY_NAME = "summary.json"


def _col(rows: list[tuple], columns: tuple[str, ...], name: str) -> np.ndarray:
    k = columns.index(name)
    return np.array([r[k] for r in rows], dtype=float)


def summarise(setup: FlightSetup, rows: list[tuple], wall_time_s: float | None = None,
              workers: int | None = None, coverage: str = "",
              cpu_time_s: float | None = None) -> dict:
    """The paper's Fig. 8–10 quantities over the rows (exact and sampled HMD side by side)."""
    cols = setup.columns
    columns = {name: (np.array([r[k] for r in rows], dtype=object)
                      if column_kind(name) == "str" else _col(rows, cols, name))
               for k, name in enumerate(cols)}
    return summarise_columns(setup, columns, wall_time_s, workers, coverage, cpu_time_s)


def summarise_columns(setup: FlightSetup, columns: dict[str, np.ndarray],
                      wall_time_s: float | None = None, workers: int | None = None,
                      coverage: str = "", cpu_time_s: float | None = None) -> dict:
    """:func:`summarise` over named columns (numpy arrays, e.g. of a Parquet table)."""
    n = len(columns["scenario"])

    def col(name: str) -> np.ndarray:
        return columns[name]

    def rate(name: str) -> dict:
        c = int(col(name).sum())
        return {"count": c, "rate": c / n if n else math.nan}

    hmd, hmd_s = col("hmd_m"), col("hmd_sampled_m")
    mp = setup.metrics
    n_air = setup.family.n_aircraft
    flight = np.concatenate([col(f"v{i}_flight_time_s") for i in range(n_air)])
    out: dict[str, Any] = {
        "set": setup.set_name,
        "guidance": setup.flight_kind.describe(setup),
        "dthr_nmi": setup.dthr_nmi,
        "scenarios": n,
        "coverage": coverage,
        "hmd_mean_m": float(hmd.mean()),
        "hmd_min_m": float(hmd.min()),
        "hmd_mean_nmi": float(hmd.mean() / NMI_M),
        "hmd_min_nmi": float(hmd.min() / NMI_M),
        "hmd_min_scenario": int(col("scenario")[int(np.argmin(hmd))]),
        "hmd_sampled_mean_m": float(hmd_s.mean()),
        "hmd_sampled_min_m": float(hmd_s.min()),
        "hmd_violation": rate("hmd_violation"),
        "hmd_violation_sampled": rate("hmd_violation_sampled"),
        "excursion": rate("excursion"),
        "timeout": rate("timeout"),
        "scenarios_under_2000ft": int((hmd < mp.astm_m).sum()),
        "scenarios_under_500ft": int((hmd < mp.nmac_m).sum()),
        "pairs_under_2000ft": int(col("pairs_under_2000ft").sum()),
        "pairs_under_500ft": int(col("pairs_under_500ft").sum()),
        "extra_distance_mean_m": float(col("extra_mean_m").mean()),
        "extra_distance_std_mean_m": float(col("extra_std_m").mean()),
        "flight_time_mean_s": float(flight.mean()),
        "flight_time_max_s": float(flight.max()),
        "thresholds_m": {"hmd_violation": mp.hmd_violation_m, "astm_2000ft": 2000 * FT_M,
                         "nmac_500ft": 500 * FT_M, "excursion_radius": mp.excursion_radius_m},
        "exact_min_error_bound_m": (setup.flight.decision_period_s / mp.substeps) ** 2
        * setup.flight.speed_mps * setup.flight.turn_rate_rad_s / 4.0,
        "definitions": "docs/sim.md",
    }
    if "chain" in columns:
        kinds = col("chain").astype(str)
        out["timeout_chains"] = {k: int((kinds == k).sum()) for k in CHAIN_KINDS[1:]}
        out["timeout_chains"]["definitions"] = "aamverify/flight/chains.py (paper Appendix A)"
    if "regulars_deviated" in columns:
        dev = col("regulars_deviated")
        out["recovery"] = {
            "scenarios_with_a_deviation": int((dev > 0).sum()),
            "regulars_deviated": int(dev.sum()),
            "resumes": {f"criterion{k}": int(col(f"resumes_criterion{k}").sum())
                        for k in (1, 2, 3)},
            "track_error_max_m": float(col("track_error_m").max()),
            "definitions": "docs/sim.md, daa_rec choices",
        }
    if "status" in columns:
        status = col("status")
        names, counts = np.unique(status.astype(str), return_counts=True)
        excess = col("contract_excess_m")
        out["cells"] = {
            "status": {str(k): int(v) for k, v in zip(names, counts, strict=True)},
            "track_error_max_m": float(col("track_error_m").max()),
            "contract_excess_max_m": float(excess.max()),
            "contract_tolerance_m": CONTRACT_TOLERANCE_M,
            "scenarios_over_tolerance": int((excess > CONTRACT_TOLERANCE_M).sum()),
        }
        if setup.protocol is not None:
            out["cells"]["protocol_file"] = setup.protocol.source
    if "coord_mapped" in columns:
        mapped = col("coord_mapped").astype(bool)
        rules = [str(v).split(":", 1)[0] for v in col("coord_violation") if v]
        names, counts = np.unique(np.array(rules, dtype=str), return_counts=True)
        out["coordination"] = {
            "mapped": int(mapped.sum()),
            "not_mapped": int((~mapped).sum()),
            "mapped_rate": float(mapped.mean()) if n else math.nan,
            "first_assumption_broken": {str(k): int(v) for k, v in
                                        zip(names, counts, strict=True)},
            "holds_mean": float(col("coord_holds").mean()),
            "forced_mean": float(col("coord_forced").mean()),
            "reorders": int(col("coord_reorders").sum()),
            "definitions": "docs/coordination.md, The mapping",
        }
    if wall_time_s is not None:
        out["wall_time_s"] = round(wall_time_s, 2)
        out["scenarios_per_s"] = round(n / wall_time_s, 1) if wall_time_s > 0 else None
        out["workers"] = workers
    if cpu_time_s is not None:
        out["cpu_time_s"] = round(cpu_time_s, 2)
        out["scenarios_per_cpu_s"] = round(n / cpu_time_s, 1) if cpu_time_s > 0 else None
        out["load_average_1min_at_end"] = round(os.getloadavg()[0], 2)
    return out


def write_outputs(out_dir: str | os.PathLike, columns: Sequence[str], rows: list[tuple],
                  summary: dict) -> tuple[Path, Path]:
    """Write ``scenarios.csv`` and ``summary.json`` into ``out_dir``, whole or not at all:
    each goes to a ``.partial`` file first and is renamed into place only when complete."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    targets = (out / CSV_NAME, out / SUMMARY_NAME)
    partial = [t.with_name(t.name + ".partial") for t in targets]
    try:
        with open(partial[0], "w", newline="", encoding="utf-8") as fh:
            w = csv.writer(fh)
            w.writerow(columns)
            w.writerows(_fmt(r) for r in rows)
        partial[1].write_text(json.dumps(summary, indent=2) + "\n", encoding="utf-8")
        for p, t in zip(partial, targets, strict=True):
            os.replace(p, t)
    finally:
        for p in partial:
            p.unlink(missing_ok=True)
    return targets


def _fmt(row: tuple) -> list:
    """Floats to millimetre / millisecond resolution; inf and nan as ``inf`` and ``nan``."""
    return [(f"{round(v, 3) + 0.0:.3f}" if math.isfinite(v) else str(v))
            if isinstance(v, float) else v
            for v in row]


def table_columns(table: Any) -> dict[str, np.ndarray]:
    """A campaign table's columns as numpy arrays (strings as objects, the rest as floats)."""
    out = {}
    for name in table.column_names:
        col = table.column(name)
        out[name] = (np.array(col.to_pylist(), dtype=object) if str(col.type) == "string"
                     else col.to_numpy().astype(float))
    return out
