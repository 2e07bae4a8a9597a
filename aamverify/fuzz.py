"""Falsification: Hypothesis searches perturbed DAA scenarios for property violations.

A *case* is a scenario of a ``daa_u*`` set, the aircraft of it that fly (at least two; the
shrinker drops the others it can), and the perturbations of :data:`PERTURBATIONS`, each within
a documented range whose zero point is the paper's own scenario. :func:`evaluate` flies a case
(:func:`aamverify.sim.simulate` with a :class:`aamverify.sim.Perturbation`) and measures it;
each property has a *margin* that is negative exactly when it is violated:

- ``hmd``: exact HMD − 0.66 nmi (m);
- ``nmac``: exact HMD − 500 ft (m);
- ``timeout``: when every aircraft arrived, the timeout minus the last arrival (s); else minus
  the time the farthest aircraft still needed (its distance to go / its airspeed);
- ``excursion``: excursion radius − the largest distance from the centre (m).

:func:`search` runs Hypothesis in *rounds* (a fixed number of examples each, its own seed
derived from the search seed), which gives a wall-time budget; each round calls
``hypothesis.target`` with −margin so that, once half its examples have run, Hypothesis
hill-climbs toward violations, and its database carries the best examples (the Pareto front)
into the next round. A violation is shrunk by Hypothesis (fewest aircraft, smallest
perturbations, lowest scenario id); the search reports both the shrunk case and the worst
margin seen. Workers run rounds in parallel, each with a database of its own; the databases
are merged at the end (:func:`merge_databases`).
"""

from __future__ import annotations

import functools
import json
import math
import os
import shutil
import time
from collections.abc import Callable, Iterator
from contextlib import closing
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path

import numpy as np

from aamverify.errors import InputError
from aamverify.metrics import ScenarioMetrics, measure
from aamverify.model import Model
from aamverify.sim import Perturbation, Trajectory, simulate

__all__ = [
    "PERTURBATIONS",
    "PROPERTIES",
    "Case",
    "Outcome",
    "PerturbationSpec",
    "SearchResult",
    "case_strategy",
    "evaluate",
    "export_case",
    "merge_databases",
    "parse_budget",
    "parse_ranges",
    "search",
]

PROPERTIES = ("hmd", "nmac", "timeout", "excursion")


@dataclass(frozen=True)
class PerturbationSpec:
    """One perturbation: its documented range, the paper's value, whether it is per aircraft."""

    name: str
    unit: str
    lo: float
    hi: float
    zero: float
    per_aircraft: bool
    doc: str


PERTURBATIONS: dict[str, PerturbationSpec] = {s.name: s for s in (
    PerturbationSpec("delay_s", "s", 0.0, 120.0, 0.0, True,
                     "departure delay (rounded up to a decision instant)"),
    PerturbationSpec("speed_error_mps", "m/s", -4.44, 4.44, 0.0, True,
                     "airspeed error (±10 % of 44.4 m/s)"),
    PerturbationSpec("heading_error_deg", "deg", -15.0, 15.0, 0.0, True,
                     "initial heading error, clockwise"),
    PerturbationSpec("position_noise_m", "m", 0.0, 200.0, 0.0, False,
                     "standard deviation per axis of the position error the DAA sees"),
    PerturbationSpec("velocity_noise_mps", "m/s", 0.0, 5.0, 0.0, False,
                     "standard deviation per axis of the velocity error the DAA sees"),
    PerturbationSpec("wind_speed_mps", "m/s", 0.0, 15.0, 0.0, False, "constant wind speed"),
    PerturbationSpec("wind_from_deg", "deg", 0.0, 360.0, 0.0, False,
                     "direction the wind blows from, clockwise from North"),
    PerturbationSpec("decision_period_s", "s", 0.5, 2.0, 1.0, False,
                     "decision period Δt (capture radius v·Δt follows)"),
)}


