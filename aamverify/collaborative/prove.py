"""``prove collaborative``: run the engines over a set, compare them, export counterexamples.

The explicit engine plays every (configuration, timing, priority order); the Z3 and CP-SAT
engines decide the same properties symbolically. Their verdicts must agree property by property;
a disagreement is itself a finding (reported, and a distinct exit code), never hidden.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from aamverify.collaborative import semantics as sem
from aamverify.collaborative.configs import Configs, build
from aamverify.collaborative.explicit import Exploration, explore, initial_headings, tables_of
from aamverify.collaborative.explicit import Instance as _Instance
from aamverify.collaborative.protocol import Protocol
from aamverify.collaborative.result import PROPERTIES, STATEMENTS, EngineResult
from aamverify.collaborative.trace import Trace, make_trace, write_trace
from aamverify.verdict import Verdict

ENGINES = ("explicit", "z3", "cpsat")
KINDS = {prop: tuple(k for k, v in sem.PROPERTY_OF.items() if v == prop) for prop in PROPERTIES}


@dataclass(frozen=True)
class Play:
    """One (configuration, timing row, priority row) of a set."""

    config: int
    timing: int
    priority: int


@dataclass(frozen=True)
class CollaborativeReport:
    protocol: Protocol
    configs: Configs
    results: tuple[EngineResult, ...]
    exploration: Exploration | None
    counterexamples: dict[str, list[Play]] = field(default_factory=dict)
    exported: dict[str, list[str]] = field(default_factory=dict)

    def verdict_of(self, prop: str) -> Verdict:
        return Verdict.combine(r.verdicts[prop] for r in self.results)

    @property
    def agree(self) -> bool:
        """No engine contradicts another: the engines that decided a property (PROVED or
        COUNTEREXAMPLE) gave the same verdict. An UNKNOWN is incompleteness, not a contradiction;
        it still makes the combined verdict UNKNOWN."""
        return all(len({r.verdicts[p] for r in self.results} - {Verdict.UNKNOWN}) <= 1
                   for p in PROPERTIES)

    def undecided(self) -> dict[str, list[str]]:
        """The engines that answered UNKNOWN, per property."""
        out = {p: [r.engine for r in self.results if r.verdicts[p] == Verdict.UNKNOWN]
               for p in PROPERTIES}
        return {p: e for p, e in out.items() if e}

    @property
    def verdict(self) -> Verdict:
        return Verdict.combine(self.verdict_of(p) for p in PROPERTIES)

    def summary(self) -> dict:
        h = self.protocol.rules.horizon_cells
        out = {
            "protocol": self.protocol.name, "protocol_file": self.protocol.source,
            "set": self.configs.set_name, "verdict": str(self.verdict),
            "engines_agree": self.agree, "undecided_by": self.undecided(),
            "coverage": {**self.configs.coverage(),
                         "horizon": f"H = {h} cell times "
                                    f"({h * self.protocol.timing.ticks_per_cell} ticks)"},
            "properties": {p: {"statement": STATEMENTS[p], "verdict": str(self.verdict_of(p)),
                               "by_engine": {r.engine: str(r.verdicts[p]) for r in self.results}}
                           for p in PROPERTIES},
            "engines": {r.engine: {"verdict": str(r.verdict), "wall_s": round(r.wall_s, 2),
                                   "queries": r.queries, "detail": r.detail,
                                   "parts": {k: str(v) for k, v in r.parts.items()}}
                        for r in self.results},
        }
        if self.exploration is not None:
            out["explicit"] = exploration_summary(self.exploration, self.configs)
        if self.exported:
            out["counterexample_traces"] = self.exported
        return out


def exploration_summary(ex: Exploration, configs: Configs) -> dict:
    """Counts by outcome and the cost of the plays that completed."""
    st = ex.status
    outcomes = {}
    for k in np.unique(st):
        name = "ok" if k == sem.OK else sem.EVENT_NAMES[int(k)]
        outcomes[name] = {"plays": int((st == k).sum()),
                          "configurations": int((st == k).any(axis=(1, 2)).sum())}
    ok = st == sem.OK
    n = configs.missions.shape[1]
    cost = {}
    if ok.any():
        cost = {"mean_extra_cells_per_aircraft": round(float(ex.extra_cells[ok].mean()) / n, 4),
                "worst_extra_cells_one_aircraft": int(ex.worst_cells[ok].max()),
                "completed_plays": int(ok.sum())}
    return {"outcomes": outcomes, "cost": cost}


def explicit_engine(protocol: Protocol, configs: Configs) -> tuple[EngineResult, Exploration]:
    start = time.perf_counter()
    ex = explore(protocol, configs.missions, configs.attempts, configs.is_intruder,
                 configs.ranks, configs.plans)
    verdicts, witnesses = {}, {}
    for prop in PROPERTIES:
        hits = np.argwhere(np.isin(ex.status, KINDS[prop]))
        if len(hits):
            s, w, r = (int(x) for x in hits[0])
            verdicts[prop] = Verdict.COUNTEREXAMPLE
            witnesses[prop] = {"missions": configs.missions[s].tolist(), "timing": w,
                               "priority": r, "config": s}
        else:
            verdicts[prop] = Verdict.PROVED
            witnesses[prop] = None
    detail = (f"played all {configs.coverage()['plays']:,} (configuration, timing, priority) "
              "combinations to the end")
    return (EngineResult("explicit", verdicts, witnesses, int(ex.status.size),
                         time.perf_counter() - start, detail), ex)


def instance_of(protocol: Protocol, configs: Configs, play: Play) -> _Instance:
    """The kernel instance of one play of a set."""
    origin = configs.missions[play.config, :, 0].copy()
    dest = configs.missions[play.config, :, 1].copy()
    plan = (configs.plans[play.config].copy() if configs.plans is not None
            else np.full((len(origin), 1), -1, dtype=np.int64))
    return _Instance(origin, dest, initial_headings(tables_of(protocol), origin, dest),
                     configs.ranks[play.priority].copy(), configs.attempts[play.timing].copy(),
                     configs.is_intruder.copy(), plan)


def scenario_id(configs: Configs, index: int, ids: np.ndarray | None) -> int:
    return int(index if ids is None else ids[index])


def trace_of(protocol: Protocol, configs: Configs, play: Play,
             ids: np.ndarray | None = None) -> Trace:
    return make_trace(protocol, configs.set_name, scenario_id(configs, play.config, ids),
                      configs.timing_names[play.timing], instance_of(protocol, configs, play))


def smallest_counterexamples(protocol: Protocol, configs: Configs, ex: Exploration, prop: str,
                             k: int = 3, scan: int = 400) -> list[Play]:
    """Up to ``k`` violating plays of ``prop``, of different configurations, with the shortest
    traces (earliest violation), chosen among the first ``scan`` violating plays in id order."""
    hits = np.argwhere(np.isin(ex.status, KINDS[prop]))[:scan]
    scored = []
    for s, w, r in hits:
        play = Play(int(s), int(w), int(r))
        t = trace_of(protocol, configs, play)
        scored.append((int(t.events[-1][0]), len(t.events), play))
    scored.sort(key=lambda x: (x[0], x[1], x[2].config))
    out: list[Play] = []
    for *_, play in scored:  # one per configuration, so the few shown are different cases
        if all(p.config != play.config for p in out):
            out.append(play)
    return out[:k]


def prove(protocol: Protocol, set_name: str, engines: tuple[str, ...] = ("explicit",),
          priorities: str = "file", time_limit_s: float = 600.0,
          out_dir: str | Path | None = None, ids: np.ndarray | None = None,
          progress=None) -> CollaborativeReport:
    """Decide exclusivity, termination and legality of ``set_name`` with ``engines``."""
    configs = build(protocol, set_name, priorities, ids)
    results: list[EngineResult] = []
    ex = None
    for engine in engines:
        if engine == "explicit":
            res, ex = explicit_engine(protocol, configs)
        elif engine == "z3":
            from aamverify.collaborative import z3_engine

            res = z3_engine.check(protocol, configs, time_limit_s, progress,
                                  no_stuck=ids is None)
        else:
            from aamverify.collaborative import cpsat_engine

            res = cpsat_engine.check(protocol, configs, time_limit_s, progress,
                                     no_stuck=ids is None)
        results.append(res)
    counterexamples: dict[str, list[Play]] = {}
    exported: dict[str, list[str]] = {}
    for prop in PROPERTIES:
        plays: list[Play] = []
        if ex is not None and np.isin(ex.status, KINDS[prop]).any():
            plays = smallest_counterexamples(protocol, configs, ex, prop)
        else:
            for r in results:
                w = r.witnesses.get(prop)
                if w is not None:
                    plays.append(_play_of_witness(configs, w))
                    break
        if plays:
            counterexamples[prop] = plays
        if plays and out_dir is not None:
            folder = Path(out_dir)
            folder.mkdir(parents=True, exist_ok=True)
            for play in plays:
                trace = trace_of(protocol, configs, play, ids)
                path = folder / (f"{protocol.name}-{set_name}-{prop}-scenario"
                                 f"{trace.scenario_id}-t{play.timing}-p{play.priority}.json")
                write_trace(trace, path)
                exported.setdefault(prop, []).append(str(path))
    return CollaborativeReport(protocol, configs, tuple(results), ex, counterexamples, exported)


def _play_of_witness(configs: Configs, witness: dict) -> Play:
    """The play of a symbolic engine's witness (its missions located in the set)."""
    want = np.asarray(witness["missions"], dtype=np.int64)
    match = np.flatnonzero((configs.missions == want[None]).all(axis=(1, 2)))
    return Play(int(match[0]) if len(match) else -1, int(witness["timing"]),
                int(witness["priority"]))
