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
from collections.abc import Callable, Generator, Sequence
from contextlib import closing
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any, TypeVar

import numpy as np

from aamverify.errors import InputError
from aamverify.metrics import MetricParams, ScenarioMetrics, measure, metric_params
from aamverify.model import FT_M, NMI_M, Model
from aamverify.parallel import pool_map
from aamverify.scenarios import RecoveryFamily, UniformFamily, family_of
from aamverify.sim import FlightParams, Guidance, flight_params, simulate

if TYPE_CHECKING:
    from aamverify.collaborative.protocol import Protocol
    from aamverify.sim_rec import RecoveryRules

__all__ = [
    "COLUMNS",
    "CSV_NAME",
    "SUMMARY_NAME",
    "CELL_COLUMNS",
    "CampaignSetup",
    "campaign_setup",
    "daa_family",
    "fly_cell_scenario",
    "fly_rec_scenario",
    "REC_COLUMNS",
    "daa_setup",
    "dask_map",
    "daa_rec_setup",
    "campaign_manifest",
    "metrics_row",
    "run_batch",
    "run_stored",
    "summarise_columns",
    "run_campaign",
    "scenario_row",
    "select_ids",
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


COLUMNS = _columns(4) + ("chain",)
"""CSV columns for the paper's 4 aircraft (``v0_…`` to ``v3_…`` per aircraft), then the
timeout chain's kind (:mod:`aamverify.chains`)."""

CELL_COLUMNS = ("status", "track_error_m", "contract_excess_m")
"""Extra columns of the cell methods: the play's status (``ok``, or the Collaborative
violation, e.g. ``stuck``), the largest tracking error and contract excess (m)."""


REC_COLUMNS = ("regulars_deviated", "resumes_criterion1", "resumes_criterion2",
               "resumes_criterion3", "track_error_m")
"""Extra columns of the DAA recovery sets: how many regulars left their plans for DAA, how
many resumes each of the paper's three criteria chose (all aircraft), and the largest tracking
error (m) while on plan."""


@dataclass(frozen=True)
class CampaignSetup:
    """Everything a worker needs to simulate and measure a scenario of one set."""

    set_name: str
    dthr_nmi: float | None
    family: UniformFamily | RecoveryFamily
    flight: FlightParams
    metrics: MetricParams
    daa_params: np.ndarray | None
    guidance: Guidance
    method: str = "daa"  # "daa" | "strategic" | "collaborative"
    protocol: Protocol | None = None  # the Collaborative protocol file (collaborative only)
    rules: RecoveryRules | None = None  # the DAA recovery sets' loop (daa_rec only)

    @property
    def recovery(self) -> bool:
        """A DAA recovery set (regulars on strategic plans with DAA, a late intruder)."""
        return self.method == "daa" and isinstance(self.family, RecoveryFamily)

    @property
    def columns(self) -> tuple[str, ...]:
        base = _columns(self.family.n_aircraft)
        if self.recovery:
            return base + REC_COLUMNS + ("chain",)
        return base + (("chain",) if self.method == "daa" else CELL_COLUMNS + ("chain",))


def daa_family(model: Model, set_name: str) -> UniformFamily:
    """The scenario family of a ``daa_u*`` set; InputError naming the allowed sets otherwise."""
    spec = model.set(set_name)
    family = family_of(model, set_name)
    if spec.method != "daa" or not isinstance(family, UniformFamily):
        allowed = [n for n, s in model.sets.items() if s.method == "daa" and s.family == "uniform"]
        raise InputError(f"set {set_name!r} is a {spec.method} {spec.family} set: allowed DAA "
                         f"uniform sets ({', '.join(allowed)})")
    return family


def _dthr_of(model: Model, set_dthr: float | None, override: float | None,
             set_name: str) -> float:
    """The DTHR a DAA set flies: ``override`` (``--dthr-nmi``) or the set's own, checked
    against the model's variants."""
    if override is not None:
        return model.daa.check_dthr(override, "--dthr-nmi")
    if set_dthr is None:
        raise InputError(f"set {set_name!r} has no dthr_nmi: allowed a DAA set of the model "
                         "(its [sets.*] table names dthr_nmi)")
    return model.daa.check_dthr(set_dthr, "DTHR")


def daa_setup(model: Model, set_name: str, dthr_nmi: float | None = None,
              guidance: Guidance = Guidance.DAA) -> CampaignSetup:
    """The setup of a ``daa_u*`` set; ``dthr_nmi`` overrides the set's DTHR.

    ``Guidance.DIRECT`` flies the same scenarios without DAA (for tests of the plumbing).
    """
    spec = model.set(set_name)
    family = daa_family(model, set_name)
    dthr = _dthr_of(model, spec.dthr_nmi, dthr_nmi, set_name)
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


def daa_rec_setup(model: Model, set_name: str, dthr_nmi: float | None = None,
                  rules: RecoveryRules | None = None) -> CampaignSetup:
    """The setup of a ``daa_rec*`` set (:mod:`aamverify.sim_rec`); ``dthr_nmi`` overrides the
    set's DTHR, ``rules`` the recovery loop's choices (default: the paper's, with the
    intruder's appearance from ``[intruder] appear_time_s``)."""
    from aamverify.daa.kernels import params_array
    from aamverify.sim_rec import RecoveryRules

    spec = model.set(set_name)
    family = family_of(model, set_name)
    if spec.method != "daa" or not isinstance(family, RecoveryFamily):
        allowed = [n for n, s in model.sets.items() if s.method == "daa" and s.family != "uniform"]
        raise InputError(f"set {set_name!r} is a {spec.method} {spec.family} set: allowed DAA "
                         f"recovery sets ({', '.join(allowed)})")
    if family.rule != "opposite":
        raise InputError(f"set {set_name!r}: recovery rule {family.rule!r}: the DAA recovery "
                         "sets fly the 'opposite' rule only (their regulars' triples)")
    dthr = _dthr_of(model, spec.dthr_nmi, dthr_nmi, set_name)
    fp = flight_params(model)
    rules = rules or RecoveryRules(appear_time_s=model.intruder.appear_time_s)
    rules.check(fp)
    daa_p = params_array(model.daa, dthr, model.aircraft.ground_speed_mps,
                         model.aircraft.turn_rate_deg_s)
    return CampaignSetup(set_name, float(dthr), family, fp, metric_params(model, family.lattice),
                         daa_p, Guidance.DAA, "daa", rules=rules)


def fly_rec_scenario(setup: CampaignSetup, scenario_id: int):
    """``(scenario, flight, metrics)`` of a DAA recovery scenario: the regulars on their
    triple's proved plan, the intruder from its mission's centroids."""
    from aamverify.cell_guidance import recovery_schedules
    from aamverify.sim_rec import fly_recovery, measure_recovery

    fam = setup.family
    assert isinstance(fam, RecoveryFamily) and setup.rules is not None
    assert setup.daa_params is not None
    scenario = fam.unrank(scenario_id)
    lat = fam.lattice
    scheds = recovery_schedules(fam, scenario_id, lat.spacing / setup.flight.speed_mps)
    intruder = scenario.missions[-1]
    c = lat.centroids
    flight = fly_recovery(lat, scheds, (c[intruder.origin], c[intruder.destination]),
                          setup.flight, setup.daa_params, setup.rules)
    return scenario, flight, measure_recovery(flight, setup.metrics)


DEFAULT_PROTOCOL = "collaborative-safe.toml"


def campaign_setup(model: Model, set_name: str, dthr_nmi: float | None = None,
                   protocol_file: str | None = None) -> CampaignSetup:
    """The setup of any set of the model file: DAA uniform sets through the DAA kernel,
    ``strategic`` and ``collaborative`` sets through the cell guidance
    (:mod:`aamverify.cell_guidance`), DAA recovery sets through :mod:`aamverify.sim_rec`."""
    spec = model.set(set_name)
    if protocol_file is not None and spec.method != "collaborative":
        raise InputError(f"--protocol: set {set_name!r} flies no Collaborative protocol "
                         f"(method {spec.method}): allowed only with the collaborative sets")
    if spec.method == "daa":
        if spec.family != "uniform":
            return daa_rec_setup(model, set_name, dthr_nmi)
        return daa_setup(model, set_name, dthr_nmi)
    if dthr_nmi is not None:
        raise InputError(f"--dthr-nmi: set {set_name!r} flies no DAA: allowed only with the "
                         "DAA sets")
    family = family_of(model, set_name)
    fp = flight_params(model)
    mp = metric_params(model, family.lattice)
    if spec.method == "strategic":
        if not isinstance(family, UniformFamily):
            raise InputError(f"set {set_name!r}: strategic campaigns fly uniform sets only")
        return CampaignSetup(set_name, None, family, fp, mp, None, Guidance.DIRECT, "strategic")
    from aamverify.collaborative.protocol import load_protocol
    from aamverify.model import default_models_dir

    path = protocol_file or str(default_models_dir() / DEFAULT_PROTOCOL)
    protocol = load_protocol(path)
    if (protocol.model.source and model.source
            and Path(protocol.model.source).resolve() != Path(model.source).resolve()):
        raise InputError(f"--protocol {path}: builds on {protocol.model.source}, not on the "
                         f"model file {model.source}: allowed a protocol file of this model")
    return CampaignSetup(set_name, None, family, fp, mp, None, Guidance.DIRECT, "collaborative",
                         protocol)


def scenario_row(setup: CampaignSetup, scenario_id: int) -> tuple:
    """One metrics row (in ``setup.columns`` order) of one scenario of any method."""
    from aamverify.chains import classify_chain

    mp = setup.metrics
    if setup.recovery:
        scenario, flight, m = fly_rec_scenario(setup, scenario_id)
        res = flight.resumes.sum(axis=0)
        return metrics_row(scenario_id, scenario, m) + (
            int(flight.deviated.sum()), int(res[0]), int(res[1]), int(res[2]),
            flight.track_error_m,
            classify_chain(flight.trajectory, mp.excursion_radius_m, mp.centre))
    if setup.method == "daa":
        scenario, traj, m = simulate_scenario(setup, scenario_id)
        return metrics_row(scenario_id, scenario, m) + (
            classify_chain(traj, mp.excursion_radius_m, mp.centre),)
    scenario, status, flight, m, excess = fly_cell_scenario(setup, scenario_id)
    return metrics_row(scenario_id, scenario, m) + (
        status, flight.track_error_m, float(excess.max()),
        classify_chain(flight.trajectory, mp.excursion_radius_m, mp.centre))


def fly_cell_scenario(setup: CampaignSetup, scenario_id: int, schedules=None):
    """``(scenario, status, flight, metrics, contract excess per aircraft)`` of a cell-method
    scenario (``schedules`` overrides the method's, e.g. a play at another timing)."""
    from aamverify.sim_cells import contract_excess, fly_schedules, measure_flight

    scenario, status, own = cell_schedules(setup, scenario_id)
    flight = fly_schedules(setup.family.lattice, schedules or own, setup.flight)
    m = measure_flight(flight, setup.metrics)
    excess = contract_excess(setup.family.lattice, flight, setup.metrics.substeps)
    return scenario, status, flight, m, excess


def cell_schedules(setup: CampaignSetup, scenario_id: int):
    """``(scenario, status, schedules)`` of a cell-method scenario."""
    from aamverify import cell_guidance as cg

    fam = setup.family
    scenario = fam.unrank(scenario_id)
    if setup.method == "strategic":
        assert isinstance(fam, UniformFamily)
        plan = cg.strategic_plan(fam, scenario_id)
        return scenario, "ok", cg.strategic_schedules(plan, fam.lattice.spacing
                                                      / setup.flight.speed_mps)
    assert setup.protocol is not None
    play = cg.collaborative_play(setup.protocol, fam, scenario_id)
    return scenario, play.status, play.schedules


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


_R = TypeVar("_R")

# --- the worker pool -------------------------------------------------------------------------

_SETUP: CampaignSetup | None = None


def _init(setup: CampaignSetup) -> None:
    """Worker set-up (signals are :func:`aamverify.parallel.pool_map`'s business)."""
    global _SETUP
    _SETUP = setup


def _run_chunk(ids: Sequence[int]) -> list[tuple]:
    assert _SETUP is not None
    return [scenario_row(_SETUP, int(i)) for i in ids]


def run_batch(setup: CampaignSetup, ids: Sequence[int]) -> tuple[list[tuple], float]:
    """Rows of a batch of ids and the CPU seconds they took (any executor's task)."""
    cpu = time.process_time()
    rows = [scenario_row(setup, int(i)) for i in ids]
    return rows, time.process_time() - cpu


def _run_batch(ids: Sequence[int]) -> tuple[list[tuple], float]:
    assert _SETUP is not None
    return run_batch(_SETUP, ids)


#: ``(rows, cpu seconds)`` per finished batch; closed (``contextlib.closing``) to stop early.
Batches = Generator[tuple[list[tuple], float], None, None]


def iter_local(setup: CampaignSetup, ids: Sequence[int], workers: int = 1,
               chunk: int = CHUNK) -> Batches:
    """``(rows, cpu seconds)`` per chunk of ``ids`` over the forked worker pool, as chunks
    finish. Consume it under ``contextlib.closing``."""
    if len(ids):
        scenario_row(setup, int(ids[0]))  # compile before forking
    chunks = [list(ids[k:k + chunk]) for k in range(0, len(ids), chunk)]
    with closing(pool_map(_run_batch, chunks, workers, _init, (setup,), chunksize=1,
                          ordered=False)) as out:
        yield from out


DASK_CONNECT_TIMEOUT_S = 20.0


def check_worker_versions(versions: dict, local: str) -> None:
    """Every Dask worker must run this code version (else its rows could differ silently)."""
    if not versions:
        raise InputError("--scheduler: the Dask cluster has no workers: start some with "
                         "'dask worker ADDRESS'")
    other = {w: v for w, v in versions.items() if v != local}
    if other:
        w, v = sorted(other.items())[0]
        raise InputError(f"--scheduler: Dask worker {w} runs aamverify {v}, this run {local}: "
                         "allowed workers with the same code (pip install the same aamverify "
                         "on every machine)")


def iter_dask(setup: CampaignSetup, ids: Sequence[int], scheduler: Any,
              batch: int = 256) -> Batches:
    """``(rows, cpu seconds)`` per task of ``batch`` ids on a Dask distributed cluster (the
    scheduler at ``scheduler``, or a ``distributed.Client``), as tasks finish."""
    batches = [list(map(int, ids[k:k + batch])) for k in range(0, len(ids), batch)]
    yield from dask_map(run_batch, setup, batches, scheduler)


def dask_map(task: Callable[[Any, Any], _R], shared: Any, items: Sequence[Any],
             scheduler: Any) -> Generator[_R, None, None]:
    """``task(shared, item)`` for every item, one Dask task each on the cluster whose
    scheduler is at ``scheduler`` (or a ``distributed.Client``), yielded as tasks finish.
    ``shared`` is sent to every worker once; every worker must run this code version. The
    one executor of campaigns and of the collaborative engines' batched work."""
    try:
        from distributed import Client, as_completed
    except ImportError:
        raise InputError("--executor dask: the 'distributed' package is not installed: "
                         "pip install 'dask[distributed]'") from None
    own = not isinstance(scheduler, Client)
    try:
        client: Client = (Client(scheduler, timeout=DASK_CONNECT_TIMEOUT_S) if own
                          else scheduler)
    except (OSError, TimeoutError) as exc:
        raise InputError(f"--scheduler {scheduler}: cannot reach a Dask scheduler ({exc}): "
                         "allowed the address a running dask scheduler prints, e.g. "
                         "tcp://host:8786") from None
    try:
        from aamverify.campaign_store import code_version

        check_worker_versions(client.run(code_version), code_version())
        remote = client.scatter(shared, broadcast=True)
        futures = [client.submit(task, remote, item, pure=False) for item in items]
        for fut in as_completed(futures):
            yield fut.result()
            fut.release()
    finally:
        if own:
            client.close()


def run_campaign(setup: CampaignSetup, ids: Sequence[int], workers: int = 1,
                 progress: Callable[[int], object] | None = None) -> list[tuple]:
    """Metrics rows of the scenarios ``ids``, in the order given."""
    scenario_row(setup, int(ids[0]) if len(ids) else 0)  # compile before forking
    chunks = [list(ids[k:k + CHUNK]) for k in range(0, len(ids), CHUNK)]
    rows: list[tuple] = []
    with closing(pool_map(_run_chunk, chunks, workers, _init, (setup,), chunksize=1)) as out:
        for chunk_rows in out:
            rows.extend(chunk_rows)
            if progress is not None:
                progress(len(chunk_rows))
    return rows


def select_ids(count: int, limit: int | None = None, sample: int | None = None,
               seed: int = 0) -> tuple[list[int] | range, str]:
    """The scenario ids of a campaign and its coverage text: the first ``limit`` in id order,
    a uniform ``sample`` drawn with ``seed`` (in id order), or all ``count``."""
    import random

    if sample is not None:
        ids = sorted(random.Random(seed).sample(range(count), sample))
        return ids, f"random sample of {sample} of {count} (seed {seed})"
    first = range(count if limit is None else limit)
    return first, ("all scenarios" if len(first) == count
                   else f"first {len(first)} of {count} in id order")


# --- stored, resumable campaigns -------------------------------------------------------------

#: The contract tolerance the cell flights are held to (m): docs/sim.md, tests/test_sim_cells.py.
CONTRACT_TOLERANCE_M = 10.0


def campaign_manifest(model: Model, setup: CampaignSetup, ids: Sequence[int],
                      coverage: str) -> dict:
    """What identifies a campaign: a ``--resume`` must match it field for field."""
    from aamverify.campaign_store import code_version, file_sha256, ids_sha256, libraries

    proto = setup.protocol
    return {
        "set": setup.set_name,
        "method": setup.method,
        "guidance": _guidance_name(setup),
        "dthr_nmi": setup.dthr_nmi,
        "model_file": model.source,
        "model_sha256": file_sha256(model.source) if model.source else None,
        "protocol_file": proto.source if proto else None,
        "protocol_sha256": file_sha256(proto.source) if proto else None,
        "code_version": code_version(),
        "coverage": coverage,
        "scenarios": len(ids),
        "ids_sha256": ids_sha256(list(ids)),
        "columns": list(setup.columns),
        "libraries": libraries(),
    }


def _guidance_name(setup: CampaignSetup) -> str:
    if setup.method == "strategic":
        return "strategic plans flown cell to cell"
    if setup.method == "collaborative":
        name = setup.protocol.name if setup.protocol else "?"
        return f"collaborative ({name} protocol) flown cell to cell"
    if setup.recovery:
        r = setup.rules
        assert r is not None
        fail = ("" if math.isinf(r.central_failure_s)
                else f", central failure at {r.central_failure_s:g} s")
        return (f"daa recovery: strategic plans with DAA, intruder at {r.appear_time_s:g} s, "
                f"alerts obeyed {r.obey}{fail}")
    return "daa" if setup.guidance == Guidance.DAA else "direct (no DAA)"


def run_stored(setup: CampaignSetup, ids: Sequence[int], out_dir: str | os.PathLike,
               manifest: dict, resume: bool = False, fmt: str = "parquet",
               executor: str = "local", workers: int | None = 1, scheduler=None,
               batch: int | None = None, checkpoint_s: float = 10.0,
               progress: Callable[[int, int], Any] | None = None) -> tuple[dict, list[Path]]:
    """Run (or resume) a campaign into ``out_dir``: committed chunks at least every
    ``checkpoint_s`` seconds, then the final table and summary. On an interruption the
    committed chunks stay for ``--resume`` (or, when there are none, nothing is left)."""
    from aamverify.campaign_store import Store

    store = Store(out_dir, manifest, setup.columns, resume)
    start, cpu0 = time.perf_counter(), cpu_seconds()
    try:
        done = store.done_ids() if resume else set()
        if done:
            spot_check(setup, store, sorted(done))
        todo = [int(i) for i in ids if int(i) not in done]
        if executor == "dask":
            batches = iter_dask(setup, todo, scheduler, batch or 256)
        else:
            batches = iter_local(setup, todo, workers or 1, batch or CHUNK)
        pending: list[tuple] = []
        pending_cpu = 0.0
        last = time.monotonic()
        bar = progress(len(ids), len(ids) - len(todo)) if progress else None
        with closing(batches), (bar if bar is not None else _Null()) as b:
            for rows, cpu in batches:
                pending.extend(rows)
                pending_cpu += cpu
                if b is not None:
                    b.update(len(rows))
                if time.monotonic() - last >= checkpoint_s:
                    store.commit(pending, pending_cpu)
                    pending, pending_cpu, last = [], 0.0, time.monotonic()
        store.commit(pending, pending_cpu)
    except BaseException:
        store.abandon()
        raise
    table = store.final_table(ids)
    wall = time.perf_counter() - start
    local_cpu = cpu_seconds() - cpu0
    summary = summarise_columns(setup, _table_columns(table), wall, workers,
                                manifest["coverage"], store.committed_cpu_s())
    summary.update({
        "executor": executor, "scheduler": str(scheduler) if scheduler else None,
        "rows_this_run": len(todo), "rows_resumed": len(ids) - len(todo),
        "cpu_time_s_note": "CPU seconds of the simulations of every row (all runs, measured "
                           "in the workers)",
        "cpu_time_s_this_process_tree": round(local_cpu, 2),
        "model_sha256": manifest["model_sha256"], "code_version": manifest["code_version"],
        "load_average_1min_at_end": round(os.getloadavg()[0], 2),
        "scenarios_per_s": round(len(todo) / wall, 1) if wall > 0 else None,
    })
    written = store.write_final(table, summary, fmt)
    return summary, written


def spot_check(setup: CampaignSetup, store, done: Sequence[int]) -> None:
    """Fly the first, middle and last committed ids again and refuse the resume (nothing
    changed) if a row differs from the stored one: the rows of one campaign must come from
    one arithmetic, and another machine's libraries (or a broken cache) can change it."""
    from aamverify.campaign_store import SPOT_CHECKS, libraries, same_value, table_of

    picks = sorted({done[0], done[len(done) // 2], done[-1]})[:SPOT_CHECKS]
    stored = store.rows_of(picks)
    for sid in picks:
        fresh = table_of([scenario_row(setup, sid)], setup.columns).to_pylist()[0]
        diff = [c for c in setup.columns if not same_value(fresh[c], stored[sid][c])]
        if diff:
            c = diff[0]
            made = store.found_manifest.get("libraries") or "not recorded"
            raise InputError(
                f"--resume {store.dir}: scenario {sid} flies differently here than in the "
                f"committed rows ({len(diff)} column(s) differ; {c}: {fresh[c]!r} here, "
                f"{stored[sid][c]!r} stored): allowed resuming only where the committed rows "
                f"fly again bit for bit (libraries of the run: {made}; here: {libraries()}); "
                "nothing was changed")


class _Null:
    def __enter__(self) -> None:
        return None

    def __exit__(self, *exc: object) -> None:
        return None


def _table_columns(table) -> dict[str, np.ndarray]:
    out = {}
    for name in table.column_names:
        col = table.column(name)
        out[name] = (np.array(col.to_pylist(), dtype=object) if str(col.type) == "string"
                     else col.to_numpy().astype(float))
    return out


# --- summary and output ----------------------------------------------------------------------


def _col(rows: list[tuple], columns: tuple[str, ...], name: str) -> np.ndarray:
    k = columns.index(name)
    return np.array([r[k] for r in rows], dtype=float)


def summarise(setup: CampaignSetup, rows: list[tuple], wall_time_s: float | None = None,
              workers: int | None = None, coverage: str = "",
              cpu_time_s: float | None = None) -> dict:
    """The paper's Fig. 8–10 quantities over the rows (exact and sampled HMD side by side)."""
    cols = setup.columns
    columns = {name: (np.array([r[k] for r in rows], dtype=object)
                      if name in ("status", "chain") else _col(rows, cols, name))
               for k, name in enumerate(cols)}
    return summarise_columns(setup, columns, wall_time_s, workers, coverage, cpu_time_s)


def summarise_columns(setup: CampaignSetup, columns: dict[str, np.ndarray],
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
        "guidance": _guidance_name(setup),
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
        from aamverify.chains import CHAIN_KINDS

        kinds = col("chain").astype(str)
        out["timeout_chains"] = {k: int((kinds == k).sum()) for k in CHAIN_KINDS[1:]}
        out["timeout_chains"]["definitions"] = "aamverify/chains.py (paper Appendix A)"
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
    if setup.method != "daa":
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
