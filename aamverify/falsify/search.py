"""Falsification: Hypothesis searches perturbed cases of any set for a property violation.

A *case* (:class:`~aamverify.flight.kinds.Case`) is a scenario of the set, the aircraft of it
that fly, and perturbations of the set's vocabulary (:mod:`aamverify.flight.perturbations`),
each within a range whose zero point is the paper's own scenario; :func:`search` draws them
(:mod:`aamverify.falsify.strategies`), flies and measures them
(:mod:`aamverify.falsify.margins`: every property's margin, negative exactly when violated).

The search runs Hypothesis in *rounds* (a fixed number of examples each, its own seed derived
from the search seed), which gives a wall-time budget; each round calls ``hypothesis.target``
with −margin so that, once half its examples have run, Hypothesis hill-climbs toward
violations, and its database carries the best examples (the Pareto front) into the next round.
A violation is shrunk by Hypothesis (fewest aircraft, smallest perturbations, lowest scenario
id); the search reports both the shrunk case and the worst margin seen. Workers run rounds in
parallel, each with a database of its own; the databases are merged at the end
(:func:`merge_databases`). A counterexample is written with its trajectory in the formats its
kind of flight gives (:func:`write_counterexample`).
"""

from __future__ import annotations

import json
import math
import os
import shutil
import time
from collections.abc import Callable, Generator, Iterator, Mapping
from contextlib import closing
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from hypothesis import HealthCheck, given, settings, target
from hypothesis import seed as hseed
from hypothesis.database import DirectoryBasedExampleDatabase

from aamverify.errors import InputError
from aamverify.exchange.formats import write
from aamverify.exchange.sources import Source, fly_source
from aamverify.execution.pool import pool_map
from aamverify.falsify.margins import Outcome, evaluate
from aamverify.falsify.strategies import case_strategy
from aamverify.flight.kinds import KINDS, Case, FlightSetup, setup_of, zero_case
from aamverify.flight.perturbations import DAA, PerturbationSpec
from aamverify.model import Model

__all__ = [
    "CELL_CASE_FORMATS",
    "DAA_CASE_FORMATS",
    "Found",
    "SearchResult",
    "check_property",
    "merge_databases",
    "parse_budget",
    "search",
    "write_counterexample",
]


def parse_budget(text: str) -> float:
    """``90s``, ``10m``, ``1h`` or plain seconds → seconds (> 0)."""
    units = {"s": 1.0, "m": 60.0, "h": 3600.0}
    t = text.strip().lower()
    mult = units.get(t[-1:])
    num = t[:-1] if mult is not None else t
    try:
        value = float(num) * (mult or 1.0)
    except ValueError:
        value = math.nan
    if not (value > 0 and math.isfinite(value)):
        raise InputError(f"--budget {text!r}: allowed a positive duration such as 90s, 10m, 1h")
    return value


def check_property(setup: FlightSetup, prop: str) -> str:
    """``prop`` if the set's kind has it, else one InputError naming its properties."""
    props = setup.flight_kind.properties
    if prop not in props:
        raise InputError(f"--property {prop!r}: set {setup.set_name} ({setup.flight_kind.doc}) "
                         f"allowed {', '.join(props)}")
    return prop


@dataclass(frozen=True)
class Found:
    """A case and what it did."""

    case: Case
    outcome: Outcome

    def to_json(self, prop: str) -> dict[str, Any]:
        o = self.outcome
        return {"case": self.case.to_json(), "property": prop, "margin": o.margins[prop],
                "margins": o.margins, "hmd_m": o.hmd_m, "hmd_time_s": o.hmd_time_s,
                "timeout": o.timeout, "excursion": o.excursion, "max_radius_m": o.max_radius_m,
                "n_arrived": o.n_arrived,
                "appeared_in_conflict": [
                    {"aircraft": a, "other": b, "separation_on_appearance_m": d0,
                     "closest_before_separating_m": dmin}
                    for a, b, d0, dmin in o.appeared_in_conflict.get(prop, ())]}

    def aircraft(self) -> str:
        """The aircraft the case flies, in words."""
        ac = self.case.aircraft
        if ac is None:
            return "all aircraft"
        intruder = ["intruder"] if KINDS[self.case.kind].fixed_intruder else []
        return "aircraft " + ", ".join([f"V{i}" for i in ac] + intruder)


@dataclass(frozen=True)
class RoundResult:
    """One round: the examples it tried (generated or replayed, up to and including its first
    violation), the shrinker's calls after that violation (its final replay of the shrunk case
    included), the lowest margin seen and the minimal counterexample, if one was found."""

    examples: int
    best: Found | None  # lowest margin seen
    shrunk: Found | None  # the minimal counterexample, if one was found
    shrink_steps: int = 0


