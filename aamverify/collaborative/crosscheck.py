"""The reference interpreter over a whole set, beside the kernel: ``check collaborative`` and
the ``reference`` engine of ``prove collaborative``.

Each play (configuration, timing row, priority row) of a set is played by the reference
interpreter (:mod:`aamverify.collaborative.reference`) and, when comparing, by the numba kernel
too; the two must give the same events and the same outcome. This module is the only place
where the two semantics meet: it converts the kernel's log rows to the trace vocabulary and
builds both inputs from the same :class:`~aamverify.collaborative.configs.Configs`.
"""

from __future__ import annotations

import time
from collections import Counter
from collections.abc import Callable
from contextlib import closing
from dataclasses import dataclass, field

import numpy as np

from aamverify.collaborative import reference as ref
from aamverify.collaborative import semantics as sem
from aamverify.collaborative.configs import Configs
from aamverify.collaborative.explicit import Instance, initial_headings, play, tables_of
from aamverify.collaborative.protocol import Protocol
from aamverify.parallel import pool_map
from aamverify.verdict import Verdict

__all__ = ["CrossCheck", "Disagreement", "crosscheck", "first_difference", "kernel_outcome",
           "setup_of"]


@dataclass(frozen=True)
class Disagreement:
    """The first play on which the kernel and the reference interpreter differ."""

    config: int
    timing: int
    priority: int
    kernel: ref.Outcome
    reference: ref.Outcome

    @property
    def index(self) -> int:
        """Position of the first differing event."""
        return first_difference(self.kernel.events, self.reference.events)


@dataclass(frozen=True)
class CrossCheck:
    """The reference interpreter's outcome counts over a set, and (when compared) the plays on
    which the kernel disagreed with it."""

    configs: Configs
    compared: bool
    plays: int
    outcomes: dict[str, int]
    #: per outcome kind, the first play (config, timing, priority) that ended with it
    first_of: dict[str, tuple[int, int, int]]
    disagreements: int
    first_disagreement: Disagreement | None
    wall_s: float
    workers: int
    ids: np.ndarray | None = field(default=None, compare=False)

    @property
    def verdict(self) -> Verdict:
        """PROVED when the kernel agreed with the reference on every play compared."""
        return Verdict.PROVED if self.disagreements == 0 else Verdict.COUNTEREXAMPLE

    def scenario_id(self, config: int) -> int:
        return int(config if self.ids is None else self.ids[config])


def setup_of(configs: Configs, s: int, w: int, r: int) -> ref.Setup:
    """The reference interpreter's input for play (s, w, r) of a set."""
    plans = configs.plans
    n = configs.missions.shape[1]
    return ref.Setup(
        origin=tuple(int(x) for x in configs.missions[s, :, 0]),
        dest=tuple(int(x) for x in configs.missions[s, :, 1]),
        attempts=tuple(tuple(int(t) for t in row if t >= 0) for row in configs.attempts[w]),
        rank=tuple(int(x) for x in configs.ranks[r]),
        intruder=tuple(bool(x) for x in configs.is_intruder),
        plan=tuple(() if plans is None else tuple(int(c) for c in plans[s, i] if c >= 0)
                   for i in range(n)))


def kernel_outcome(protocol: Protocol, configs: Configs, s: int, w: int, r: int) -> ref.Outcome:
    """The kernel's events and outcome for play (s, w, r), in the trace vocabulary."""
    origin = configs.missions[s, :, 0].copy()
    dest = configs.missions[s, :, 1].copy()
    plan = (configs.plans[s].copy() if configs.plans is not None
            else np.full((len(origin), 1), -1, dtype=np.int64))
    inst = Instance(origin, dest, initial_headings(tables_of(protocol), origin, dest),
                    configs.ranks[r].copy(), configs.attempts[w].copy(),
                    configs.is_intruder.copy(), plan)
    status, log = play(protocol, inst)
    events = tuple((int(t), int(a), sem.EVENT_NAMES[k], int(c), int(o)) for t, a, k, c, o in log)
    return ref.Outcome(events, "ok" if status == sem.OK else sem.EVENT_NAMES[status])


def first_difference(a: tuple, b: tuple) -> int:
    """Index of the first position where two event lists differ."""
    for k, (x, y) in enumerate(zip(a, b, strict=False)):
        if x != y:
            return k
    return min(len(a), len(b))


_STATE: dict = {}


def _init(protocol: Protocol, configs: Configs, compare: bool) -> None:
    _STATE.update(protocol=protocol, configs=configs, compare=compare,
                  rules=ref.rules_of(protocol))


