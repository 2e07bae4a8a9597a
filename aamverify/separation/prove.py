"""``prove separation``: the discrete exclusivity, the tracking tube and the geometric lemma
composed into a separation bound D (docs/separation.md).

The bound is ``D = D_ref − 2·w``: ``D_ref`` the least distance of two *reference* paths in the
relations exclusive schedules allow (the lemma: every neighbour and same-cell pair decided by
Z3 and by arb branch-and-bound, cells two or more apart by containment in the cell's inscribed
disc, decided by both as well), ``w`` the tube width over the set's own routes (every route's
flight bounded by validated flights in two encodings: real arb balls and complex acb balls, or
mpmath intervals). A part only one engine decides is UNKNOWN, and so is the bound.
"""

from __future__ import annotations

import glob
import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from fractions import Fraction

import pyarrow.parquet as pq

from aamverify.execution.pool import pool_map
from aamverify.flight.kinds import FlightSetup
from aamverify.separation import lemma_arb, lemma_z3
from aamverify.separation.relations import (
    Pair,
    Relation,
    intruder_offsets,
    mirror,
    same_phase_pairs,
)
from aamverify.separation.routes import SetRoutes
from aamverify.separation.shapes import Geometry, Shape, all_shapes, by_ends, rotation_slack
from aamverify.separation.tube_model import Tracker
from aamverify.separation.tube_routes import DEFAULT_ENGINES, SetTube, prove_set_tube
from aamverify.verdict import Verdict

__all__ = ["FACTS", "TUBE_FACTS", "LemmaResult", "SeparationResult", "intruder_timing",
           "prove_lemma", "prove_separation"]

#: The facts each step uses and where each is proved.
FACTS: dict[str, tuple[str, ...]] = {
    "strategic_u": (
        "same slot, distinct cells; no swap: check_plan (shared-cell, swap) and Z3 in "
        "`prove strategic`; every flown plan re-checked by check_plan (flight.schedules)",),
    "collab_u": (
        "holds of one cell disjoint, no opposite crossing at one instant: W-res, W-edge, "
        "`prove collaborative` (explicit + Z3 + CP-SAT inductions); all depart at t = 0, so "
        "every centroid time is a multiple of T (same phase)",),
    "collab_rec": (
        "regulars: as collab_u (W-res, W-edge), same phase; intruder: its centroid times are "
        "30 s + 40 s·k + n·T (flight.schedules), not aligned with the regulars': W-res at the "
        "played ticks, carried to the real attempt times by collaborative/timing.py's case "
        "analysis (the offset relation, one lemma per offset)",),
}


#: The facts the tube over a set's routes uses (every set).
TUBE_FACTS: tuple[str, ...] = (
    "routes: every scenario's schedules (plans, plays) turned into (phase, turns) "
    "(separation/routes.py); calm air and nominal speed, so a flight's error against its "
    "reference depends on nothing else (the tracker's cost is invariant under rotation and "
    "translation of the state and its reference)",
    "tube: each route's real-arithmetic closed loop from error 0 bounded at every instant by "
    "validated flights in two encodings: real arb balls and complex acb balls (or mpmath "
    "intervals) (separation/tube_flight_*.py)",)


@dataclass
class LemmaResult:
    """The lemma for one relation: per engine, pairs decided / total; the first
    counterexample (pair names, phase, distance) if any."""
    relation: str
    d: float
    pairs: int
    decided: dict[str, int] = field(default_factory=dict)
    counterexample: tuple[str, str, float, float] | None = None
    contained: dict[str, bool] = field(default_factory=dict)
    seconds: dict[str, float] = field(default_factory=dict)

    @property
    def verdict(self) -> Verdict:
        if self.counterexample is not None:
            return Verdict.COUNTEREXAMPLE
        ok = (len(self.decided) == 2 and all(v == self.pairs for v in self.decided.values())
              and len(self.contained) == 2 and all(self.contained.values()))
        return Verdict.PROVED if ok else Verdict.UNKNOWN