@dataclass
class SearchResult:
    """What a search did and found."""

    set_name: str
    prop: str
    ranges: dict[str, tuple[float, float]]
    seed: int
    scenarios: tuple[int, ...] | None = None
    examples: int = 0
    shrink_steps: int = 0
    rounds: int = 0
    wall_s: float = 0.0
    best: Found | None = None
    counterexamples: list[Found] = field(default_factory=list)
    flies: str = "2 or more of its aircraft"
    perturbations: Mapping[str, PerturbationSpec] = field(default_factory=lambda: DAA)

    def statement(self) -> str:
        """What was searched, in one sentence."""
        vocab = self.perturbations
        active = [f"{n} in [{lo:g}, {hi:g}] {vocab[n].unit}"
                  for n, (lo, hi) in self.ranges.items()
                  if (lo, hi) != (vocab[n].zero,) * 2]
        ids = ("scenario ids" if not self.scenarios else
               f"scenarios {', '.join(map(str, self.scenarios))}")
        shrunk = f" and {self.shrink_steps} shrink steps" if self.shrink_steps else ""
        return (f"{self.examples} examples of {self.set_name} ({ids}, {self.flies}; "
                f"perturbations {'; '.join(active) or 'none'}) in {self.rounds} "
                f"rounds{shrunk}, {self.wall_s:.1f} s, seed {self.seed}, property {self.prop}")


class _Violation(AssertionError):
    """The property failed for the example (Hypothesis shrinks it)."""


_WORKER: dict[str, Any] = {}


def _init(model: Model, set_name: str, prop: str, ranges: dict[str, tuple[float, float]],
          seed: int, db_root: str | None, deadline: float | None, round_size: int,
          mutant: str | None, scenarios: tuple[int, ...] | None) -> None:
    _WORKER.update(model=model, setup=setup_of(model, set_name), prop=prop, ranges=ranges,
                   seed=seed, deadline=deadline, round_size=round_size, mutant=mutant,
                   scenarios=scenarios,
                   db=None if db_root is None else str(Path(db_root) / f"worker-{os.getpid()}"))


def _run_round(index: int) -> RoundResult:
    """One round of Hypothesis: ``round_size`` examples from its own seed."""
    w = _WORKER
    if w["deadline"] is not None and time.time() >= w["deadline"]:
        return RoundResult(0, None, None)
    prop, model, mutant, setup = w["prop"], w["model"], w["mutant"], w["setup"]
    # "n": examples tried until the first violation (inclusive); "shrink": calls after it,
    # which are Hypothesis's shrinker (report_multiple_bugs=False stops generation there)
    state: dict[str, Any] = {"n": 0, "shrink": 0, "best": None, "last_fail": None}

    def body(case: Case) -> None:
        out = evaluate(model, case, mutant)
        state["shrink" if state["last_fail"] is not None else "n"] += 1
        f = Found(case, out)
        if state["best"] is None or out.margins[prop] < state["best"].outcome.margins[prop]:
            state["best"] = f
        target(-out.margins[prop], label=f"{prop} margin")
        if out.violated(prop):
            state["last_fail"] = f
            raise _Violation(f"{prop} margin {out.margins[prop]:.3f}")

    db = None if w["db"] is None else DirectoryBasedExampleDatabase(w["db"])
    strategy = case_strategy(setup, w["ranges"], w["scenarios"])
    # one database key per set, property, ranges and mutant (Hypothesis hashes the body)
    body._hypothesis_internal_add_digest = json.dumps(  # type: ignore[attr-defined]
        [setup.set_name, prop, sorted(w["ranges"].items()), mutant, w["scenarios"]]).encode()
    # the seed first: @seed drops the database of the settings it finds, these come after
    test = hseed(_round_seed(w["seed"], index))(given(strategy)(body))
    test = settings(max_examples=w["round_size"], database=db, deadline=None,
                    suppress_health_check=list(HealthCheck), report_multiple_bugs=False,
                    print_blob=False)(test)
    try:
        test()
    except _Violation:
        return RoundResult(state["n"], state["best"], state["last_fail"], state["shrink"])
    return RoundResult(state["n"], state["best"], None, state["shrink"])


def _round_seed(seed: int, index: int) -> int:
    return (seed * 1_000_003 + index * 7919) % (2**32)