def _check_config(s: int) -> tuple[int, list[tuple[str, int, int]], Disagreement | None, int]:
    """Every timing and priority row of configuration ``s``: outcome kinds, the first
    disagreement and how many plays disagreed."""
    protocol, configs = _STATE["protocol"], _STATE["configs"]
    rules, compare = _STATE["rules"], _STATE["compare"]
    kinds: list[tuple[str, int, int]] = []
    first: Disagreement | None = None
    bad = 0
    for w in range(configs.attempts.shape[0]):
        for r in range(configs.ranks.shape[0]):
            mine = ref.play(rules, setup_of(configs, s, w, r))
            kinds.append((mine.status, w, r))
            if compare:
                theirs = kernel_outcome(protocol, configs, s, w, r)
                if theirs != mine:
                    bad += 1
                    if first is None:
                        first = Disagreement(s, w, r, theirs, mine)
    return s, kinds, first, bad


def crosscheck(protocol: Protocol, configs: Configs, compare: bool = True, workers: int = 1,
               progress: Callable[[int], object] | None = None,
               ids: np.ndarray | None = None) -> CrossCheck:
    """Play every play of ``configs`` with the reference interpreter and, with ``compare``,
    with the kernel too; ``progress`` is called with the number of plays done."""
    start = time.perf_counter()
    outcomes: Counter[str] = Counter()
    first_of: dict[str, tuple[int, int, int]] = {}
    first: Disagreement | None = None
    bad = 0
    per = configs.attempts.shape[0] * configs.ranks.shape[0]
    chunk = max(1, 2048 // per)
    results = pool_map(_check_config, range(configs.count), workers, _init,
                       (protocol, configs, compare), chunksize=chunk)
    with closing(results):
        for s, kinds, dis, n_bad in results:
            for kind, w, r in kinds:
                outcomes[kind] += 1
                first_of.setdefault(kind, (s, w, r))
            bad += n_bad
            if first is None and dis is not None:
                first = dis
            if progress is not None:
                progress(per)
    return CrossCheck(configs, compare, configs.count * per, dict(outcomes), first_of, bad,
                      first, time.perf_counter() - start, workers, ids)


def select(protocol: Protocol, set_name: str, sample: int | None = None, seed: int = 0,
           priorities: str = "file") -> tuple[Configs, np.ndarray | None]:
    """The configurations to check: the whole set, or ``sample`` of them drawn with ``seed``
    (sorted ids)."""
    from aamverify.collaborative.configs import build
    from aamverify.errors import InputError
    from aamverify.scenarios import family_of

    ids = None
    if sample is not None:
        protocol.model.set(set_name)  # an unknown set is reported by the model
        count = family_of(protocol.model, set_name).count
        if not 1 <= sample <= count:
            raise InputError(f"--sample {sample}: allowed 1..{count} (the size of {set_name})")
        rng = np.random.default_rng(seed)
        ids = np.sort(rng.choice(count, size=sample, replace=False)).astype(np.int64)
    return build(protocol, set_name, priorities, ids), ids


def summary(protocol: Protocol, check: CrossCheck, context: int = 3) -> dict:
    """Plain data for printing or JSON: coverage, outcome counts, agreement, the first
    disagreement with the events around it."""
    c = check.configs
    out: dict = {
        "protocol": protocol.name, "protocol_file": protocol.source, "set": c.set_name,
        "verdict": str(check.verdict),
        "property": "the reference interpreter and the kernel give the same events and outcome "
                    "on every play",
        "coverage": {**c.coverage(), "whole_set": check.ids is None},
        "plays": check.plays, "outcomes": dict(sorted(check.outcomes.items())),
        "agreeing_plays": check.plays - check.disagreements if check.compared else None,
        "disagreeing_plays": check.disagreements if check.compared else None,
        "wall_s": round(check.wall_s, 2), "workers": check.workers,
        "plays_per_s": round(check.plays / check.wall_s, 1) if check.wall_s > 0 else None,
    }
    d = check.first_disagreement
    if d is not None:
        k = d.index
        lo = max(0, k - context)
        out["first_disagreement"] = {
            "scenario": check.scenario_id(d.config), "timing": c.timing_names[d.timing],
            "priority_ranks": [int(x) for x in c.ranks[d.priority]], "event_index": k,
            "kernel": {"status": d.kernel.status,
                       "events": [list(e) for e in d.kernel.events[lo:k + context]]},
            "reference": {"status": d.reference.status,
                          "events": [list(e) for e in d.reference.events[lo:k + context]]},
        }
    return out
