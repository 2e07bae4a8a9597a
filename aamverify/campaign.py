"""Batch runs: simulate every scenario of a DAA set, one metrics row each, and the paper's
Fig. 8–10 summary over them.

Rows are plain tuples in :data:`COLUMNS` order (units in the names; booleans as 0/1), so the CSV
reads with the ``csv`` module or ``pandas.read_csv`` alike. Scenarios fan out over forked worker
processes in chunks; the numba kernels are compiled once in the parent before the fork, so
workers inherit them. Output is written whole or not at all (:func:`write_outputs`).
"""

from __future__ import annotations

import csv
import math
import os
import resource
import time
from collections.abc import Callable, Sequence
from contextlib import closing
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from aamverify.errors import InputError
from aamverify.metrics import MetricParams, ScenarioMetrics, measure, metric_params
from aamverify.model import FT_M, NMI_M, Model
from aamverify.parallel import pool_map
from aamverify.scenarios import UniformFamily, family_of
from aamverify.sim import FlightParams, Guidance, flight_params, simulate

__all__ = [
    "COLUMNS",
    "CSV_NAME",
    "SUMMARY_NAME",
    "CampaignSetup",
    "daa_family",
    "daa_setup",
    "metrics_row",
    "run_campaign",
    "simulate_scenario",
    "summarise",
    "write_outputs",
]

CSV_NAME = "scenarios.csv"
SUMMARY_NAME = "summary.json"
CHUNK = 32


def _columns(n: int) -> tuple[str, ...]:
    head = ("scenario", "hmd_m", "hmd_time_s", "hmd_sampled_m", "hmd_violation",
            "hmd_violation_sampled", "pairs_under_2000ft", "pairs_under_500ft", "max_radius_m",
            "excursion", "timeout", "n_arrived", "last_end_s", "extra_mean_m", "extra_std_m")
    per = ("origin", "destination", "arrived", "flight_time_s", "extra_m", "cpa_m", "cpa_time_s",
           "cpa_other")
    return head + tuple(f"v{i}_{p}" for i in range(n) for p in per)


COLUMNS = _columns(4)
"""CSV columns for the paper's 4 aircraft (``v0_…`` to ``v3_…`` per aircraft)."""


@dataclass(frozen=True)
class CampaignSetup:
    """Everything a worker needs to simulate and measure a scenario of one set."""

    set_name: str
    dthr_nmi: float
    family: UniformFamily
    flight: FlightParams
    metrics: MetricParams
    daa_params: np.ndarray | None
    guidance: Guidance

    @property
    def columns(self) -> tuple[str, ...]:
        return _columns(self.family.n_aircraft)


def daa_family(model: Model, set_name: str) -> UniformFamily:
    """The scenario family of a ``daa_u*`` set; InputError naming the allowed sets otherwise."""
    spec = model.set(set_name)
    family = family_of(model, set_name)
    if spec.method != "daa" or not isinstance(family, UniformFamily):
        allowed = [n for n, s in model.sets.items() if s.method == "daa" and s.family == "uniform"]
        raise InputError(f"set {set_name!r} is a {spec.method} {spec.family} set: allowed DAA "
                         f"uniform sets ({', '.join(allowed)})")
    return family


def daa_setup(model: Model, set_name: str, dthr_nmi: float | None = None,
              guidance: Guidance = Guidance.DAA) -> CampaignSetup:
    """The setup of a ``daa_u*`` set; ``dthr_nmi`` overrides the set's DTHR.

    ``Guidance.DIRECT`` flies the same scenarios without DAA (for tests of the plumbing).
    """
    spec = model.set(set_name)
    family = daa_family(model, set_name)
    dthr = spec.dthr_nmi if dthr_nmi is None else dthr_nmi
    dthr = model.daa.check_dthr(dthr, "DTHR" if dthr_nmi is None else "--dthr-nmi")
    fp = flight_params(model)
    mp = metric_params(model, family.lattice)
    daa_p = None
    if guidance == Guidance.DAA:
        from aamverify.daa.kernels import params_array

        daa_p = params_array(model.daa, dthr, model.aircraft.ground_speed_mps,
                             model.aircraft.turn_rate_deg_s)
    return CampaignSetup(set_name, float(dthr), family, fp, mp, daa_p, guidance)


def simulate_scenario(setup: CampaignSetup, scenario_id: int):
    """``(scenario, trajectory, metrics)`` of one scenario id."""
    fam = setup.family
    scenario = fam.unrank(scenario_id)
    c = fam.lattice.centroids
    traj = simulate(c[list(scenario.origins)], c[list(scenario.destinations)], setup.flight,
                    setup.guidance, setup.daa_params)
    return scenario, traj, measure(traj, setup.metrics)