def parse_ranges(items: list[str] | None) -> dict[str, tuple[float, float]]:
    """``NAME=LO:HI`` overrides over the documented ranges (the default for every name)."""
    ranges = {n: (s.lo, s.hi) for n, s in PERTURBATIONS.items()}
    for item in items or ():
        name, sep, rng = item.partition("=")
        if name not in PERTURBATIONS:
            raise InputError(f"--perturb {item!r}: unknown perturbation {name!r}: allowed "
                             f"{', '.join(PERTURBATIONS)}")
        spec = PERTURBATIONS[name]
        lo_s, sep2, hi_s = rng.partition(":")
        try:
            lo, hi = float(lo_s), float(hi_s)
        except ValueError:
            lo = hi = math.nan
        if not sep or not sep2 or not (spec.lo <= lo <= hi <= spec.hi):
            raise InputError(f"--perturb {item!r}: allowed {name}=LO:HI with "
                             f"{spec.lo:g} <= LO <= HI <= {spec.hi:g} ({spec.unit})")
        ranges[name] = (lo, hi)
    return ranges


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


# --- cases and their evaluation ----------------------------------------------------------------


@dataclass(frozen=True)
class Case:
    """One perturbed scenario: which aircraft fly and the perturbation values (JSON-able)."""

    set_name: str
    scenario: int
    aircraft: tuple[int, ...]
    values: dict = field(default_factory=dict)  # name -> float, or tuple per flying aircraft
    noise_seed: int = 0

    def to_json(self) -> dict:
        d = asdict(self)
        d["aircraft"] = list(self.aircraft)
        d["values"] = {k: list(v) if isinstance(v, tuple) else v for k, v in self.values.items()}
        return d

    @staticmethod
    def from_json(d: dict) -> Case:
        values = {k: tuple(v) if isinstance(v, list) else v for k, v in d["values"].items()}
        return Case(d["set_name"], int(d["scenario"]), tuple(d["aircraft"]), values,
                    int(d.get("noise_seed", 0)))

    def value(self, name: str):
        spec = PERTURBATIONS[name]
        v = self.values.get(name)
        if v is None:
            return (spec.zero,) * len(self.aircraft) if spec.per_aircraft else spec.zero
        return v


@dataclass(frozen=True)
class Outcome:
    """A case flown and measured: the margins of every property (negative = violated)."""

    margins: dict[str, float]
    hmd_m: float
    hmd_time_s: float
    timeout: bool
    excursion: bool
    max_radius_m: float
    n_arrived: int

    def violated(self, prop: str) -> bool:
        return self.margins[prop] < 0.0


def perturbation_of(case: Case) -> Perturbation:
    """The simulator's :class:`Perturbation` of a case (degrees to radians, wind from
    speed and direction)."""
    ws, wf = float(case.value("wind_speed_mps")), math.radians(float(case.value("wind_from_deg")))
    wind = (-ws * math.sin(wf), -ws * math.cos(wf)) if ws > 0 else (0.0, 0.0)
    n = len(case.aircraft)
    return Perturbation(
        delay_s=tuple(float(v) for v in case.value("delay_s")),
        speed_error_mps=tuple(float(v) for v in case.value("speed_error_mps")),
        heading_error_rad=tuple(math.radians(float(v)) for v in case.value("heading_error_deg")),
        position_noise_m=(float(case.value("position_noise_m")),) * n,
        velocity_noise_mps=(float(case.value("velocity_noise_mps")),) * n,
        wind_mps=wind, noise_seed=case.noise_seed)


@functools.lru_cache(maxsize=16)
def _setup(model: Model, set_name: str, decision_period_s: float, mutant: str | None):
    from aamverify.campaign import daa_setup

    setup = daa_setup(model, set_name)
    if decision_period_s != setup.flight.decision_period_s:
        fp = replace(setup.flight, decision_period_s=decision_period_s,
                     capture_radius_m=setup.flight.speed_mps * decision_period_s)
        setup = replace(setup, flight=fp)
    if mutant == "no-resolutions":
        from aamverify.daa.params import P_DTHR

        p = setup.daa_params.copy()
        p[P_DTHR] = 1e-3  # a well-clear of 1 mm: never an alert, so never a resolution
        setup = replace(setup, daa_params=p)
    elif mutant is not None:
        raise InputError(f"mutant {mutant!r}: allowed no-resolutions")
    return setup


