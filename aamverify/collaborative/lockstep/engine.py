"""The lockstep engine: every (timing row, priority row) of a set as one lockstep run of all
its configurations (:mod:`.semantics`), rows spread over worker processes.

An engine of ``prove collaborative`` that decides every part of every property by playing
every play to its end, like the reference interpreter, but in seconds per timing row rather
than hours per set; the reference interpreter stays the slow, readable audit (``check
collaborative``).
"""

from __future__ import annotations

import os
import time
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass

import numpy as np

from aamverify.collaborative.configs import Configs
from aamverify.collaborative.lockstep.semantics import (
    Lanes,
    NotEncoded,
    RowOutcome,
    Setting,
    play_row,
    setting_of,
)
from aamverify.collaborative.protocol import Protocol
from aamverify.collaborative.result import EngineResult
from aamverify.collaborative.vocabulary import (
    EVENTS,
    OK,
    PART_KINDS,
    PROPERTIES,
    VIOLATIONS,
)
from aamverify.verdict import Verdict

__all__ = ["LockstepRun", "lanes_of", "lockstep_engine", "outcome_of", "run_set"]


@dataclass(frozen=True)
class LockstepRun:
    """Every play's status, indexed (configuration, timing, priority): ``OK`` or the code of
    the first violation (the vocabulary's event index)."""

    status: np.ndarray
    wall_s: float
    workers: int


def lanes_of(configs: Configs, w: int, r: int, ids: np.ndarray | None = None) -> Lanes:
    """Timing row ``w`` and priority row ``r`` of ``configs`` over its configurations (or
    those at positions ``ids``)."""
    sel = slice(None) if ids is None else ids
    return Lanes(origin=configs.missions[sel, :, 0].astype(np.int16),
                 dest=configs.missions[sel, :, 1].astype(np.int16),
                 plan=None if configs.plans is None else configs.plans[sel],
                 attempts=configs.attempts[w], rank=configs.ranks[r],
                 intruder=configs.is_intruder.astype(bool))


def outcome_of(protocol: Protocol, configs: Configs, s: int, w: int, r: int
               ) -> tuple[tuple, str]:
    """The events and outcome (``"ok"`` or the violation's kind) of play (s, w, r)."""
    out = play_row(setting_of(protocol), lanes_of(configs, w, r, np.array([s])), log=True)
    code = int(out.status[0])
    assert out.events is not None
    return out.events[0], "ok" if code == OK else EVENTS[code]


_STATE: dict = {}


def _init(setting: Setting, configs: Configs) -> None:
    _STATE.update(setting=setting, configs=configs)


def _row(wr: tuple[int, int]) -> tuple[int, int, np.ndarray]:
    w, r = wr
    out: RowOutcome = play_row(_STATE["setting"], lanes_of(_STATE["configs"], w, r))
    return w, r, out.status


def run_set(protocol: Protocol, configs: Configs, workers: int | None = None) -> LockstepRun:
    """Every play of ``configs``, one lockstep run per (timing, priority) row."""
    start = time.perf_counter()
    g = setting_of(protocol)
    workers = workers or os.cpu_count() or 1
    rows = [(w, r) for w in range(configs.attempts.shape[0]) for r in range(configs.ranks.shape[0])]
    status = np.empty((configs.count, configs.attempts.shape[0], configs.ranks.shape[0]),
                      dtype=np.int8)
    if workers == 1 or len(rows) == 1:
        _init(g, configs)
        done = map(_row, rows)
        for w, r, st in done:
            status[:, w, r] = st
    else:
        with ProcessPoolExecutor(min(workers, len(rows)), initializer=_init,
                                 initargs=(g, configs)) as pool:
            for w, r, st in pool.map(_row, rows):
                status[:, w, r] = st
    return LockstepRun(status, time.perf_counter() - start, workers)


def lockstep_engine(protocol: Protocol, configs: Configs, workers: int | None = None
                    ) -> EngineResult:
    """The lockstep interpreter over every play of the set: a verdict per property and per
    part of termination, the first violating play of each property as its witness. A file
    with R10/R11 is not encoded: every property UNKNOWN."""
    start = time.perf_counter()
    try:
        run = run_set(protocol, configs, workers)
    except NotEncoded as exc:
        return EngineResult("lockstep", dict.fromkeys(PROPERTIES, Verdict.UNKNOWN),
                            dict.fromkeys(PROPERTIES), 0, time.perf_counter() - start,
                            f"not run: {exc}")
    codes = {k: EVENTS.index(k) for k in VIOLATIONS}
    verdicts: dict[str, Verdict] = {}
    witnesses: dict[str, dict | None] = {}
    for prop in PROPERTIES:
        mine = [codes[k] for k, p in VIOLATIONS.items() if p == prop]
        hits = np.argwhere(np.isin(run.status, mine))
        verdicts[prop] = Verdict.COUNTEREXAMPLE if len(hits) else Verdict.PROVED
        witnesses[prop] = None
        if len(hits):
            s, w, r = (int(x) for x in hits[0])
            witnesses[prop] = {"missions": configs.missions[s].tolist(), "timing": w,
                               "priority": r, "config": s}
    parts = {part: Verdict.COUNTEREXAMPLE
             if np.isin(run.status, [codes[k] for k in kinds]).any() else Verdict.PROVED
             for part, kinds in PART_KINDS.items()}
    kinds, counts = np.unique(run.status, return_counts=True)
    tally = ", ".join(f"{'ok' if k == OK else EVENTS[int(k)]} {c:,}"
                      for k, c in zip(kinds.tolist(), counts.tolist(), strict=True))
    detail = (f"the numpy lockstep interpreter played all {run.status.size:,} plays to the end "
              f"(one run per timing x priority row, {run.workers} worker(s)): {tally}")
    return EngineResult("lockstep", verdicts, witnesses, int(run.status.size),
                        time.perf_counter() - start, detail, parts)