def search(model: Model, set_name: str, prop: str, ranges: dict[str, tuple[float, float]],
           *, examples: int | None = None, budget_s: float | None = None, seed: int = 0,
           workers: int = 1, db_dir: str | os.PathLike[str] | None = None, round_size: int = 200,
           stop_at_first: bool = True, mutant: str | None = None,
           scenarios: tuple[int, ...] | None = None,
           progress: Callable[[SearchResult], object] | None = None) -> SearchResult:
    """Search a set of any kind for a violation of ``prop``: ``examples``
    in all, or rounds until ``budget_s`` seconds have passed (a round under way then runs to
    its end); ``ranges`` are over the set's perturbation vocabulary; ``scenarios`` restricts the
    scenario ids (e.g. a campaign's worst). Each worker keeps its own database under ``db_dir``
    (merged into ``db_dir/merged`` at the end)."""
    setup = setup_of(model, set_name)
    kind = setup.flight_kind
    check_property(setup, prop)
    unknown = sorted(set(ranges) - set(setup.vocabulary))
    if unknown:
        raise InputError(f"perturbation {unknown[0]!r} for {set_name}: allowed "
                         f"{', '.join(setup.vocabulary)}")
    if mutant is not None and mutant not in kind.mutants:
        raise InputError(f"mutant {mutant!r} for {set_name}: allowed "
                         f"{', '.join(kind.mutants) or 'none'}")
    fam = setup.family
    for sid in scenarios or ():
        fam.check_id(sid)
    if (examples is None) == (budget_s is None):
        raise InputError("give exactly one of examples or budget")
    res = SearchResult(set_name, prop, dict(ranges), seed, scenarios or None, flies=kind.flies,
                       perturbations=setup.vocabulary)
    start = time.time()
    deadline = None if budget_s is None else start + budget_s
    if examples is not None:
        n_rounds = max(1, math.ceil(examples / round_size))
        sizes = [min(round_size, examples - k * round_size) for k in range(n_rounds)]
        round_size = sizes[0]
        items: Iterator[int] = iter(range(n_rounds))
    else:
        items = iter(range(10**9))
    db_root = None if db_dir is None else str(db_dir)
    # compile the kernels before forking
    evaluate(model, zero_case(setup, scenarios[0] if scenarios else 0), mutant)
    init_args = (model, set_name, prop, dict(ranges), seed, db_root, deadline, round_size,
                 mutant, tuple(scenarios) if scenarios else None)
    with closing(_pool(workers, items, init_args)) as out:
        for r in out:
            res.rounds += r.examples > 0
            res.examples += r.examples
            res.shrink_steps += r.shrink_steps
            res.wall_s = time.time() - start
            if r.best is not None and (res.best is None or r.best.outcome.margins[prop]
                                       < res.best.outcome.margins[prop]):
                res.best = r.best
            if r.shrunk is not None:
                res.counterexamples.append(r.shrunk)
            if progress is not None:
                progress(res)
            if (res.counterexamples and stop_at_first) or (
                    deadline is not None and time.time() >= deadline):
                break
    res.wall_s = time.time() - start
    if db_root is not None:
        merge_databases(db_root, Path(db_root) / "merged")
    return res


def _pool(workers: int, items: Iterator[int], init_args: tuple[Any, ...]
          ) -> Generator[RoundResult, None, None]:
    return pool_map(_run_round, items, workers, _init, init_args, chunksize=1, ordered=False)


def merge_databases(root: str | os.PathLike[str], target: str | os.PathLike[str]) -> int:
    """Merge the worker databases under ``root`` (``worker-*``) into ``target``: a
    :class:`~hypothesis.database.DirectoryBasedExampleDatabase` is content-addressed (a folder
    per key, a file per value), so the union of the files is the merged database. Returns the
    number of entries in ``target``."""
    root_p, target_p = Path(root), Path(target)
    target_p.mkdir(parents=True, exist_ok=True)
    for wdir in sorted(root_p.glob("worker-*")):
        for f in wdir.rglob("*"):
            if f.is_file():
                dest = target_p / f.relative_to(wdir)
                dest.parent.mkdir(parents=True, exist_ok=True)
                if not dest.exists():
                    shutil.copy2(f, dest)
        shutil.rmtree(wdir)
    return sum(1 for f in target_p.rglob("*") if f.is_file())


#: The trajectory formats of a counterexample's folder: a DAA case's, a cell case's (DAIDALUS's
#: traffic file is a DAA encounter; the cell flights get their cells as GeoJSON polygons).
DAA_CASE_FORMATS = ("csv", "kml", "daa")
CELL_CASE_FORMATS = ("csv", "kml", "geojson")


def write_counterexample(model: Model, found: Found, prop: str, out_dir: str | os.PathLike[str],
                         stem: str, mutant: str | None = None) -> list[Path]:
    """A counterexample as ``stem.json`` (the case, replayable by
    :func:`~aamverify.falsify.margins.evaluate` and by ``aamverify export``, and what it did)
    plus its trajectory in :data:`DAA_CASE_FORMATS` (a DAA flight) or
    :data:`CELL_CASE_FORMATS` (a cell flight)."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    kind = KINDS[found.case.kind]
    flight = fly_source(model, Source(kind.source_kind,
                                      {"case": found.case.to_json(), "mutant": mutant}))
    paths = [out / f"{stem}.json"]
    data = found.to_json(prop) | {"mutant": mutant}
    paths[0].write_text(json.dumps(data, indent=2) + "\n", encoding="utf-8")
    formats = DAA_CASE_FORMATS if kind.daa_file else CELL_CASE_FORMATS
    for fmt in formats:
        p = out / f"{stem}.{fmt}"
        write(flight.trajectory, fmt, str(p), flight.names, model.airspace.anchor,
              title=f"{found.case.set_name} {prop} counterexample",
              lattice=flight.setup.family.lattice, held=flight.held())
        paths.append(p)
    return paths
