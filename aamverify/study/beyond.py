"""Beyond the paper: coordination campaigns beside the study's own sets (docs/coordination.md).

One table, one row per (set, method): the paper's unmodified DAA and the two cell methods from
the committed study, and each coordination campaign folder (``aamverify campaign run --model
models/coordination*.toml``) re-summarised from its rows: timeouts and their chains by kind,
excursions, HMD violations and minimum, NMAC, extra distance (mean, and equity: the mean across
scenarios of the spread across aircraft), CPU time, and for a coordinated campaign how many of
its flights map onto the abstraction. A campaign of a sample of a set (``--sample``, ``--ids``)
gets the study's rows of the same scenarios beside it, so that the two are compared scenario for
scenario, not against the whole set.
"""

from __future__ import annotations

import json
import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import pyarrow.compute as pc
import pyarrow.dataset as ds
import pyarrow.parquet as pq

from aamverify.campaign.store import MANIFEST, PARQUET_NAME
from aamverify.campaign.summary import summarise_columns, table_columns
from aamverify.errors import InputError
from aamverify.flight.kinds import setup_of
from aamverify.model import load_model

__all__ = ["beyond_rows", "beyond_table"]

_HEAD = ("set", "method", "scenarios", "timeouts", "chains linear / loop / other", "excursions",
         "HMD < 0.66 nmi", "HMD min (m)", "NMAC pairs", "extra mean (m)", "equity (m)",
         "CPU s", "flights mapped")


def _row(set_name: str, method: str, s: dict[str, Any]) -> dict[str, Any]:
    chains = s.get("timeout_chains") or {}
    coord = s.get("coordination")
    return {
        "set": set_name, "method": method, "scenarios": s["scenarios"],
        "coverage": s.get("coverage", ""),
        "timeouts": s["timeout"]["count"], "timeout_rate": s["timeout"]["rate"],
        "chains": [chains.get(k, 0) for k in ("linear", "loop", "other")],
        "excursions": s["excursion"]["count"], "excursion_rate": s["excursion"]["rate"],
        "hmd_violations": s["hmd_violation"]["count"], "hmd_min_m": s["hmd_min_m"],
        "nmac_pairs": s["pairs_under_500ft"],
        "extra_mean_m": s["extra_distance_mean_m"],
        "equity_m": s["extra_distance_std_mean_m"], "cpu_s": s.get("cpu_time_s"),
        "mapped": None if coord is None else [coord["mapped"], s["scenarios"]],
        "not_mapped_by": None if coord is None else coord["first_assumption_broken"],
    }


def beyond_rows(study_dir: str | Path, campaigns: Sequence[str | Path]) -> list[dict]:
    """The table's rows: per DAA set of the campaigns, the study's DAA row, then each
    campaign's; then the study's cell-method rows. InputError naming a folder that is not a
    finished campaign."""
    study = Path(study_dir)
    plan = json.loads((study / "study.json").read_text(encoding="utf-8"))
    runs: dict[str, list[tuple[str, dict, Any]]] = {}
    for folder in map(Path, campaigns):
        table = folder / PARQUET_NAME
        if not table.is_file():
            raise InputError(f"{folder}: no {PARQUET_NAME}: allowed a finished campaign folder")
        manifest = json.loads((folder / MANIFEST).read_text(encoding="utf-8"))
        model = load_model(manifest["model_file"])
        setup = setup_of(model, manifest["set"])
        cols = table_columns(pq.read_table(table))
        s = summarise_columns(setup, cols, coverage=manifest["coverage"],
                              cpu_time_s=_cpu(folder))
        runs.setdefault(manifest["set"], []).append((Path(manifest["model_file"]).name, s,
                                                     cols["scenario"]))
    rows = []
    sets = [s["name"] for s in plan["sets"] if s.get("ran")]
    for name in sets:
        summary = _study_summary(study, name)
        if summary["guidance"].startswith("daa"):
            rows.append(_row(name, "DAA (paper)", summary))
            shown: set[bytes] = set()
            for model_name, s, ids in runs.pop(name, []):
                if s["scenarios"] < summary["scenarios"] and ids.tobytes() not in shown:
                    shown.add(ids.tobytes())
                    rows.append(_row(name, "DAA (paper), the same scenarios",
                                     _study_subset(study, name, ids, s["coverage"])))
                rows.append(_row(name, f"DAA + {model_name}", s))
    if runs:
        raise InputError(f"campaigns of {', '.join(runs)}: allowed campaigns of the study's "
                         f"DAA sets ({', '.join(sets)})")
    for name in sets:
        summary = _study_summary(study, name)
        if "cells" in summary:
            rows.append(_row(name, summary["guidance"], summary))
    return rows


def _study_subset(study: Path, name: str, ids: Any, coverage: str) -> dict:
    """The study's summary of set ``name`` over the scenarios ``ids`` only (its committed
    rows)."""
    table = ds.dataset(study / name / "chunks", format="parquet").to_table(
        filter=pc.field("scenario").isin(ids.tolist()))
    if table.num_rows != len(ids):
        raise InputError(f"{study / name}: {table.num_rows} of the campaign's {len(ids)} "
                         "scenarios in the study's rows: allowed a study of the whole set")
    return summarise_columns(setup_of(load_model(None), name), table_columns(table),
                             coverage=coverage)


def _study_summary(study: Path, name: str) -> dict:
    return json.loads((study / name / "summary.json").read_text(encoding="utf-8"))


def _cpu(folder: Path) -> float | None:
    path = folder / "summary.json"
    if not path.is_file():
        return None
    return json.loads(path.read_text(encoding="utf-8")).get("cpu_time_s")


def beyond_table(rows: list[dict]) -> str:
    """The rows as a Markdown table."""
    def pct(count: int, rate: float) -> str:
        return f"{count:,} ({100 * rate:.2f} %)"

    lines = ["| " + " | ".join(_HEAD) + " |", "|" + " --- |" * len(_HEAD)]
    for r in rows:
        m = r["mapped"]
        mapped = "—" if m is None else f"{m[0]:,} of {m[1]:,} ({_share(m[0], m[1])})"
        cells = [r["set"], r["method"], f"{r['scenarios']:,}",
                 pct(r["timeouts"], r["timeout_rate"]),
                 " / ".join(f"{c:,}" for c in r["chains"]),
                 pct(r["excursions"], r["excursion_rate"]), f"{r['hmd_violations']:,}",
                 f"{r['hmd_min_m']:,.1f}", f"{r['nmac_pairs']:,}", f"{r['extra_mean_m']:,.0f}",
                 f"{r['equity_m']:,.0f}",
                 "—" if r["cpu_s"] is None else f"{r['cpu_s']:,.0f}", mapped]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def _share(k: int, n: int) -> str:
    """``k`` of ``n`` as a percentage that reads 100 only when it is (4 flights unmapped of
    373,680 are 99.998 %, not 100.0 %)."""
    if k == n:
        return "100 %"
    p = 100 * k / n
    text = f"{p:.1f}"
    return (f"{math.floor(p * 1000) / 1000:.3f}" if text == "100.0" else text) + " %"
