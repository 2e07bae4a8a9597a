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
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from fractions import Fraction

import pyarrow.parquet as pq

from aamverify.execution.pool import pool_map
from aamverify.flight.kinds import FlightSetup
from aamverify.separation import lemma_arb, lemma_z3
from aamverify.separation.relations import Relation, intruder_offsets, same_phase_pairs
from aamverify.separation.routes import SetRoutes
from aamverify.separation.shapes import Geometry, all_shapes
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
        if name == "z3" and len(rels) > 1:
            # one Z3 call per pair of shapes with every offset the rules allow it
            groups: dict[tuple[str, str, int], list] = {}
            for p, offset in cases:
                groups.setdefault((p.a.name, p.b.name, p.north), []).append((p, offset))
            jobs = list(groups.values())
        else:
            jobs = [[c] for c in cases]
        deadline = None if budget is None else time.time() + budget
        step = max(1, len(jobs) // (8 * max(1, workers)))
        items = [(name, jobs[i:i + step], g, d, deadline) for i in range(0, len(jobs), step)]
        n = 0
        for got, cex in pool_map(_decide, items, workers, chunksize=1):
            n += got
            if cex is not None and res.counterexample is None:
                res.counterexample = cex
        res.decided[name] = n
        res.seconds[name] = time.perf_counter() - t0
    return res


def _decide(item: tuple) -> tuple[int, tuple[str, str, float, float] | None]:
    """One engine on a chunk of jobs (each: the (pair, offset) cases of one pair of shapes,
    decided in one call when there are several): the cases proved and the first
    counterexample, stopping at the wall-clock ``deadline``."""
    name, jobs, g, d, deadline = item
    n, cex = 0, None
    for job in jobs:
        if deadline is not None and time.time() > deadline:
            break
        p = job[0][0]
        if len(job) > 1:
            a = lemma_z3.decide_offsets(p.a, p.b, g, d, [o for _, o in job], north=p.north)
            if a.verdict == "UNKNOWN":  # one offset unsettled: each on its own, finer slabs
                got, sub = _decide((name, [[c] for c in job], g, d, deadline))
                n += got
                cex = cex or sub
                continue
        else:
            a = (lemma_arb if name == "arb" else lemma_z3).decide_pair(p, g, d, job[0][1])
        if a.verdict == "COUNTEREXAMPLE" and cex is None:
            cex = (p.a.name, p.b.name, float(a.s or 0.0), float(a.found or 0.0))
        if a.verdict == "PROVED":
            n += len(job)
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
