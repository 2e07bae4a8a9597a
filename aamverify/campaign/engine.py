"""Campaigns: fly every scenario of a set (or a sample, or a list of ids), one row each, over
the local worker pool or a Dask cluster; stored runs commit their rows in chunks, so a killed
run resumes to exactly the rows of an uninterrupted one (:mod:`aamverify.campaign.store`).

What a row holds and how a scenario is flown is the set's kind of flight
(:mod:`aamverify.flight.kinds`); the summary over the rows is :mod:`aamverify.campaign.summary`.
Scenarios fan out over forked worker processes in chunks; the numba kernels are compiled once in
the parent before the fork, so workers inherit them.
"""

from __future__ import annotations

import os
import random
import resource
import time
from collections.abc import Callable, Generator, Sequence
from contextlib import closing
from pathlib import Path
from typing import Any

from aamverify.campaign.store import SPOT_CHECKS, Store, same_value, table_of
from aamverify.campaign.summary import summarise_columns, table_columns
from aamverify.errors import InputError
from aamverify.execution.dask import dask_map
from aamverify.execution.pool import pool_map
from aamverify.execution.provenance import (
    code_version,
    file_sha256,
    ids_sha256,
    libraries,
    model_sha256,
)
from aamverify.flight.kinds import FlightSetup, scenario_row
from aamverify.model import Model

__all__ = [
    "CHUNK",
    "campaign_manifest",
    "cpu_seconds",
    "iter_dask",
    "iter_local",
    "run_batch",
    "run_campaign",
    "run_stored",
    "select_ids",
    "spot_check",
    "timed",
]

CHUNK = 32

# --- the worker pool -------------------------------------------------------------------------

_SETUP: FlightSetup | None = None


def _init(setup: FlightSetup) -> None:
    """Worker set-up (signals are :func:`aamverify.execution.pool.pool_map`'s business)."""
    global _SETUP
    _SETUP = setup


def _run_chunk(ids: Sequence[int]) -> list[tuple]:
    assert _SETUP is not None
    return [scenario_row(_SETUP, int(i)) for i in ids]


def run_batch(setup: FlightSetup, ids: Sequence[int]) -> tuple[list[tuple], float]:
    """Rows of a batch of ids and the CPU seconds they took (any executor's task)."""
    cpu = time.process_time()
    rows = [scenario_row(setup, int(i)) for i in ids]
    return rows, time.process_time() - cpu


def _run_batch(ids: Sequence[int]) -> tuple[list[tuple], float]:
    assert _SETUP is not None
    return run_batch(_SETUP, ids)


#: ``(rows, cpu seconds)`` per finished batch; closed (``contextlib.closing``) to stop early.
Batches = Generator[tuple[list[tuple], float], None, None]


def iter_local(setup: FlightSetup, ids: Sequence[int], workers: int = 1,
               chunk: int = CHUNK) -> Batches:
    """``(rows, cpu seconds)`` per chunk of ``ids`` over the forked worker pool, as chunks
    finish. Consume it under ``contextlib.closing``."""
    if len(ids):
        scenario_row(setup, int(ids[0]))  # compile before forking
    chunks = [list(ids[k:k + chunk]) for k in range(0, len(ids), chunk)]
    with closing(pool_map(_run_batch, chunks, workers, _init, (setup,), chunksize=1,
                          ordered=False)) as out:
        yield from out


def iter_dask(setup: FlightSetup, ids: Sequence[int], scheduler: Any,
              batch: int = 256) -> Batches:
    """``(rows, cpu seconds)`` per task of ``batch`` ids on a Dask distributed cluster (the
    scheduler at ``scheduler``, or a ``distributed.Client``), as tasks finish."""
    batches = [list(map(int, ids[k:k + batch])) for k in range(0, len(ids), batch)]
    yield from dask_map(run_batch, setup, batches, scheduler)


def run_campaign(setup: FlightSetup, ids: Sequence[int], workers: int = 1,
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
    if sample is not None:
        ids = sorted(random.Random(seed).sample(range(count), sample))
        return ids, f"random sample of {sample} of {count} (seed {seed})"
    first = range(count if limit is None else limit)
    return first, ("all scenarios" if len(first) == count
                   else f"first {len(first)} of {count} in id order")


# --- stored, resumable campaigns -------------------------------------------------------------

def campaign_manifest(model: Model, setup: FlightSetup, ids: Sequence[int],
                      coverage: str) -> dict:
    """What identifies a campaign: a ``--resume`` must match it field for field."""
    proto = setup.protocol
    return {
        "set": setup.set_name,
        "method": setup.method,
        "guidance": setup.flight_kind.describe(setup),
        "dthr_nmi": setup.dthr_nmi,
        "model_file": model.source,
        "model_sha256": (model_sha256(model.source, model.base_source) if model.source
                         else None),
        "protocol_file": proto.source if proto else None,
        "protocol_sha256": file_sha256(proto.source) if proto else None,
        "code_version": code_version(),
        "coverage": coverage,
        "scenarios": len(ids),
        "ids_sha256": ids_sha256(list(ids)),
        "columns": list(setup.columns),
        "libraries": libraries(),
    }


def run_stored(setup: FlightSetup, ids: Sequence[int], out_dir: str | os.PathLike,
               manifest: dict, resume: bool = False, fmt: str = "parquet",
               executor: str = "local", workers: int | None = 1, scheduler=None,
               batch: int | None = None, checkpoint_s: float = 10.0,
               progress: Callable[[int, int], Any] | None = None) -> tuple[dict, list[Path]]:
    """Run (or resume) a campaign into ``out_dir``: committed chunks at least every
    ``checkpoint_s`` seconds, then the final table and summary. On an interruption the
    committed chunks stay for ``--resume`` (or, when there are none, nothing is left)."""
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
    summary = summarise_columns(setup, table_columns(table), wall, workers,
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


def spot_check(setup: FlightSetup, store, done: Sequence[int]) -> None:
    """Fly the first, middle and last committed ids again and refuse the resume (nothing
    changed) if a row differs from the stored one: the rows of one campaign must come from
    one arithmetic, and another machine's libraries (or a broken cache) can change it."""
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