def fly_case(model: Model, case: Case, mutant: str | None = None
             ) -> tuple[object, Trajectory, ScenarioMetrics]:
    """``(setup, trajectory, metrics)`` of a case."""
    setup = _setup(model, case.set_name, float(case.value("decision_period_s")), mutant)
    scenario = setup.family.unrank(case.scenario)
    c = setup.family.lattice.centroids
    o = c[[scenario.origins[i] for i in case.aircraft]]
    d = c[[scenario.destinations[i] for i in case.aircraft]]
    traj = simulate(o, d, setup.flight, setup.guidance, setup.daa_params, perturbation_of(case))
    return setup, traj, measure(traj, setup.metrics)


def evaluate(model: Model, case: Case, mutant: str | None = None) -> Outcome:
    """Fly and measure a case; every property's margin."""
    setup, traj, m = fly_case(model, case, mutant)
    mp = setup.metrics
    if traj.arrived.all():
        t_margin = setup.flight.timeout_s - float(traj.end_time_s.max())
    else:
        last = traj.state[traj.end_step, np.arange(traj.n_aircraft), :2]
        togo = np.hypot(*(last - traj.destinations).T) / traj.speed
        t_margin = -float(togo[~traj.arrived].max())
    hmd = m.hmd_m if math.isfinite(m.hmd_m) else 1e9
    margins = {"hmd": hmd - mp.hmd_violation_m, "nmac": hmd - mp.nmac_m, "timeout": t_margin,
               "excursion": mp.excursion_radius_m - m.max_radius_m}
    return Outcome(margins, m.hmd_m, m.hmd_time_s, m.timeout, m.excursion, m.max_radius_m,
                   int(m.arrived.sum()))


# --- the Hypothesis strategy -----------------------------------------------------------------


def case_strategy(set_name: str, n_scenarios: int, n_aircraft: int,
                  ranges: dict[str, tuple[float, float]],
                  scenarios: tuple[int, ...] | None = None):
    """Cases of a set: a scenario id (shrinks toward 0; or one of ``scenarios``, shrinking
    toward the first), at least two of its aircraft (shrinks toward fewer), then each
    perturbation within ``ranges`` as an offset from its zero point (shrinks toward the paper's
    value, or the range's nearest end)."""
    from hypothesis import strategies as st

    ids = st.integers(0, n_scenarios - 1) if not scenarios else st.sampled_from(scenarios)

    def value(name: str):
        spec = PERTURBATIONS[name]
        lo, hi = ranges[name]
        if lo == hi:
            return st.just(lo)
        return st.floats(lo - spec.zero, hi - spec.zero, allow_nan=False).map(
            lambda x, z=spec.zero: x + z)

    @st.composite
    def draw_case(draw) -> Case:
        sid = draw(ids)
        ac = tuple(sorted(draw(st.lists(st.integers(0, n_aircraft - 1), min_size=2,
                                        max_size=n_aircraft, unique=True))))
        values = {}
        for name, spec in PERTURBATIONS.items():
            if spec.per_aircraft:
                values[name] = tuple(draw(value(name)) for _ in ac)
            else:
                values[name] = draw(value(name))
        noisy = values["position_noise_m"] > 0 or values["velocity_noise_mps"] > 0
        seed = draw(st.integers(0, 2**32 - 1)) if noisy else 0
        return Case(set_name, sid, ac, values, seed)

    return draw_case()


# --- the search ------------------------------------------------------------------------------


@dataclass(frozen=True)
class Found:
    """A case and what it did."""

    case: Case
    outcome: Outcome

    def to_json(self, prop: str) -> dict:
        o = self.outcome
        return {"case": self.case.to_json(), "property": prop, "margin": o.margins[prop],
                "margins": o.margins, "hmd_m": o.hmd_m, "hmd_time_s": o.hmd_time_s,
                "timeout": o.timeout, "excursion": o.excursion, "max_radius_m": o.max_radius_m,
                "n_arrived": o.n_arrived}


@dataclass(frozen=True)
class RoundResult:
    examples: int
    best: Found | None  # lowest margin seen
    shrunk: Found | None  # the minimal counterexample, if one was found


