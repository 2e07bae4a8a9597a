"""``prove collaborative``: run the engines over a set, compare them, export counterexamples.

The explicit engine plays every (configuration, timing, priority order); the Z3 and CP-SAT
engines decide the same properties symbolically; the reference interpreter plays every play
again, independently of the kernel. The verdict follows the rule of :mod:`.rule`: every part of
every property decided by at least two engines, none contradicting — a disagreement is itself a
finding (reported, and a distinct exit code), never hidden, and a part that only one engine
decides is UNKNOWN. Counterexamples of the other engines are replayed by the reference
interpreter, so a real one is confirmed by two engines even when the reference did not run over
the whole set.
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
from aamverify.collaborative.rule import PARTS, Ruling, rule
from aamverify.collaborative.rule import STATEMENTS as PART_STATEMENTS
from aamverify.collaborative.trace import Trace, make_trace, write_trace
from aamverify.verdict import Verdict

ENGINES = ("explicit", "z3", "cpsat", "reference")
KINDS = {prop: tuple(k for k, v in sem.PROPERTY_OF.items() if v == prop) for prop in PROPERTIES}
#: the violation kinds of termination's two parts
PART_KINDS = {"no-stuck": ("stuck",), "arrival": ("late",)}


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
        h = self.protocol.rules.horizon_cells
        ruling = self.ruling
        out = {
            "protocol": self.protocol.name, "protocol_file": self.protocol.source,
            "set": self.configs.set_name, "verdict": str(self.verdict),
            "engines_agree": self.agree, "undecided_by": self.undecided(),
            "coverage": {**self.configs.coverage(),
                         "horizon": f"H = {h} cell times "
                                    f"({h * self.protocol.timing.ticks_per_cell} ticks)"},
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
    codes = {name: sem.EVENT_NAMES.index(name) for kinds in PART_KINDS.values() for name in kinds}
    parts = {part: Verdict.COUNTEREXAMPLE
             if np.isin(ex.status, [codes[k] for k in kinds]).any() else Verdict.PROVED
             for part, kinds in PART_KINDS.items()}
    return (EngineResult("explicit", verdicts, witnesses, int(ex.status.size),
                         time.perf_counter() - start, detail, parts), ex)


def _decisions(kinds: set[str]) -> tuple[dict[str, Verdict], dict[str, Verdict]]:
    """Property and part verdicts of an engine that saw the violation ``kinds``."""
    from aamverify.collaborative.reference import VIOLATIONS

    props = {p: Verdict.COUNTEREXAMPLE if any(VIOLATIONS.get(k) == p for k in kinds)
             else Verdict.PROVED for p in PROPERTIES}
    parts = {part: Verdict.COUNTEREXAMPLE if kinds & set(ks) else Verdict.PROVED
             for part, ks in PART_KINDS.items()}
    return props, parts


def reference_engine(protocol: Protocol, configs: Configs, workers: int = 1,
                     progress=None) -> EngineResult:
    """The reference interpreter over every play of the set (no kernel involved)."""
    from aamverify.collaborative.crosscheck import crosscheck

    check = crosscheck(protocol, configs, compare=False, workers=workers, progress=progress)
    kinds = set(check.outcomes) - {"ok"}
    verdicts, parts = _decisions(kinds)
    witnesses: dict[str, dict | None] = dict.fromkeys(PROPERTIES)
    for kind, (s, w, r) in sorted(check.first_of.items()):
        prop = _property_of(kind)
        if prop is not None and witnesses[prop] is None:
            witnesses[prop] = {"missions": configs.missions[s].tolist(), "timing": w,
                               "priority": r, "config": s}
    detail = (f"the plain-Python reference interpreter played all {check.plays:,} plays to the "
              f"end on {workers} worker(s): "
              + ", ".join(f"{k} {v:,}" for k, v in sorted(check.outcomes.items())))
    return EngineResult("reference", verdicts, witnesses, check.plays, check.wall_s, detail,
                        parts)


def _property_of(kind: str) -> str | None:
    from aamverify.collaborative.reference import VIOLATIONS

    return VIOLATIONS.get(kind)


def replay_counterexamples(protocol: Protocol, configs: Configs,
                           plays: dict[str, list[Play]]) -> EngineResult:
    """The reference interpreter on the other engines' counterexample plays only: a part it
    reproduces is a COUNTEREXAMPLE decided by a second engine; everything else it leaves
    UNKNOWN (it did not run over the set)."""
    from aamverify.collaborative import reference as ref
    from aamverify.collaborative.crosscheck import setup_of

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
            if _property_of(status) == prop:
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
          progress=None, workers: int = 1, reference_bar=None) -> CollaborativeReport:
    """Decide exclusivity, termination and legality of ``set_name`` with ``engines``.

    ``reference_bar(total)``, if given, is a context manager whose ``update(k)`` the reference
    engine calls as plays finish (a progress bar)."""
    configs = build(protocol, set_name, priorities, ids)
    results: list[EngineResult] = []
    ex = None
    for engine in engines:
        if engine == "explicit":
            res, ex = explicit_engine(protocol, configs)
        elif engine == "reference":
            if reference_bar is None:
                res = reference_engine(protocol, configs, workers)
            else:
                with reference_bar(configs.coverage()["plays"]) as bar:
                    res = reference_engine(protocol, configs, workers, bar.update)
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
    if "reference" not in engines and counterexamples:
        results.append(replay_counterexamples(protocol, configs, counterexamples))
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
    return CollaborativeReport(protocol, configs, tuple(results), ex, counterexamples, exported)


def _play_of_witness(configs: Configs, witness: dict) -> Play:
    """The play of a symbolic engine's witness (its missions located in the set)."""
    want = np.asarray(witness["missions"], dtype=np.int64)
    match = np.flatnonzero((configs.missions == want[None]).all(axis=(1, 2)))
    return Play(int(match[0]) if len(match) else -1, int(witness["timing"]),
                int(witness["priority"]))
