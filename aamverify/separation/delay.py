"""Separation under departure delays (docs/separation.md, "Departure delays"): the reference
paths' least distance as a function of the delay, and the delays it survives.

Each aircraft flies its schedule (plan, play) late by a whole number of decision periods, up
to ``Δ``. Its route is then unchanged (its phase against the decision instants stays 0), so
the tube is the nominal one; what changes is the pair relation: two aircraft whose schedules
are exclusive at the same phase are flown ``v·δ`` apart, ``δ`` their relative delay in
``[−Δ, Δ]``. With B's current window aligned with A's (ruled at 0) B's phase is ``−v·δ``
after A's; with B's current window one slot after A's (ruled at ``S``), ``S − v·δ`` (and the
mirror images for ``δ < 0``). The second puts B in A's own cell when B is late out of it.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Collection
from dataclasses import dataclass

from aamverify.errors import InputError
from aamverify.execution.pool import pool_map
from aamverify.separation import lemma_arb
from aamverify.separation.flown import FlownPair, flown_key
from aamverify.separation.prove import LemmaResult, prove_lemma
from aamverify.separation.relations import Relation, same_phase_pairs
from aamverify.separation.routes import SetRoutes
from aamverify.separation.shapes import Geometry, all_shapes
from aamverify.separation.tube_model import Tracker
from aamverify.separation.tube_routes import DEFAULT_ENGINES, SetTube, prove_set_tube
from aamverify.verdict import Verdict

__all__ = ["DELAY_SETS", "SLACK_M", "TARGET_M", "DelayResult", "DelayRow", "delay_relations",
           "delays_of", "least_distance", "prove_delay", "require_delay_set"]

#: The sets whose pairs are all same-phase, so that a delay's relations are known.
DELAY_SETS = ("strategic_u", "collab_u")


def require_delay_set(set_name: str) -> None:
    """Refuse a set whose delays are not proved (one error naming the allowed sets)."""
    if set_name not in DELAY_SETS:
        raise InputError(f"departure delays are proved for {' and '.join(DELAY_SETS)} (the "
                         f"same-phase relation); {set_name}'s intruder offsets under a "
                         "delay are not built")


def delays_of(max_delay_s: float, period_s: float) -> list[float]:
    """The relative delays (s) of aircraft each late by a whole number of periods up to
    ``max_delay_s``: 0, Δt, …, the largest multiple not above it (magnitudes; both signs are
    in the relations)."""
    n = math.floor(max_delay_s / period_s + 1e-9)
    return [k * period_s for k in range(n + 1)]


def delay_relations(g: Geometry, speed_mps: float, delay_s: float) -> list[Relation]:
    """The relations of two same-phase schedules flown ``delay_s`` apart (either one late)."""
    if delay_s == 0.0:
        return [Relation("same-phase")]
    lag, s = speed_mps * delay_s, g.spacing
    out = []
    # B's current window m slots on from A's (ruled at m·S) and B late by the lag, or A late:
    # every m whose flown offset lets two windows of length S overlap
    for sign, who in ((1, "B"), (-1, "A")):
        top = math.ceil(lag / s) + 1
        for m in range(-top, top + 1):
            off = m * s - sign * lag
            if -s < off < s:
                out.append(Relation(f"{who} {delay_s:g} s late, {m:+d} slots", off,
                                    ruled_at=float(m * s)))
    return out


@dataclass(frozen=True)
class DelayRow:
    """arb's least reference distance at one relative delay: proved at ``proved_m`` (every
    pair), met at ``refuted_m`` (the least distance a pair was found at: ``witness`` its
    shapes, B's cell and that distance, ``witness_relation`` its relation), None if none was
    found within the search range."""

    delay_s: float
    proved_m: float
    refuted_m: float | None
    witness: tuple[str, str, int, float] | None
    witness_relation: Relation | None = None


def _least(item: tuple) -> DelayRow:
    return least_distance(*item)


def least_distance(g: Geometry, rels: list[Relation], delay_s: float, top: float = 2100.0,
                   tol: float = 0.25, names: tuple[str, ...] | None = None,
                   flown: Collection[FlownPair] | None = None) -> DelayRow:
    """Bisect the threshold arb proves for every pair of ``rels``: a pair proved at a
    threshold is proved at every lower one, so after a refutation only the refuted pairs are
    searched further. ``names``: only these shapes (a small instance); ``flown``: only the
    pairs a set's schedules fly (the falsifier's side: a witness some scenario flies)."""
    shapes = tuple(s for s in all_shapes(g) if names is None or s.name in names)
    cases = [(p, r) for r in rels for p in same_phase_pairs(shapes, r, g.spacing)
             if flown is None or flown_key(p.a.name, p.b.name, p.north, r, g.spacing) in flown]
    lo, hi = 0.0, top
    todo = cases
    witness = None
    wrel = None
    refuted = None
    while hi - lo > tol:
        mid = 0.5 * (lo + hi)
        bad = []
        for p, r in todo:
            a = lemma_arb.decide_pair(p, g, mid, r.offset)
            if a.verdict != "PROVED":
                bad.append((p, r))
                found = float(a.found or 0.0)
                if a.verdict == "COUNTEREXAMPLE" and (refuted is None or found < refuted):
                    # a distance met (to float rounding): no threshold above it holds
                    refuted = found
                    witness, wrel = (p.a.name, p.b.name, p.north, found), r
        if bad:
            hi, todo = min(mid, mid if refuted is None else refuted + tol / 2), bad
        else:
            lo = mid
    return DelayRow(delay_s, lo, refuted, witness, wrel)


#: 0.66 nmi (m): the separation the paper's DAA sets keep, the target a delay must not break.
TARGET_M = 0.66 * 1852.0
#: The two-engine lemma is asked this far under arb's least distance (Z3's slabs settle there;
#: at 1 m Z3 left 9,600 of the 376,403 pairs of delays up to 40 s undecided, at 2 m 156).
SLACK_M = 5.0


@dataclass
class DelayResult:
    """The separation under whole-period departure delays up to ``max_delay_s``: arb's least
    distance per delay, the two-engine lemma over the whole range at ``lemma.d``, the tube,
    and the largest delay for which ``D ≥ target_m`` is proved by both (``survives``)."""

    set_name: str
    max_delay_s: float
    rows: list[DelayRow]
    lemma: LemmaResult
    tube: SetTube
    target_m: float
    survives_s: float | None = None
    survive_lemma: LemmaResult | None = None

    @property
    def verdict(self) -> Verdict:
        if self.lemma.verdict is Verdict.COUNTEREXAMPLE:
            return Verdict.COUNTEREXAMPLE
        ok = self.lemma.verdict is Verdict.PROVED and self.tube.verdict is Verdict.PROVED
        return Verdict.PROVED if ok else Verdict.UNKNOWN

    @property
    def d(self) -> float | None:
        """D = D_ref − 2w over the whole delay range, None unless PROVED."""
        if self.verdict is not Verdict.PROVED or self.tube.width is None:
            return None
        return self.lemma.d - 2.0 * self.tube.width

    def d_at(self, row: DelayRow) -> float | None:
        """arb's D at one delay (its least distance less 2w; one engine)."""
        return None if self.tube.width is None else row.proved_m - 2.0 * self.tube.width