def metrics_row(scenario_id: int, scenario, m: ScenarioMetrics) -> tuple:
    """One CSV row (in :func:`_columns` order) of a scenario's metrics."""
    row: list = [scenario_id, m.hmd_m, m.hmd_time_s, m.hmd_sampled_m, int(m.hmd_violation),
                 int(m.hmd_violation_sampled), m.pairs_under_astm, m.pairs_under_nmac,
                 m.max_radius_m, int(m.excursion), int(m.timeout), int(m.arrived.sum()),
                 float(m.flight_time_s.max()), m.extra_mean_m, m.extra_std_m]
    for i, mission in enumerate(scenario.missions):
        c = m.cpa[i]
        row += [mission.origin, mission.destination, int(m.arrived[i]),
                float(m.flight_time_s[i]), float(m.extra_m[i]), c.distance_m, c.time_s, c.other]
    return tuple(row)


# --- the worker pool -------------------------------------------------------------------------

_SETUP: CampaignSetup | None = None


def _init(setup: CampaignSetup) -> None:
    """Worker set-up (signals are :func:`aamverify.parallel.pool_map`'s business)."""
    global _SETUP
    _SETUP = setup


def _run_chunk(ids: Sequence[int]) -> list[tuple]:
    assert _SETUP is not None
    out = []
    for i in ids:
        scenario, _, m = simulate_scenario(_SETUP, int(i))
        out.append(metrics_row(int(i), scenario, m))
    return out


def run_campaign(setup: CampaignSetup, ids: Sequence[int], workers: int = 1,
                 progress: Callable[[int], object] | None = None) -> list[tuple]:
    """Metrics rows of the scenarios ``ids``, in the order given."""
    simulate_scenario(setup, int(ids[0]) if len(ids) else 0)  # compile before forking
    chunks = [list(ids[k:k + CHUNK]) for k in range(0, len(ids), CHUNK)]
    rows: list[tuple] = []
    with closing(pool_map(_run_chunk, chunks, workers, _init, (setup,), chunksize=1)) as out:
        for chunk_rows in out:
            rows.extend(chunk_rows)
            if progress is not None:
                progress(len(chunk_rows))
    return rows


# --- summary and output ----------------------------------------------------------------------


def _col(rows: list[tuple], columns: tuple[str, ...], name: str) -> np.ndarray:
    k = columns.index(name)
    return np.array([r[k] for r in rows], dtype=float)


def summarise(setup: CampaignSetup, rows: list[tuple], wall_time_s: float | None = None,
              workers: int | None = None, coverage: str = "",
              cpu_time_s: float | None = None) -> dict:
    """The paper's Fig. 8–10 quantities over the rows (exact and sampled HMD side by side)."""
    cols = setup.columns
    n = len(rows)

    def col(name: str) -> np.ndarray:
        return _col(rows, cols, name)

    def rate(name: str) -> dict:
        c = int(col(name).sum())
        return {"count": c, "rate": c / n if n else math.nan}

    hmd, hmd_s = col("hmd_m"), col("hmd_sampled_m")
    mp = setup.metrics
    out = {
        "set": setup.set_name,
        "guidance": "daa" if setup.guidance == Guidance.DAA else "direct (no DAA)",
        "dthr_nmi": setup.dthr_nmi,
        "scenarios": n,
        "coverage": coverage,
        "hmd_mean_m": float(hmd.mean()),
        "hmd_min_m": float(hmd.min()),
        "hmd_mean_nmi": float(hmd.mean() / NMI_M),
        "hmd_min_nmi": float(hmd.min() / NMI_M),
        "hmd_min_scenario": int(rows[int(np.argmin(hmd))][0]),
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
        "thresholds_m": {"hmd_violation": mp.hmd_violation_m, "astm_2000ft": 2000 * FT_M,
                         "nmac_500ft": 500 * FT_M, "excursion_radius": mp.excursion_radius_m},
        "exact_min_error_bound_m": (setup.flight.decision_period_s / mp.substeps) ** 2
        * setup.flight.speed_mps * setup.flight.turn_rate_rad_s / 4.0,
        "definitions": "docs/sim.md",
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
    import json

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


def cpu_seconds() -> float:
    """CPU time (user + system) of this process and of its reaped children, such as finished
    pool workers: unlike wall time it does not depend on what else the machine is running."""
    own = resource.getrusage(resource.RUSAGE_SELF)
    kids = resource.getrusage(resource.RUSAGE_CHILDREN)
    return own.ru_utime + own.ru_stime + kids.ru_utime + kids.ru_stime


def timed(fn: Callable[[], list[tuple]]) -> tuple[list[tuple], float, float]:
    """``(fn(), wall seconds, CPU seconds)``."""
    start, cpu = time.perf_counter(), cpu_seconds()
    rows = fn()
    return rows, time.perf_counter() - start, cpu_seconds() - cpu