def prove_lemma(g: Geometry, d: float, rel: Relation | list[Relation],
                z3_budget_s: float = 60.0, limit: int | None = None,
                names: tuple[str, ...] | None = None, label: str | None = None,
                workers: int = 1) -> LemmaResult:
    """Decide "two reference paths in ``rel`` are at least ``d`` apart" with both engines;
    a list of relations (one per offset) is one lemma. ``limit``/``names``: only the first
    pairs / the pairs of these shapes (a small instance). Z3 stops at ``z3_budget_s``; the pairs
    it did not reach stay undecided by it. The pairs are shared out among ``workers``."""
    rels = rel if isinstance(rel, list) else [rel]
    shapes = all_shapes(g)
    if names is not None:
        shapes = tuple(s for s in shapes if s.name in names)
    cases = [(p, r.offset) for r in rels for p in same_phase_pairs(shapes, r, g.spacing)]
    cases = cases[:limit]
    res = LemmaResult(label or rels[0].name, d, len(cases))
    rho = g.spacing / 2 + 1e-3
    far = Fraction(d) + 2 * Fraction(rho)
    # cells two or more apart: centroids at least S·√3 apart, each point within rho of its own
    far_ok = far * far <= 3 * Fraction(g.spacing) ** 2
    for name, eng, budget in (("arb", lemma_arb, None), ("z3", lemma_z3, z3_budget_s)):
        t0 = time.perf_counter()
        res.contained[name] = far_ok and all(eng.contained(s, g, rho) for s in shapes)
        d_case = d
        if name == "z3":  # one case per mirror image pair, decided a hair further apart
            todo, slack = _mirrored(cases, all_shapes(g), g)
            d_case = math.nextafter(d + 2 * slack, math.inf)
        else:
            todo = [_Case(p, o, ((p, o),)) for p, o in cases]
        if name == "z3" and len(rels) > 1:
            # one Z3 call per pair of shapes with every offset the rules allow it
            groups: dict[tuple[str, str, int], list[_Case]] = {}
            for c in todo:
                groups.setdefault((c.pair.a.name, c.pair.b.name, c.pair.north), []).append(c)
            jobs = list(groups.values())
        else:
            jobs = [[c] for c in todo]
        deadline = None if budget is None else time.time() + budget
        step = max(1, len(jobs) // (8 * max(1, workers)))
        items = [(name, jobs[i:i + step], g, d, d_case, deadline)
                 for i in range(0, len(jobs), step)]
        n = 0
        for got, cex in pool_map(_decide, items, workers, chunksize=1):
            n += got
            if cex is not None and res.counterexample is None:
                res.counterexample = cex
        res.decided[name] = n
        res.seconds[name] = time.perf_counter() - t0
    return res


@dataclass(frozen=True)
class _Case:
    """One case Z3 or arb decides and the cases of the lemma it stands for (itself, and for
    Z3 its mirror image too)."""
    pair: Pair
    offset: float
    stands_for: tuple[tuple[Pair, float], ...]


def _mirrored(cases: list[tuple[Pair, float]], shapes: tuple[Shape, ...], g: Geometry
              ) -> tuple[list[_Case], float]:
    """The cases with each mirror image pair (:func:`~aamverify.separation.relations.mirror`)
    kept once, and the slack a kept case must be decided with to stand for its image."""
    slack = rotation_slack(shapes, g)
    ends = by_ends(shapes)

    def key(p: Pair, o: float) -> tuple:
        return p.a.name, p.b.name, p.north, o

    kept: dict[tuple, tuple[Pair, float, list[tuple[Pair, float]]]] = {}
    for p, o in cases:
        q, back = mirror(p, o, ends)
        rep = (p, o) if key(p, o) <= key(q, back) else (q, back)
        kept.setdefault(key(*rep), (rep[0], rep[1], []))[2].append((p, o))
    return [_Case(p, o, tuple(of)) for p, o, of in kept.values()], slack


def _decide(item: tuple) -> tuple[int, tuple[str, str, float, float] | None]:
    """One engine on a chunk of jobs (each: the cases of one pair of shapes, decided in one
    call when there are several, at ``d_case``): the lemma's cases proved and the first
    counterexample, stopping at the wall-clock ``deadline``. A job not proved whose cases stand
    for others, or were decided further apart than ``d``, is decided again case by case at
    ``d`` (so a counterexample is always one of the lemma's own cases, at its own bound)."""
    name, jobs, g, d, d_case, deadline = item
    n, cex = 0, None
    for job in jobs:
        if deadline is not None and time.time() > deadline:
            break
        p = job[0].pair
        if len(job) > 1:
            a = lemma_z3.decide_offsets(p.a, p.b, g, d_case, [c.offset for c in job],
                                        north=p.north)
        else:
            a = (lemma_arb if name == "arb" else lemma_z3).decide_pair(p, g, d_case,
                                                                      job[0].offset)
        if a.verdict == "PROVED":
            n += sum(len(c.stands_for) for c in job)
            continue
        own = d_case == d and all(c.stands_for == ((c.pair, c.offset),) for c in job)
        if own and (len(job) == 1 or a.verdict == "COUNTEREXAMPLE"):
            if a.verdict == "COUNTEREXAMPLE" and cex is None:
                cex = (p.a.name, p.b.name, float(a.s or 0.0), float(a.found or 0.0))
            continue
        # one offset unsettled, or a mirror image not proved: each case on its own, at d
        alone = [[_Case(q, o, ((q, o),))] for c in job for q, o in c.stands_for]
        got, sub = _decide((name, alone, g, d, d, deadline))
        n += got
        cex = cex or sub
    return n, cex


@dataclass
class SeparationResult:
    """The composed answer for one set."""
    set_name: str
    verdict: Verdict
    d_ref: float
    lemmas: list[LemmaResult]
    tube: SetTube
    facts: tuple[str, ...]
    unknown: list[str]

    @property
    def d(self) -> float | None:
        """The proved bound D = D_ref − 2·w (m), None unless PROVED."""
        if self.verdict is not Verdict.PROVED or self.tube.width is None:
            return None
        return self.d_ref - 2.0 * self.tube.width


def intruder_timing(setup: FlightSetup) -> tuple[float, float, float, float, int]:
    """``collab_rec``'s intruder timing the offset relation needs, ``(T, v, appearance, wait,
    H)``: the model file's, with the horizon H of the protocol the set flies (R9: its attempts
    stop there; 0 for a set with no protocol)."""
    m = setup.model
    horizon = 0 if setup.protocol is None else int(setup.protocol.rules.horizon_cells)
    return (m.cell_time_s, m.aircraft.ground_speed_mps, m.intruder.appear_time_s,
            m.intruder.retry_wait_s, horizon)


def relations_of(set_name: str, intruder: tuple[float, float, float, float, int] | None = None
                 ) -> list[tuple[str, list[Relation]]]:
    """The lemmas a set needs: (label, relations). ``intruder``: (T, v, appearance, wait, H)
    of ``collab_rec``'s intruder."""
    same = ("same-phase", [Relation("same-phase")])
    if set_name in ("strategic_u", "collab_u"):
        return [same]
    if set_name == "collab_rec":
        if intruder is None:
            raise ValueError("collab_rec needs the intruder's timing")
        offs = intruder_offsets(*intruder)
        return [same, ("intruder-offsets", [Relation(f"offset {o:.1f} m", o) for o in offs])]
    raise ValueError(f"no separation relation for set {set_name!r}")


def prove_separation(set_name: str, g: Geometry, d_ref: float, routes: SetRoutes,
                     tracker: Tracker, z3_budget_s: float = 60.0, limit: int | None = None,
                     intruder: tuple[float, float, float, float, int] | None = None,
                     tube_width: float | None = None,
                     tube_engines: tuple[str, ...] = DEFAULT_ENGINES, workers: int = 1,
                     progress: Callable[[int], None] | None = None) -> SeparationResult:
    """The composed proof for a set: lemma per relation, the tube over the set's ``routes``
    (``tube_width``: a width to check; None: the engines' bound), and what is left UNKNOWN.
    The tube counts only when PROVED (two engines); a refuted tube width leaves the bound
    UNKNOWN (it refutes the width, not the separation). ``progress``: the tube's routes done."""
    lemmas = [prove_lemma(g, d_ref, rels, z3_budget_s, limit, label=label, workers=workers)
              for label, rels in relations_of(set_name, intruder)]
    tube = prove_set_tube(routes, tracker, g.spacing, tube_engines, tube_width, workers,
                          progress)
    unknown = []
    for lem in lemmas:
        if lem.verdict is Verdict.UNKNOWN:
            short = [f"{k} {v}/{lem.pairs}" for k, v in lem.decided.items() if v < lem.pairs]
            unknown.append(f"lemma ({lem.relation}): pairs decided " + ", ".join(short))
    if tube.verdict is not Verdict.PROVED:
        unknown.append(f"tube ({tube.verdict.value}): {tube.reason}")
    parts = [lem.verdict for lem in lemmas]
    parts.append(Verdict.PROVED if tube.verdict is Verdict.PROVED else Verdict.UNKNOWN)
    if limit is not None:  # a small instance never answers for the set
        unknown.append(f"small instance: only the first {limit} pairs of each lemma and the "
                       f"routes of the first {routes.scenarios} scenarios")
        parts.append(Verdict.UNKNOWN)
    return SeparationResult(set_name, Verdict.combine(parts), d_ref, lemmas, tube,
                            FACTS[set_name] + TUBE_FACTS, unknown)


def committed_hmd(root: str, set_name: str) -> tuple[int, float, float]:
    """Rows, least HMD (m) and largest tracking error (m) of a set's committed study rows
    (``reports/study/<set>/chunks/*.parquet``): a proved D must not exceed the HMD, a proved
    tube width must cover the tracking error."""
    files = sorted(glob.glob(f"{root}/reports/study/{set_name}/chunks/*.parquet"))
    if not files:
        raise FileNotFoundError(f"no committed rows for {set_name}")
    n, least, track = 0, float("inf"), 0.0
    for f in files:
        tab = pq.read_table(f, columns=["hmd_m", "track_error_m"])
        col = tab["hmd_m"].to_numpy()
        n += len(col)
        least = min(least, float(col.min()))
        track = max(track, float(tab["track_error_m"].to_numpy().max()))
    return n, least, track
