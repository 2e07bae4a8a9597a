"""Where the collaborative engines' batched work runs: here, or on the campaigns' Dask cluster.

A set that outgrows one machine is cut into independent tasks and sent to the same Dask
executor as campaigns (:func:`aamverify.execution.dask.dask_map`, ``--executor dask --scheduler
ADDRESS``): the explicit engine's configurations in batches of ``batch``, the symbolic bounded
search one timing row per task, the Hypothesis draws one property per task. Each task computes
what the local run computes for its part, and the parts are put back in order, so the verdicts
are those of the local run (``tests/test_collaborative_dask.py``). The one difference: a
symbolic time limit is a wall-clock deadline shared by all timing rows, and rows that start
after it are UNKNOWN.
"""

from __future__ import annotations

import dataclasses
import importlib
import time
from collections.abc import Callable, Collection, Iterator, Sequence
from dataclasses import dataclass
from typing import Any, TypeVar

import numpy as np

from aamverify.collaborative.configs import Configs
from aamverify.collaborative.explicit.engine import Exploration, explore
from aamverify.collaborative.protocol import Protocol
from aamverify.collaborative.result import EngineResult
from aamverify.collaborative.vocabulary import PROPERTIES
from aamverify.errors import InputError
from aamverify.execution.dask import dask_map
from aamverify.verdict import Verdict

__all__ = ["EXECUTORS", "LOCAL", "Executor"]

EXECUTORS = ("local", "dask")
_T = TypeVar("_T")
_R = TypeVar("_R")


@dataclass(frozen=True)
class Executor:
    """``local`` (this process; the kernel's threads use every core) or ``dask`` (the
    scheduler at ``scheduler``, an address or a ``distributed.Client``); ``batch``
    configurations per explicit task."""

    kind: str = "local"
    scheduler: Any = None
    batch: int = 20_000

    def __post_init__(self) -> None:
        if self.kind not in EXECUTORS:
            raise InputError(f"--executor {self.kind}: allowed {', '.join(EXECUTORS)}")
        if self.kind == "dask" and self.scheduler is None:
            raise InputError("--executor dask needs --scheduler ADDRESS (e.g. tcp://host:8786)")
        if self.batch < 1:
            raise InputError(f"--batch {self.batch}: allowed >= 1 configurations per task")

    @property
    def distributed(self) -> bool:
        return self.kind == "dask"

    def map(self, task: Callable[[_T, Any], _R], shared: _T, items: Sequence[Any]
            ) -> Iterator[_R]:
        """``task(shared, item)`` for every item: in order here, as they finish on Dask."""
        if not self.distributed:
            return (task(shared, item) for item in items)
        return dask_map(task, shared, items, self.scheduler)

    def explore(self, protocol: Protocol, configs: Configs) -> Exploration:
        """Every play of ``configs`` by the kernel (here in one call; on Dask in batches of
        configurations put back in order)."""
        if not self.distributed:
            return explore(protocol, configs.missions, configs.attempts, configs.is_intruder,
                           configs.ranks, configs.plans)
        shape = (configs.count, configs.attempts.shape[0], configs.ranks.shape[0])
        out = Exploration(np.empty(shape, dtype=np.int8), np.zeros(shape, dtype=np.int16),
                          np.zeros(shape, dtype=np.int16))
        spans = [(lo, min(lo + self.batch, configs.count))
                 for lo in range(0, configs.count, self.batch)]
        for lo, part in self.map(_explore_span, (protocol, configs), spans):
            hi = lo + len(part.status)
            out.status[lo:hi] = part.status
            out.extra_cells[lo:hi] = part.extra_cells
            out.worst_cells[lo:hi] = part.worst_cells
        return out


LOCAL = Executor()


def _explore_span(shared: tuple[Protocol, Configs], span: tuple[int, int]
                  ) -> tuple[int, Exploration]:
    protocol, c = shared
    lo, hi = span
    plans = None if c.plans is None else c.plans[lo:hi]
    return lo, explore(protocol, c.missions[lo:hi], c.attempts, c.is_intruder, c.ranks, plans)


def timing_row(configs: Configs, w: int) -> Configs:
    """``configs`` under its timing row ``w`` alone."""
    return dataclasses.replace(configs, attempts=configs.attempts[w:w + 1],
                               timing_names=configs.timing_names[w:w + 1])


def _check_row(shared: tuple[str, Protocol, Configs, float, frozenset[str]], w: int
               ) -> tuple[int, EngineResult]:
    module, protocol, configs, deadline, skip = shared
    left = deadline - time.time()
    return w, importlib.import_module(module).check(protocol, timing_row(configs, w), left,
                                                    skip=skip)


def bounded_check(module: str, protocol: Protocol, configs: Configs, time_limit_s: float,
                  progress: Callable[[int], None] | None, skip: Collection[str],
                  executor: Executor = LOCAL) -> EngineResult:
    """The bounded search ``module.check`` over ``configs``: in one call here; on Dask one
    task per timing row, merged: a property is a COUNTEREXAMPLE if some row has one (the
    witness of the first such row), else UNKNOWN if some row is undecided, else PROVED."""
    check = importlib.import_module(module).check
    if not executor.distributed:
        return check(protocol, configs, time_limit_s, progress, skip=skip)
    start = time.perf_counter()
    rows = range(configs.attempts.shape[0])
    shared = (module, protocol, configs, time.time() + time_limit_s, frozenset(skip))
    results: dict[int, EngineResult] = {}
    for w, res in executor.map(_check_row, shared, rows):
        results[w] = res
        if progress is not None:
            progress(len(results))
    props = [p for p in PROPERTIES if p not in skip]
    verdicts: dict[str, Verdict] = {}
    witnesses: dict[str, dict | None] = {}
    for p in props:
        hit = next((w for w in rows if results[w].witnesses.get(p) is not None), None)
        found = None if hit is None else results[hit].witnesses[p]
        witnesses[p] = None if found is None else {**found, "timing": hit}
        verdicts[p] = (Verdict.COUNTEREXAMPLE if hit is not None else Verdict.UNKNOWN
                       if any(results[w].verdicts[p] == Verdict.UNKNOWN for w in rows)
                       else Verdict.PROVED)
    engine = results[0].engine if results else module.rsplit(".", 1)[-1]
    late = sum("time limit" in r.detail for r in results.values())
    detail = (f"{', '.join(props)}: {len(results)} timing rows as Dask tasks "
              f"({sum(r.queries for r in results.values())} queries"
              + (f"; {late} row(s) reached the time limit" if late else "") + ")")
    return EngineResult(engine, verdicts, witnesses, sum(r.queries for r in results.values()),
                        time.perf_counter() - start, detail)