@dataclass
class SearchResult:
    """What a search did and found."""

    set_name: str
    prop: str
    ranges: dict[str, tuple[float, float]]
    seed: int
    scenarios: tuple[int, ...] | None = None
    examples: int = 0
    rounds: int = 0
    wall_s: float = 0.0
    best: Found | None = None
    counterexamples: list[Found] = field(default_factory=list)

    def statement(self) -> str:
        """What was searched, in one sentence."""
        active = [f"{n} in [{lo:g}, {hi:g}] {PERTURBATIONS[n].unit}"
                  for n, (lo, hi) in self.ranges.items()
                  if (lo, hi) != (PERTURBATIONS[n].zero,) * 2]
        ids = ("scenario ids" if not self.scenarios else
               f"scenarios {', '.join(map(str, self.scenarios))}")
        return (f"{self.examples} examples of {self.set_name} ({ids}, 2 or more of its "
                f"aircraft; perturbations {'; '.join(active) or 'none'}) in {self.rounds} "
                f"rounds, {self.wall_s:.1f} s, seed {self.seed}, property {self.prop}")


class _Violation(AssertionError):
    """The property failed for the example (Hypothesis shrinks it)."""


_WORKER: dict = {}


def _init(model: Model, set_name: str, prop: str, ranges: dict, seed: int, db_root: str | None,
          deadline: float | None, round_size: int, mutant: str | None,
          scenarios: tuple[int, ...] | None) -> None:
    from aamverify.campaign import daa_family

    fam = daa_family(model, set_name)
    _WORKER.update(model=model, set_name=set_name, prop=prop, ranges=ranges, seed=seed,
                   deadline=deadline, round_size=round_size, mutant=mutant, scenarios=scenarios,
                   count=fam.count, n=fam.n_aircraft,
                   db=None if db_root is None else str(Path(db_root) / f"worker-{os.getpid()}"))


def _run_round(index: int) -> RoundResult:
    """One round of Hypothesis: ``round_size`` examples from its own seed."""
    from hypothesis import HealthCheck, given, settings, target
    from hypothesis import seed as hseed
    from hypothesis.database import DirectoryBasedExampleDatabase

    w = _WORKER
    if w["deadline"] is not None and time.time() >= w["deadline"]:
        return RoundResult(0, None, None)
    prop, model, mutant = w["prop"], w["model"], w["mutant"]
    state: dict = {"n": 0, "best": None, "last_fail": None}

    def body(case: Case) -> None:
        out = evaluate(model, case, mutant)
        state["n"] += 1
        f = Found(case, out)
        if state["best"] is None or out.margins[prop] < state["best"].outcome.margins[prop]:
            state["best"] = f
        target(-out.margins[prop], label=f"{prop} margin")
        if out.violated(prop):
            state["last_fail"] = f
            raise _Violation(f"{prop} margin {out.margins[prop]:.3f}")

    db = None if w["db"] is None else DirectoryBasedExampleDatabase(w["db"])
    strategy = case_strategy(w["set_name"], w["count"], w["n"], w["ranges"], w["scenarios"])
    # one database key per set, property, ranges and mutant (Hypothesis hashes the body)
    body._hypothesis_internal_add_digest = json.dumps(  # type: ignore[attr-defined]
        [w["set_name"], prop, sorted(w["ranges"].items()), mutant, w["scenarios"]]).encode()
    # the seed first: @seed drops the database of the settings it finds, these come after
    test = hseed(_round_seed(w["seed"], index))(given(strategy)(body))
    test = settings(max_examples=w["round_size"], database=db, deadline=None,
                    suppress_health_check=list(HealthCheck), report_multiple_bugs=False,
                    print_blob=False)(test)
    try:
        test()
    except _Violation:
        return RoundResult(state["n"], state["best"], state["last_fail"])
    return RoundResult(state["n"], state["best"], None)


def _round_seed(seed: int, index: int) -> int:
    return (seed * 1_000_003 + index * 7919) % (2**32)


