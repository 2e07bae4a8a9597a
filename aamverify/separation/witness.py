"""Where the proof meets the falsifier (docs/separation.md): the lemma's least-distance witness
among the pairs a set's schedules fly, flown at the first delay the proof does not reach.

Above the largest delay it proves, the delay proof only says "not proved". Its witness says
more: among the flown pairs (:mod:`flown`) the one of least reference distance names a
scenario and the aircraft to delay. Flying that case (the simulator, not the proof's
geometry) and bisecting its delay gives a crossing: a flight that keeps 0.66 nmi just below
it and one that loses it just above, which the falsifier's own search may never meet (a pair
flown by a handful of the set's scenarios).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

from aamverify.flight.kinds import Case, FlightSetup, cell_schedules, fly_case
from aamverify.model import Model
from aamverify.separation.delay import DelayResult, delay_relations, least_distance
from aamverify.separation.flown import FlownPair, flown_key
from aamverify.separation.shapes import Geometry

__all__ = ["DelayCrossing", "delay_case", "delay_crossing"]


@dataclass(frozen=True)
class DelayCrossing:
    """A flown crossing of the target: scenario ``scenario`` with aircraft ``late`` delayed
    (``other`` the witness's other aircraft). At the whole delay ``delay_s`` the witness's least
    reference distance is ``reference_m`` and the flight's HMD ``hmd_m``; bisected, the flight
    keeps the target at ``below_s`` and loses it at ``above_s`` (HMD ``hmd_above_m``, the
    replayable ``case``). ``pair``: the flown pair (:mod:`flown`) the witness is.
    ``proved_hmd_m``: the HMD of the flown witness at the largest proved delay (a check of the
    proof against the simulator: it must not be under that delay's D)."""

    delay_s: float
    scenario: int
    late: int
    other: int
    reference_m: float
    hmd_m: float
    below_s: float
    above_s: float
    hmd_above_m: float
    case: Case
    pair: FlownPair
    proved_hmd_m: float | None = None

    def to_json(self, target_m: float) -> dict:
        """The crossing as ``delay-crossing.json`` holds it: the case above the crossing
        (``aamverify export --case`` replays it) and what the bisection found."""
        a, b, north, slots = self.pair
        return {"case": self.case.to_json(), "property": "hmd", "hmd_m": self.hmd_above_m,
                "target_m": target_m, "holds_at_delay_s": self.below_s,
                "fails_at_delay_s": self.above_s, "whole_delay_s": self.delay_s,
                "reference_m_at_whole_delay": self.reference_m, "late": self.late,
                "other": self.other, "pair": {"a": a, "b": b, "same_cell": north == 0,
                                              "b_window_slots_after_a": -slots}}


def delay_case(setup: FlightSetup, scenario: int, late: int, delay_s: float,
               n_aircraft: int) -> Case:
    """The case of one scenario of ``n_aircraft`` with one aircraft ``delay_s`` late."""
    return Case(setup.kind, setup.set_name, scenario, None,
                {"delay_s": tuple(delay_s if k == late else 0.0 for k in range(n_aircraft))})


def _case_at(setup: FlightSetup, scenario: int, late: int) -> Callable[[float], Case]:
    """The scenario's case as a function of aircraft ``late``'s delay (its aircraft counted
    once)."""
    n = len(cell_schedules(setup, scenario)[1])
    return lambda delay_s: delay_case(setup, scenario, late, delay_s, n)


def _hmd(model: Model, case: Case) -> float:
    return float(fly_case(model, case).metrics.hmd_m)


def delay_crossing(model: Model, setup: FlightSetup, result: DelayResult, g: Geometry,
                   speed_mps: float, pairs: dict[FlownPair, tuple[int, int, int]],
                   tol_s: float = 0.01, tries: int = 5) -> DelayCrossing | None:
    """Fly the flown witness of each whole delay past the proved one (at most ``tries``) until
    one loses ``result.target_m``, then bisect that case's delay to ``tol_s``; None if none
    of them does."""
    start = 0
    proved_hmd = None
    if result.survives_s is not None:
        start = 1 + next(k for k, r in enumerate(result.rows)
                         if r.delay_s == result.survives_s)
        found = _flown_witness(setup, g, speed_mps, pairs, result.survives_s)
        if found is not None:
            proved_hmd = _hmd(model, _case_at(setup, found[1], found[2])(result.survives_s))
            d_at = result.d_at(result.rows[start - 1])
            if d_at is not None and proved_hmd < d_at:
                raise ValueError(f"scenario {found[1]} flown {result.survives_s:g} s late "
                                 f"keeps {proved_hmd:.3f} m, under the proved D {d_at:.3f} m")
    for row in result.rows[start:start + tries]:
        d = row.delay_s
        found = _flown_witness(setup, g, speed_mps, pairs, d)
        if found is None:
            continue
        w, sid, late, other, key = found
        case_at = _case_at(setup, sid, late)
        hmd = _hmd(model, case_at(d))
        if hmd >= result.target_m:
            continue
        if _hmd(model, case_at(0.0)) < result.target_m:
            raise ValueError(f"scenario {sid} loses the target undelayed")
        lo, hi, hmd_hi = 0.0, d, hmd
        while hi - lo > tol_s:
            mid = 0.5 * (lo + hi)
            h = _hmd(model, case_at(mid))
            if h < result.target_m:
                hi, hmd_hi = mid, h
            else:
                lo = mid
        return DelayCrossing(d, sid, late, other, w, hmd, lo, hi, hmd_hi, case_at(hi), key,
                             proved_hmd)
    return None


def _flown_witness(setup: FlightSetup, g: Geometry, speed_mps: float,
                   pairs: dict[FlownPair, tuple[int, int, int]], delay_s: float
                   ) -> tuple[float, int, int, int, FlownPair] | None:
    """arb's least-distance flown pair at one delay: ``(its distance, scenario, the late
    aircraft, the other, the pair)``, None if none was met."""
    w = least_distance(g, delay_relations(g, speed_mps, delay_s), delay_s, flown=pairs.keys())
    if w.witness is None or w.witness_relation is None:
        return None
    rel = w.witness_relation
    key = flown_key(*w.witness[:3], rel, g.spacing)
    sid, i, j = pairs[key]
    ruled = rel.offset if rel.ruled_at is None else rel.ruled_at
    late, other = (j, i) if rel.offset < ruled else (i, j)  # B's phase behind: B late
    return w.witness[3], sid, late, other, key
