"""``prove collaborative``: run the engines over a set, compare them, export counterexamples.

This module sits above the five proof methods (each a subpackage that imports no other) and
combines them: the explicit engine plays every (configuration, timing, priority order), and so
does the lockstep interpreter, independently of the kernel (numpy, every configuration of a
timing row at once); each of Z3 and CP-SAT decides exclusivity, legality and (over a whole set)
no-stuck by induction and the rest by bounded search where that search can finish, the one
engine result per solver being the two combined here; the reference interpreter plays every
play again, slowly, independently of both. The verdict follows
the rule of :mod:`.rule`: every part of every property decided by at least two engines, none
contradicting — a disagreement is itself a finding (reported, and a distinct exit code), never
hidden, and a part that only one engine decides is UNKNOWN. Counterexamples of the other
engines are replayed by the reference interpreter, so a real one is confirmed by two engines
even when the reference did not run over the whole set.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from aamverify.collaborative.bounded_fallback import MAX_PLAYS, Search, demote, timed_search
from aamverify.collaborative.configs import Configs, Play, build
from aamverify.collaborative.explicit.engine import (
    KIND_CODES,
    Exploration,
    explicit_engine,
    exploration_summary,
)
from aamverify.collaborative.explicit.instance import instance_of
from aamverify.collaborative.explicit.trace import Trace, make_trace, write_trace
from aamverify.collaborative.induction.invariant import InductionResult, by_induction
from aamverify.collaborative.lockstep.engine import lockstep_engine
from aamverify.collaborative.protocol import Protocol
from aamverify.collaborative.reference.engine import reference_engine, replay_counterexamples
from aamverify.collaborative.result import EngineResult
from aamverify.collaborative.rule import Ruling, rule
from aamverify.collaborative.scale_out import LOCAL, Executor, bounded_check
from aamverify.collaborative.vocabulary import PART_STATEMENTS, PARTS, PROPERTIES, STATEMENTS
from aamverify.errors import InputError
from aamverify.verdict import Verdict

__all__ = ["ALL", "BMC_S_PER_PLAY", "DEFAULT", "ENGINES", "CollaborativeReport", "Play",
           "prove", "smallest_counterexamples", "symbolic_engine", "termination_parts",
           "trace_of"]

ENGINES = ("explicit", "lockstep", "z3", "cpsat", "reference")
#: ``prove collaborative`` without ``--engine``: two explicit engines of different techniques
#: (the numba kernel, the numpy lockstep interpreter), each deciding every part — enough for a
#: verdict under the rule.
DEFAULT = ("explicit", "lockstep")
#: ``--engine all``: every engine but the reference interpreter, which stays the slow audit
#: (``check collaborative``; ``--engine reference`` runs it here too).
ALL = ("explicit", "lockstep", "z3", "cpsat")
#: The fastest per-play cost of bounded model checking to H measured on collab_u (Z3, cubes
#: of a timing row: docs/protocols/collaborative.md, "Arrival within H", point 4); CP-SAT was
#: not faster. A bounded search of arrival that would need more than the time left is not
#: started: it could not decide.
BMC_S_PER_PLAY = 0.08
#: The bounded search of each solver (its module, imported when used: Z3 and OR-Tools load
#: slowly).
BOUNDED = {"z3": "aamverify.collaborative.bounded.z3_engine",
           "cpsat": "aamverify.collaborative.bounded.cpsat_engine"}


@dataclass(frozen=True)
class CollaborativeReport:
    protocol: Protocol
    configs: Configs
    results: tuple[EngineResult, ...]
    exploration: Exploration | None
    counterexamples: dict[str, list[Play]] = field(default_factory=dict)
    exported: dict[str, list[str]] = field(default_factory=dict)
    #: the bounded search that stood in for enumeration (a set too large to play in full)
    search: Search | None = None
    #: where the batched work ran: "local", or "dask ADDRESS"
    executor: str = "local"

    @property
    def ruling(self) -> Ruling:
        """The verdict rule applied to the engines' results."""
        return rule(self.results)

    def verdict_of(self, prop: str) -> Verdict:
        return self.ruling.properties[prop]

    @property
    def agree(self) -> bool:
        """No engine contradicts another: the engines that decided a property or one of its
        parts (PROVED or COUNTEREXAMPLE) gave the same verdict. An UNKNOWN is incompleteness,
        not a contradiction; it still makes the combined verdict UNKNOWN."""
        return self.ruling.agree

    def undecided(self) -> dict[str, list[str]]:
        """The engines that answered UNKNOWN, per property."""
        out = {p: [r.engine for r in self.results if r.verdicts[p] == Verdict.UNKNOWN]
               for p in PROPERTIES}
        return {p: e for p, e in out.items() if e}

    @property
    def verdict(self) -> Verdict:
        return self.ruling.verdict

    def summary(self) -> dict:
        h = self.protocol.ticks.horizon_cells
        ruling = self.ruling
        out = {
            "protocol": self.protocol.name, "protocol_file": self.protocol.source,
            "set": self.configs.set_name, "verdict": str(self.verdict),
            "engines_agree": self.agree, "undecided_by": self.undecided(),
            "executor": self.executor,
            "coverage": {**self.configs.coverage(),
                         "horizon": f"H = {h} cell times ({self.protocol.ticks.h} ticks)",
                         "radius": self.protocol.model.airspace.radius,
                         "aircraft": self.protocol.model.aircraft.count,
                         "ticks_per_cell": self.protocol.ticks.q,
                         "whole_set": self.search is None,
                         **({} if self.search is None else
                            {"set_configurations": self.search.total,
                             "bounded_search": self.search.describe(self.configs),
                             "hypothesis_plays": self.search.drawn,
                             "sample_seed": self.search.seed})},
            "rule": "every part of every property decided by at least two independent "
                    "engines, none contradicting; a part only one engine decides is UNKNOWN",
            "properties": {p: {"statement": STATEMENTS[p], "verdict": str(ruling.properties[p]),
                               "by_engine": {r.engine: str(r.verdicts[p]) for r in self.results},
                               "parts": {q: {"statement": PART_STATEMENTS.get(q, STATEMENTS[p]),
                                             "verdict": str(ruling.parts[q].verdict),
                                             "by_engine": {e: str(v) for e, v in
                                                           ruling.parts[q].by_engine.items()},
                                             "decided_by": list(ruling.parts[q].decided_by),
                                             "missing": list(ruling.parts[q].missing),
                                             "explain": ruling.parts[q].explain()}
                                         for q in PARTS[p]}}
                           for p in PROPERTIES},
            "contradicted": list(ruling.contradicted),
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


def termination_parts(induction: dict[str, InductionResult], termination: Verdict
                      ) -> dict[str, Verdict]:
    """Termination's two parts as one solver decided them: "no-stuck" by induction and, once
    that is proved (so the bounded search can only find someone late), "arrival" within H by
    the bounded search."""
    if "no-stuck" not in induction:
        return {}
    parts = {"no-stuck": induction["no-stuck"].verdict}
    if parts["no-stuck"] == Verdict.PROVED:
        parts["arrival"] = termination
    return parts


def symbolic_engine(solver: str, protocol: Protocol, configs: Configs,
                    time_limit_s: float = 600.0, progress: Callable[[int], None] | None = None,
                    no_stuck: bool = False, search: Search | None = None,
                    executor: Executor = LOCAL) -> EngineResult:
    """One solver's ("z3" or "cpsat") answer over a set: exclusivity and legality (and with
    ``no_stuck`` the deadlock part of termination, minutes) by induction where the step is
    inductive and the set's initial states are in W; every property the induction did not
    prove by bounded search to H (per timing row), in the time left of ``time_limit_s``.
    With ``search`` (``configs`` a sample of a larger set) the inductions still cover the whole
    set and the bounded search's PROVED over the sample is UNKNOWN. On a Dask ``executor`` the
    bounded search runs one timing row per task."""
    start = time.perf_counter()
    induction = by_induction(solver, protocol, configs, time_limit_s,
                             ("exclusivity", "legality") + (("no-stuck",) if no_stuck else ()),
                             whole_family=search is not None)
    inductive = {p for p, r in induction.items() if r.verdict == Verdict.PROVED}
    left = time_limit_s - (time.perf_counter() - start)
    if protocol.rules.leader_guard != "off" or protocol.rules.leader_push:
        bounded = _not_encoded(solver, inductive)
    elif _arrival_only(inductive) and search is None and \
            (need := configs.coverage()["plays"] * BMC_S_PER_PLAY) > left:
        bounded = _would_need(solver, need, left)
    else:
        bounded = bounded_check(BOUNDED[solver], protocol, configs,
                                time_limit_s - (time.perf_counter() - start), progress,
                                inductive, executor)
    verdicts = {p: Verdict.PROVED if p in inductive else bounded.verdicts[p]
                for p in PROPERTIES}
    witnesses = {p: bounded.witnesses.get(p) for p in PROPERTIES}
    detail = "; ".join([f"{p}: {r.detail}" for p, r in induction.items()]
                       + ([bounded.detail] if bounded.detail else []))
    queries = bounded.queries + sum(r.queries for r in induction.values())
    result = EngineResult(solver, verdicts, witnesses, queries, time.perf_counter() - start,
                          detail, termination_parts(induction, verdicts["termination"]))
    if search is None:
        return result
    return demote(result, search, configs, frozenset(
        [*inductive, *(["no-stuck"] if "no-stuck" in inductive else [])]))


def _arrival_only(inductive: set[str]) -> bool:
    """Everything but arrival within H is proved: exclusivity, legality and no stuck state."""
    return {"exclusivity", "legality", "no-stuck"} <= inductive


def _would_need(solver: str, need_s: float, left_s: float) -> EngineResult:
    """The bounded search of arrival within H not started, with what it would need: at the
    fastest per-play cost measured it could not finish in the time left, and an unfinished
    search decides nothing (UNKNOWN, the part left to the explicit engines)."""
    return EngineResult(solver, {"termination": Verdict.UNKNOWN}, {"termination": None}, 0, 0.0,
                        f"arrival within H: bounded search not started — it would need about "
                        f"{need_s / 3600:,.0f} CPU hours ({BMC_S_PER_PLAY * 1000:.0f} ms per "
                        f"play to H, the fastest measured), {left_s:.0f} s left")


def _not_encoded(solver: str, inductive: set[str]) -> EngineResult:
    """The bounded search's answer for a progress-variant file: it encodes R4's preference
    order but not R10's guard or R11's push, so it decides nothing there (UNKNOWN). The
    inductions cover the file: R10 only orders admissible picks, which their step leaves
    open, and the no-stuck step has R11's push rounds (docs: "R11 in the step")."""
    props = [p for p in PROPERTIES if p not in inductive]
    return EngineResult(solver, dict.fromkeys(props, Verdict.UNKNOWN), dict.fromkeys(props),
                        0, 0.0, "bounded search not run: it does not encode R10 (leader guard) "
                        "or R11 (push with backtracking)" if props else "")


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
    hits = np.argwhere(np.isin(ex.status, KIND_CODES[prop]))[:scan]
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


def prove(protocol: Protocol, set_name: str, engines: tuple[str, ...] = DEFAULT,
          priorities: str = "file", time_limit_s: float = 600.0,
          out_dir: str | Path | None = None, ids: np.ndarray | None = None,
          progress=None, workers: int = 1, reference_bar=None, max_plays: int = MAX_PLAYS,
          seed: int = 0, examples: int = 300, executor: Executor = LOCAL
          ) -> CollaborativeReport:
    """Decide exclusivity, termination and legality of ``set_name`` with ``engines``.

    A whole set (``ids`` None) of more than ``max_plays`` plays is searched instead of played
    in full (:mod:`.bounded_fallback`: a sample drawn with ``seed`` and ``examples``
    Hypothesis-drawn plays); only the inductions can then prove anything. ``executor`` runs the
    explicit engine's plays, the symbolic bounded searches and the draws here or on the
    campaigns' Dask cluster (:mod:`.scale_out`), with the same verdicts.
    ``reference_bar(total)``, if given, is a context manager whose ``update(k)`` the reference
    engine calls as plays finish (a progress bar)."""
    search = None
    if ids is None:
        search = timed_search(protocol, set_name, priorities, max_plays, seed, examples,
                              executor)
        if search is not None:
            ids = search.sample
    configs = build(protocol, set_name, priorities, ids)
    results: list[EngineResult] = []
    ex = None
    for engine in engines:
        if engine == "explicit":
            res, ex = explicit_engine(protocol, configs, executor.explore)
        elif engine == "lockstep":
            res = lockstep_engine(protocol, configs, workers)
        elif engine == "reference":
            if reference_bar is None:
                res = reference_engine(protocol, configs, workers)
            else:
                with reference_bar(configs.coverage()["plays"]) as bar:
                    res = reference_engine(protocol, configs, workers, bar.update)
        elif engine in BOUNDED:
            res = symbolic_engine(engine, protocol, configs, time_limit_s, progress,
                                  no_stuck=ids is None or search is not None, search=search,
                                  executor=executor)
        else:
            raise InputError(f"engine {engine!r}: allowed {', '.join(ENGINES)}")
        if search is not None and engine not in BOUNDED:  # symbolic ones demote themselves
            res = demote(res, search, configs)
        results.append(res)
    counterexamples: dict[str, list[Play]] = {}
    exported: dict[str, list[str]] = {}
    for prop in PROPERTIES:
        plays: list[Play] = []
        if ex is not None and np.isin(ex.status, KIND_CODES[prop]).any():
            plays = smallest_counterexamples(protocol, configs, ex, prop)
        else:
            for r in results:
                w = r.witnesses.get(prop)
                if w is not None:
                    plays.append(_play_of_witness(configs, w))
                    break
        if plays:
            counterexamples[prop] = plays
    if "reference" not in engines and counterexamples:
        replayed = replay_counterexamples(protocol, configs, counterexamples)
        results.append(replayed if search is None else demote(replayed, search, configs))
    for prop, plays in counterexamples.items():
        if out_dir is not None:
            folder = Path(out_dir)
            folder.mkdir(parents=True, exist_ok=True)
            for play in plays:
                trace = trace_of(protocol, configs, play, ids)
                path = folder / (f"{protocol.name}-{set_name}-{prop}-scenario"
                                 f"{trace.scenario_id}-t{play.timing}-p{play.priority}.json")
                write_trace(trace, path)
                exported.setdefault(prop, []).append(str(path))
    where = f"dask {executor.scheduler}" if executor.distributed else "local"
    return CollaborativeReport(protocol, configs, tuple(results), ex, counterexamples, exported,
                               search, where)


def _play_of_witness(configs: Configs, witness: dict) -> Play:
    """The play of a symbolic engine's witness (its missions located in the set)."""
    want = np.asarray(witness["missions"], dtype=np.int64)
    match = np.flatnonzero((configs.missions == want[None]).all(axis=(1, 2)))
    return Play(int(match[0]) if len(match) else -1, int(witness["timing"]),
                int(witness["priority"]))
