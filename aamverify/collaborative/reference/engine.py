"""The reference interpreter over a whole set: the ``reference`` engine of ``prove
collaborative``, the replay of other engines' counterexamples, and the play-by-play runs that
``check collaborative`` compares with the kernel.

Each play (configuration, timing row, priority row) of a set is played by
:mod:`.interpreter`; an optional second semantics (a picklable function giving the same
:class:`~.interpreter.Outcome` for a play) is run beside it and compared event by event —
the comparison itself does not know which semantics it is given.
"""

from __future__ import annotations

import time
from collections import Counter
from collections.abc import Callable
from contextlib import closing
from dataclasses import dataclass, field

import numpy as np

from aamverify.collaborative.configs import Configs, Play
from aamverify.collaborative.protocol import Protocol
from aamverify.collaborative.reference import interpreter as ref
from aamverify.collaborative.result import EngineResult
from aamverify.collaborative.vocabulary import PART_KINDS, PROPERTIES, VIOLATIONS
from aamverify.execution.pool import pool_map
from aamverify.verdict import Verdict

__all__ = ["Disagreement", "Other", "SetRun", "first_difference", "reference_engine",
           "replay_counterexamples", "run_set", "setup_of"]

#: A second semantics to compare with: the outcome of play (s, w, r) of a set.
Other = Callable[[Protocol, Configs, int, int, int], ref.Outcome]


@dataclass(frozen=True)
class Disagreement:
    """The first play on which the other semantics and the reference interpreter differ."""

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
class SetRun:
    """The reference interpreter's outcome counts over a set, and (when compared) the plays on
    which the other semantics disagreed with it."""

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
        """PROVED when the other semantics agreed with the reference on every play compared."""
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


def first_difference(a: tuple, b: tuple) -> int:
    """Index of the first position where two event lists differ."""
    for k, (x, y) in enumerate(zip(a, b, strict=False)):
        if x != y:
            return k
    return min(len(a), len(b))


_STATE: dict = {}


def _init(protocol: Protocol, configs: Configs, other: Other | None) -> None:
    _STATE.update(protocol=protocol, configs=configs, other=other,
                  rules=ref.rules_of(protocol))


def _run_config(s: int) -> tuple[int, list[tuple[str, int, int]], Disagreement | None, int]:
    """Every timing and priority row of configuration ``s``: outcome kinds, the first
    disagreement and how many plays disagreed."""
    protocol, configs = _STATE["protocol"], _STATE["configs"]
    rules, other = _STATE["rules"], _STATE["other"]
    kinds: list[tuple[str, int, int]] = []
    first: Disagreement | None = None
    bad = 0
    for w in range(configs.attempts.shape[0]):
        for r in range(configs.ranks.shape[0]):
            mine = ref.play(rules, setup_of(configs, s, w, r))
            kinds.append((mine.status, w, r))
            if other is not None:
                theirs = other(protocol, configs, s, w, r)
                if theirs != mine:
                    bad += 1
                    if first is None:
                        first = Disagreement(s, w, r, theirs, mine)
    return s, kinds, first, bad


def run_set(protocol: Protocol, configs: Configs, other: Other | None = None, workers: int = 1,
            progress: Callable[[int], object] | None = None,
            ids: np.ndarray | None = None) -> SetRun:
    """Play every play of ``configs`` with the reference interpreter and, given ``other``,
    with that semantics too; ``progress`` is called with the number of plays done."""
    start = time.perf_counter()
    outcomes: Counter[str] = Counter()
    first_of: dict[str, tuple[int, int, int]] = {}
    first: Disagreement | None = None
    bad = 0
    per = configs.attempts.shape[0] * configs.ranks.shape[0]
    chunk = max(1, 2048 // per)
    results = pool_map(_run_config, range(configs.count), workers, _init,
                       (protocol, configs, other), chunksize=chunk)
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
    return SetRun(configs, other is not None, configs.count * per, dict(outcomes), first_of,
                  bad, first, time.perf_counter() - start, workers, ids)


def _decisions(kinds: set[str]) -> tuple[dict[str, Verdict], dict[str, Verdict]]:
    """Property and part verdicts of an engine that saw the violation ``kinds``."""
    props = {p: Verdict.COUNTEREXAMPLE if any(VIOLATIONS.get(k) == p for k in kinds)
             else Verdict.PROVED for p in PROPERTIES}
    parts = {part: Verdict.COUNTEREXAMPLE if kinds & set(ks) else Verdict.PROVED
             for part, ks in PART_KINDS.items()}
    return props, parts


def reference_engine(protocol: Protocol, configs: Configs, workers: int = 1,
                     progress: Callable[[int], object] | None = None) -> EngineResult:
    """The reference interpreter over every play of the set (no kernel involved)."""
    check = run_set(protocol, configs, workers=workers, progress=progress)
    kinds = set(check.outcomes) - {"ok"}
    verdicts, parts = _decisions(kinds)
    witnesses: dict[str, dict | None] = dict.fromkeys(PROPERTIES)
    for kind, (s, w, r) in sorted(check.first_of.items()):
        prop = VIOLATIONS.get(kind)
        if prop is not None and witnesses[prop] is None:
            witnesses[prop] = {"missions": configs.missions[s].tolist(), "timing": w,
                               "priority": r, "config": s}
    detail = (f"the plain-Python reference interpreter played all {check.plays:,} plays to the "
              f"end on {workers} worker(s): "
              + ", ".join(f"{k} {v:,}" for k, v in sorted(check.outcomes.items())))
    return EngineResult("reference", verdicts, witnesses, check.plays, check.wall_s, detail,
                        parts)


def replay_counterexamples(protocol: Protocol, configs: Configs,
                           plays: dict[str, list[Play]]) -> EngineResult:
    """The reference interpreter on the other engines' counterexample plays only: a part it
    reproduces is a COUNTEREXAMPLE decided by a second engine; everything else it leaves
    UNKNOWN (it did not run over the set)."""
    start = time.perf_counter()
    rules = ref.rules_of(protocol)
    kinds: set[str] = set()
    witnesses: dict[str, dict | None] = dict.fromkeys(PROPERTIES)
    tried = 0
    for prop, found in plays.items():
        for pl in found:
            if pl.config < 0:
                continue
            tried += 1
            status = ref.play(rules, setup_of(configs, pl.config, pl.timing, pl.priority)).status
            if VIOLATIONS.get(status) == prop:
                kinds.add(status)
                witnesses[prop] = witnesses[prop] or {
                    "missions": configs.missions[pl.config].tolist(), "timing": pl.timing,
                    "priority": pl.priority, "config": pl.config}
    props, parts = _decisions(kinds)
    verdicts = {p: v if v == Verdict.COUNTEREXAMPLE else Verdict.UNKNOWN for p, v in props.items()}
    parts = {p: v if v == Verdict.COUNTEREXAMPLE else Verdict.UNKNOWN for p, v in parts.items()}
    detail = (f"not run over the set; replayed {tried} counterexample play(s) of the other "
              f"engines, reproducing {', '.join(sorted(kinds)) or 'none'}")
    return EngineResult("reference", verdicts, witnesses, tried, time.perf_counter() - start,
                        detail, parts)
