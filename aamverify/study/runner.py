"""The paper's whole study: plan which sets, run (or resume) each through the campaign engine
into ``DIR/<set>/``, and collect them into one frozen table of the paper's Fig. 8–11 figures.

A set the campaign engine cannot set up (e.g. a set not implemented yet) is kept in the table
as *not run*, with the engine's one-line reason, and the rest of the study goes on. Every
figure of the table is computed here from the sets' Parquet rows (not copied from their
summaries), so a reader can recompute each from ``DIR/<set>/scenarios.parquet``.
"""

from __future__ import annotations

import functools
import json
import os
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from types import MappingProxyType

import numpy as np
import pyarrow.parquet as pq

from aamverify.campaign.engine import campaign_manifest, run_stored, select_ids
from aamverify.campaign.store import MANIFEST, Store
from aamverify.campaign.summary import summarise_columns, table_columns
from aamverify.errors import InputError
from aamverify.execution.provenance import code_version, model_sha256
from aamverify.flight.kinds import FlightSetup, setup_of
from aamverify.model import FT_M, Model
from aamverify.scenarios import family_of

__all__ = [
    "STUDY_JSON",
    "SetResult",
    "Study",
    "StudyPlan",
    "collect_set",
    "not_run",
    "plan_study",
    "run_study",
    "study_dict",
    "write_study_json",
]

STUDY_JSON = "study.json"

SetupOf = Callable[[Model, str], "FlightSetup"]


@dataclass(frozen=True)
class StudyPlan:
    """Which sets, and which of their scenarios (all, or ``sample`` drawn with ``seed``)."""
    sets: tuple[str, ...]
    counts: tuple[int, ...]
    sample: int | None = None
    seed: int | None = None

    @property
    def sampled(self) -> bool:
        return self.sample is not None


@dataclass(frozen=True)
class SetResult:
    """One set's figures (``values``, by metric name), or why it was not run."""
    name: str
    method: str
    family: str
    in_paper: bool
    ran: bool
    total: int
    reason: str = ""
    scenarios: int = 0
    coverage: str = ""
    values: Mapping[str, float] = field(default_factory=lambda: MappingProxyType({}))
    chains: Mapping[str, int] = field(default_factory=lambda: MappingProxyType({}))
    wall_time_s: float = 0.0
    cpu_time_s: float = 0.0
    rows_resumed: int = 0
    code_version: str = ""
    model_sha256: str = ""
    hmd_m: np.ndarray = field(default_factory=lambda: np.zeros(0), compare=False, repr=False)

    def value(self, metric: str) -> float:
        """A figure by name (``total`` is the set's size); InputError for an unknown one."""
        if metric == "total":
            return float(self.total)
        try:
            return float(self.values[metric])
        except KeyError:
            raise InputError(f"set {self.name}: no figure {metric!r}: allowed "
                             f"{', '.join(sorted(self.values))}") from None


@dataclass(frozen=True)
class Study:
    """The study's table: one :class:`SetResult` per planned set, in the plan's order."""
    plan: StudyPlan
    results: tuple[SetResult, ...]
    model_file: str
    model_sha256: str
    code_version: str
    wall_time_s: float
    load_average: tuple[float, float, float]

    def by_name(self) -> dict[str, SetResult]:
        return {r.name: r for r in self.results}


def plan_study(model: Model, sets: Sequence[str] | None = None, sample: int | None = None,
               seed: int | None = None) -> StudyPlan:
    """The study's plan; InputError for an unknown or repeated set, ``--sample`` without
    ``--seed`` (or the reverse), or a sample larger than a planned set."""
    names = tuple(model.sets) if not sets else tuple(sets)
    allowed = ", ".join(model.sets)
    for name in names:
        if name not in model.sets:
            raise InputError(f"--sets: unknown set {name!r}: allowed {allowed}")
    if len(set(names)) != len(names):
        dup = next(n for n in names if names.count(n) > 1)
        raise InputError(f"--sets: {dup} is listed twice: allowed each set once")
    if (sample is None) != (seed is None):
        raise InputError("--sample and --seed go together: a sampled study names its seed so "
                         "that it can be rerun (e.g. --sample 2000 --seed 0)")
    counts = tuple(family_of(model, n).count for n in names)
    if sample is not None and not 1 <= sample <= min(counts):
        small = names[int(np.argmin(counts))]
        raise InputError(f"--sample {sample} is out of range: allowed 1..{min(counts)} (the "
                         f"size of {small})")
    return StudyPlan(names, counts, sample, seed)


def not_run(model: Model, name: str, total: int, reason: str) -> SetResult:
    """The table entry of a set the campaign engine could not set up."""
    spec = model.set(name)
    return SetResult(name, spec.method, spec.family, spec.paper_count is not None, False, total,
                     reason=reason)


def _setup(model: Model, name: str) -> FlightSetup:
    return setup_of(model, name)