def prove_delay(set_name: str, g: Geometry, speed_mps: float, period_s: float,
                max_delay_s: float, routes: SetRoutes, tracker: Tracker,
                z3_budget_s: float = 900.0, tube_engines: tuple[str, ...] = DEFAULT_ENGINES,
                workers: int = 1, target_m: float = TARGET_M,
                progress: Callable[[int], None] | None = None,
                names: tuple[str, ...] | None = None) -> DelayResult:
    """"Every pair keeps ``D`` whatever whole-period delays up to ``max_delay_s`` each
    aircraft flies": the nominal tube (the delays keep every route), arb's least distance per
    relative delay, both engines on every delay's pairs at once; then the largest delay whose
    D (arb's least distances up to it) reaches ``target_m``, proved by both. ``names``: the
    lemma over these shapes only (a small instance, never the set's answer)."""
    require_delay_set(set_name)
    tube = prove_set_tube(routes, tracker, g.spacing, tube_engines, None, workers, progress)
    delays = delays_of(max_delay_s, period_s)
    per_delay = [delay_relations(g, speed_mps, d) for d in delays]
    items = [(g, r, d, 2100.0, 0.25, names) for r, d in zip(per_delay, delays, strict=True)]
    rows = list(pool_map(_least, items, workers, chunksize=1))

    def rels(upto: int) -> list[Relation]:
        return [r for rs in per_delay[:upto + 1] for r in rs]

    least = min(r.proved_m for r in rows)
    d_ref = math.floor((least - SLACK_M) * 10.0) / 10.0
    lemma = prove_lemma(g, d_ref, rels(len(delays) - 1), z3_budget_s, names=names,
                        label=f"delays 0..{delays[-1]:g} s", workers=workers)
    out = DelayResult(set_name, delays[-1], rows, lemma, tube, target_m)
    if tube.width is None:
        return out
    need = target_m + 2.0 * tube.width + SLACK_M
    k = -1
    while k + 1 < len(rows) and rows[k + 1].proved_m >= need:
        k += 1
    if k < 0:
        return out
    out.survives_s = delays[k]
    if k == len(delays) - 1 and lemma.d >= need - SLACK_M:
        out.survive_lemma = lemma
    else:
        out.survive_lemma = prove_lemma(g, need - SLACK_M, rels(k), z3_budget_s, names=names,
                                        label=f"delays 0..{delays[k]:g} s", workers=workers)
    return out
