"""``prove coordination``: run the engines over an abstraction, replay their counterexamples,
apply the verdict rule.

Above the three methods (:mod:`.explicit`, :mod:`.z3_engine`, :mod:`.cpsat_engine`; none
imports another). Every counterexample an engine reports with a run is replayed through the
reference semantics (:func:`~.abstraction.is_run`, :func:`~.abstraction.is_lasso`): one that
does not replay is an engine's bug, demoted to UNKNOWN and named; one that does counts as the
``reference`` decision, so a real counterexample that only one solver finds is still decided
twice. The reference never decides PROVED.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

from aamverify.coordination.abstraction import (
    Abstraction,
    canonical,
    excluded,
    is_lasso,
    is_run,
)
from aamverify.coordination.cpsat_engine import cpsat_engine
from aamverify.coordination.explicit import MAX_STATES, explicit_engine
from aamverify.coordination.result import EngineResult, Witness
from aamverify.coordination.rule import MIN_ENGINES, Ruling, rule
from aamverify.coordination.vocabulary import PHASES, STATEMENTS
from aamverify.coordination.z3_engine import z3_engine
from aamverify.model import Model
from aamverify.verdict import Verdict

__all__ = ["ENGINES", "CoordinationReport", "prove", "replays"]

ENGINES = ("explicit", "z3", "cpsat")


def replays(ab: Abstraction, prop: str, w: Witness) -> bool:
    """Whether a counterexample run replays through the reference semantics."""
    run = canonical(w.states)
    if prop == "arrival":
        return w.loop is not None and is_lasso(ab, run, w.loop)
    return w.loop is None and is_run(ab, run) and not excluded(run[-1])


def _checked(ab: Abstraction, r: EngineResult) -> tuple[EngineResult, list[str]]:
    """``r`` with every counterexample whose run does not replay demoted to UNKNOWN."""
    verdicts, bad = dict(r.verdicts), []
    for prop, w in r.witnesses.items():
        if verdicts.get(prop) == Verdict.COUNTEREXAMPLE and w is not None \
                and not replays(ab, prop, w):
            verdicts[prop] = Verdict.UNKNOWN
            bad.append(f"{r.engine} {prop}")
    return dataclasses.replace(r, verdicts=verdicts), bad


def _reference(ab: Abstraction, results: tuple[EngineResult, ...]) -> EngineResult:
    """The reference semantics' decision: COUNTEREXAMPLE where some engine's run replays."""
    verdicts, witnesses = {}, {}
    for prop in ab.claims:
        found = [r.witnesses[prop] for r in results if r.verdicts.get(prop) ==
                 Verdict.COUNTEREXAMPLE and r.witnesses.get(prop) is not None]
        verdicts[prop] = Verdict.COUNTEREXAMPLE if found else Verdict.UNKNOWN
        witnesses[prop] = found[0] if found else None
    return EngineResult("reference", verdicts, witnesses, 0.0,
                        "replays the engines' counterexample runs (never decides PROVED)")


@dataclass(frozen=True)
class CoordinationReport:
    model: Model
    abstraction: Abstraction
    results: tuple[EngineResult, ...]
    ruling: Ruling
    rejected: tuple[str, ...]

    @property
    def verdict(self) -> Verdict:
        return self.ruling.verdict

    @property
    def agree(self) -> bool:
        return self.ruling.agree

    def summary(self) -> dict:
        ab = self.abstraction
        props = {}
        for prop, pv in self.ruling.properties.items():
            w = next((r.witnesses.get(prop) for r in self.results
                      if r.witnesses.get(prop) is not None), None)
            props[prop] = {"verdict": str(pv.verdict), "statement": STATEMENTS[prop],
                           "by_engine": {e: str(v) for e, v in pv.by_engine.items()},
                           "explain": pv.explain(),
                           "witness": None if w is None else _witness(w)}
        return {"verdict": str(self.verdict), "model_file": self.model.source,
                "coordination": dataclasses.asdict(self.model.coordination),
                "coverage": {**ab.to_json(), "priority_orders": "every strict order",
                             "destinations": "every partition of the aircraft",
                             "tenure_rounds": ab.tenure},
                "rule": f"each claimed property decided by at least {MIN_ENGINES} engines, "
                        "none contradicting; UNKNOWN otherwise",
                "properties": props, "engines_agree": self.agree,
                "rejected_witnesses": list(self.rejected),
                "engines": {r.engine: {"verdict": str(r.verdict), "wall_s": r.wall_s,
                                       "detail": r.detail, **r.figures}
                            for r in self.results}}


def _witness(w: Witness) -> dict:
    run = canonical(w.states)
    return {"loop": w.loop,
            "rounds": [[f"V{i} d{a.dest} r{a.rank} {PHASES[a.phase]} k{a.k} b{a.b}"
                        for i, a in enumerate(s)] for s in run]}


def prove(model: Model, ab: Abstraction, engines: tuple[str, ...] = ENGINES,
          time_limit: float = 60.0, max_states: int = MAX_STATES) -> CoordinationReport:
    """Run ``engines`` on ``ab``, replay their counterexamples, and rule."""
    results = []
    for name in engines:
        if name == "explicit":
            results.append(explicit_engine(ab, max_states))
        elif name == "z3":
            results.append(z3_engine(ab, time_limit))
        elif name == "cpsat":
            results.append(cpsat_engine(ab, time_limit))
        else:
            raise ValueError(f"unknown engine {name!r}")
    checked, rejected = [], []
    for r in results:
        c, bad = _checked(ab, r)
        checked.append(c)
        rejected += bad
    every = (*checked, _reference(ab, tuple(checked)))
    return CoordinationReport(model, ab, every, rule(every, ab.claims), tuple(rejected))