def run_study(model: Model, plan: StudyPlan, out_dir: str | os.PathLike, workers: int = 1,
              resume: bool = False,
              progress: Callable[[str, int, int], object] | None = None,
              make_setup: SetupOf = _setup) -> Study:
    """Run (or, with ``resume``, continue) every set of ``plan`` into ``out_dir/<set>/`` and
    collect the table. Every folder is checked before any set runs: without ``resume`` a set
    folder holding a campaign is refused, with it a folder of another campaign is."""
    start = time.perf_counter()
    out = Path(out_dir)
    jobs = []
    results: dict[str, SetResult] = {}
    for name, count in zip(plan.sets, plan.counts, strict=True):
        try:
            setup = make_setup(model, name)
        except (InputError, NotImplementedError) as exc:
            results[name] = not_run(model, name, count, str(exc) or type(exc).__name__)
            continue
        ids, coverage = select_ids(count, sample=plan.sample,
                                   seed=plan.seed if plan.seed is not None else 0)
        jobs.append((name, setup, ids, campaign_manifest(model, setup, ids, coverage)))
    for name, setup, _ids, manifest in jobs:  # refuse before anything runs
        folder = out / name
        if (folder / MANIFEST).exists():
            if not resume:
                raise InputError(f"--out {out}: {name}/ holds a campaign already: allowed "
                                 "--resume to continue the study, or another folder")
            Store(folder, manifest, setup.columns, resume=True)
    for name, setup, ids, manifest in jobs:
        bar = functools.partial(progress, name) if progress is not None else None
        run_stored(setup, ids, out / name, manifest, resume=resume, workers=workers,
                   progress=bar)
        results[name] = collect_set(model, name, out / name)
    model_sha = model_sha256(model.source, model.base_source) if model.source else ""
    study = Study(plan, tuple(results[n] for n in plan.sets), str(model.source or ""),
                  model_sha, code_version(), round(time.perf_counter() - start, 2),
                  tuple(round(x, 2) for x in os.getloadavg()))  # type: ignore[arg-type]
    write_study_json(study, out / STUDY_JSON)
    return study


def collect_set(model: Model, name: str, folder: str | os.PathLike) -> SetResult:
    """A finished set's figures, computed from its ``scenarios.parquet`` (timings, coverage and
    versions from its ``summary.json``)."""
    folder = Path(folder)
    try:
        table = pq.read_table(folder / "scenarios.parquet")
        summary = json.loads((folder / "summary.json").read_text(encoding="utf-8"))
    except (OSError, json.JSONDecodeError) as exc:
        raise InputError(f"{folder}: cannot read the set's results ({exc}): allowed a folder "
                         "'campaign run' or 'study' finished") from None
    spec = model.set(name)
    col = table_columns(table)
    s = summarise_columns(setup_of(model, name), col)
    hmd = col["hmd_m"]
    viol, exc_, tout = (col[c].astype(bool) for c in ("hmd_violation", "excursion", "timeout"))
    under = hmd < model.daa.astm_m
    n = len(hmd)
    values = {k: s[k] for k in ("scenarios", "hmd_mean_m", "hmd_min_m", "hmd_mean_nmi",
                                "hmd_min_nmi", "hmd_min_scenario", "scenarios_under_2000ft",
                                "scenarios_under_500ft", "extra_distance_mean_m",
                                "extra_distance_std_mean_m")}
    values.update({k: s[k]["count"] for k in ("hmd_violation", "excursion", "timeout")})
    values.update({  # what the paper states beyond the campaign's summary
        "hmd_min_ft": s["hmd_min_m"] / FT_M,
        "unsafe": int((viol | exc_ | tout).sum()),
        "hmd_violation&timeout": int((viol & tout).sum()),
        "scenarios_under_2000ft&timeout": int((under & tout).sum()),
        "extra_std_across_scenarios_m": float(col["extra_mean_m"].std(ddof=1)) if n > 1 else 0.0,
        "hmd_violation_nmi": model.daa.hmd_violation_nmi,
        "excursion_radius_m": summary["thresholds_m"]["excursion_radius"],
        "timeout_s": model.simulation.timeout_s,
        "astm_ft": model.daa.astm_ft,
    })
    chains = {k: v for k, v in s.get("timeout_chains", {}).items()
              if k != "definitions" and v}
    return SetResult(
        name, spec.method, spec.family, spec.paper_count is not None, True,
        family_of(model, name).count, scenarios=n, coverage=summary.get("coverage", ""),
        values=MappingProxyType(values), chains=MappingProxyType(chains),
        wall_time_s=float(summary.get("wall_time_s") or 0.0),
        cpu_time_s=float(summary.get("cpu_time_s") or 0.0),
        rows_resumed=int(summary.get("rows_resumed") or 0),
        code_version=str(summary.get("code_version", "")),
        model_sha256=str(summary.get("model_sha256", "")), hmd_m=hmd)


def study_dict(study: Study) -> dict:
    """The study's table as plain JSON data (no per-scenario arrays)."""
    p = study.plan
    return {
        "plan": {"sets": list(p.sets), "sample": p.sample, "seed": p.seed},
        "model_file": study.model_file, "model_sha256": study.model_sha256,
        "code_version": study.code_version, "wall_time_s": study.wall_time_s,
        "load_average": list(study.load_average),
        "sets": [{"name": r.name, "method": r.method, "family": r.family,
                  "in_paper": r.in_paper, "ran": r.ran, "reason": r.reason,
                  "total": r.total, "scenarios": r.scenarios, "coverage": r.coverage,
                  "values": dict(r.values), "timeout_chains": dict(r.chains),
                  "wall_time_s": r.wall_time_s, "cpu_time_s": r.cpu_time_s,
                  "rows_resumed": r.rows_resumed, "code_version": r.code_version,
                  "model_sha256": r.model_sha256} for r in study.results],
    }


def write_study_json(study: Study, path: str | os.PathLike) -> Path:
    """``study.json``, written whole (temporary name, then rename)."""
    path = Path(path)
    tmp = path.with_name(path.name + ".partial")
    try:
        tmp.write_text(json.dumps(study_dict(study), indent=2) + "\n", encoding="utf-8")
        os.replace(tmp, path)
    except OSError as exc:
        raise InputError(f"--out {path.parent}: writing {path.name} failed ({exc.strerror}); "
                         "the sets' rows are kept, --resume rewrites it") from None
    finally:
        tmp.unlink(missing_ok=True)
    return path