def search(model: Model, set_name: str, prop: str, ranges: dict[str, tuple[float, float]],
           *, examples: int | None = None, budget_s: float | None = None, seed: int = 0,
           workers: int = 1, db_dir: str | os.PathLike | None = None, round_size: int = 200,
           stop_at_first: bool = True, mutant: str | None = None,
           scenarios: tuple[int, ...] | None = None,
           progress: Callable[[SearchResult], object] | None = None) -> SearchResult:
    """Search for a violation of ``prop``: ``examples`` in all, or rounds until ``budget_s``
    seconds have passed (a round under way then runs to its end); ``scenarios`` restricts the
    scenario ids (e.g. a campaign's worst). Each worker keeps its own database under ``db_dir``
    (merged into ``db_dir/merged`` at the end)."""
    from aamverify.campaign import daa_family

    if prop not in PROPERTIES:
        raise InputError(f"property {prop!r}: allowed {', '.join(PROPERTIES)}")
    fam = daa_family(model, set_name)
    for sid in scenarios or ():
        fam.check_id(sid)
    if (examples is None) == (budget_s is None):
        raise InputError("give exactly one of examples or budget")
    res = SearchResult(set_name, prop, dict(ranges), seed, scenarios or None)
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
    evaluate(model, Case(set_name, 0, (0, 1)), mutant)
    init_args = (model, set_name, prop, dict(ranges), seed, db_root, deadline, round_size,
                 mutant, tuple(scenarios) if scenarios else None)
    with closing(_pool(workers, items, init_args)) as out:
        for r in out:
            res.rounds += r.examples > 0
            res.examples += r.examples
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


def _pool(workers: int, items: Iterator[int], init_args: tuple) -> Iterator[RoundResult]:
    from aamverify.parallel import pool_map

    return pool_map(_run_round, items, workers, _init, init_args, chunksize=1, ordered=False)


def merge_databases(root: str | os.PathLike, target: str | os.PathLike) -> int:
    """Merge the worker databases under ``root`` (``worker-*``) into ``target``: a
    :class:`~hypothesis.database.DirectoryBasedExampleDatabase` is content-addressed (a folder
    per key, a file per value), so the union of the files is the merged database. Returns the
    number of entries in ``target``."""
    root, target = Path(root), Path(target)
    target.mkdir(parents=True, exist_ok=True)
    for wdir in sorted(root.glob("worker-*")):
        for f in wdir.rglob("*"):
            if f.is_file():
                dest = target / f.relative_to(wdir)
                dest.parent.mkdir(parents=True, exist_ok=True)
                if not dest.exists():
                    shutil.copy2(f, dest)
        shutil.rmtree(wdir)
    return sum(1 for f in target.rglob("*") if f.is_file())


def write_counterexample(model: Model, found: Found, prop: str, out_dir: str | os.PathLike,
                         stem: str, mutant: str | None = None) -> list[Path]:
    """A counterexample as ``stem.json`` (the case, replayable by :func:`evaluate`, and what it
    did) plus its trajectory as ``stem.csv``, ``stem.kml`` and ``stem.daa``."""
    from aamverify.export import FORMATS, write

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    _, traj, _ = fly_case(model, found.case, mutant)
    names = [f"V{i}" for i in found.case.aircraft]
    paths = [out / f"{stem}.json"]
    data = found.to_json(prop) | {"mutant": mutant}
    paths[0].write_text(json.dumps(data, indent=2) + "\n", encoding="utf-8")
    for fmt in FORMATS:
        p = out / f"{stem}.{fmt}"
        write(traj, fmt, str(p), names, title=f"{found.case.set_name} {prop} counterexample")
        paths.append(p)
    return paths


def export_case(model, case_file: str, fmt: str, path: str,
                reference: tuple[float, float] | None = None) -> str:
    """Replay a fuzz counterexample file (``counterexample-K.json`` of ``aamverify fuzz``) and
    write its trajectory as ``fmt``; returns a one-line description of the case."""
    from aamverify.export import FORMATS, REFERENCE_LAT_LON, write

    if fmt not in FORMATS:
        raise InputError(f"--format {fmt!r}: allowed {', '.join(FORMATS)}")
    try:
        data = json.loads(Path(case_file).read_text(encoding="utf-8"))
        case = Case.from_json(data["case"])
    except (OSError, ValueError, KeyError, TypeError) as exc:
        raise InputError(f"--case {case_file}: not a counterexample file of aamverify fuzz "
                         f"({type(exc).__name__}: {exc})") from None
    _, traj, m = fly_case(model, case, data.get("mutant"))
    write(traj, fmt, path, [f"V{i}" for i in case.aircraft], reference or REFERENCE_LAT_LON,
          title=f"{case.set_name} scenario {case.scenario} counterexample (aamverify)")
    return (f"{case.set_name} scenario {case.scenario}, aircraft {list(case.aircraft)}, "
            f"HMD {m.hmd_m:.3f} m")
