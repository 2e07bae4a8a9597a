"""The tracking tube: how far a flown aircraft may be from its reference (docs/separation.md).

The claim: "every flown aircraft is, at every instant, within ``w`` m of its reference point at
that instant" (time-synchronised, as the lemma pairs reference points at one phase). A proof
needs an invariant of the tracker's error state; none is proved yet, so :func:`prove_tube`
never answers PROVED. It does two things a proof would need:

- **falsifier** (:func:`falsify`): the tracker (:mod:`tube_model`, the flown tracker's mirror)
  flies every corner from on its reference over a grid of phases against the decision instants,
  and seeded random lattice routes; any distance above a claimed ``w`` is a COUNTEREXAMPLE
  (replayable: the profile, the instant);
- **induction check** (:func:`box_witness`): the candidate invariant, the box bounding the
  errors the falsifier reaches, is tested for one-step inductiveness; a state of the box whose
  step leaves it is certified in arb (:mod:`tube_arb`) and reported: where the induction fails.
"""

from __future__ import annotations

import math
import random
import time
from dataclasses import dataclass, field

from aamverify.flight.cells import corner
from aamverify.separation import tube_arb
from aamverify.separation.tube_model import (
    Flown,
    Profile,
    Tracker,
    corner_profile,
    fly_profile,
    ref_state,
    step,
)
from aamverify.separation.tube_model import (
    fly as fly_period,
)
from aamverify.verdict import Verdict

__all__ = ["CORNERS", "TubeResult", "box_witness", "falsify", "prove_tube", "route_profile"]

#: The corners of the lattice: (turn angle in degrees, sense; +1 clockwise). A reversal loops
#: clockwise only (flight.cells).
CORNERS: tuple[tuple[int, int], ...] = ((60, 1), (60, -1), (120, 1), (120, -1), (180, 1))
#: The reference's rate changes within two periods (every arc lasts ≥ 2.5 s at the paper's
#: constants, so at most one): (rate before, rate after), rates in units of ω.
CONTEXTS: tuple[tuple[int, int], ...] = ((0, 0), (1, 1), (-1, -1), (0, 1), (0, -1), (1, -1),
                                         (-1, 1), (1, 0), (-1, 0))


@dataclass(frozen=True)
class TubeResult:
    """``verdict`` for "every flown aircraft stays within ``width`` m of its reference";
    ``engines`` that decided it; ``reason`` when it is not PROVED; ``found_m`` the largest
    distance the falsifier reached and ``where`` it did."""

    verdict: Verdict
    width: float | None
    engines: tuple[str, ...]
    reason: str
    found_m: float | None = None
    where: str = ""
    witness: tuple = field(default=())
    seconds: float = 0.0


def route_profile(turns: tuple[int, ...], phase: float, spacing: float, tr: Tracker) -> Profile:
    """The reference of a lattice route as a rate profile from its appearance: legs of
    ``spacing`` m centroid to centroid, turning ``turns[i]`` · 60° (signed, +3 the clockwise
    reversal) at the i-th inner centroid; the aircraft appears ``phase`` s (in [0, Δt)) after
    its origin's centroid time (its first decision instant)."""
    r = tr.v / tr.w
    a = [0.0] + [corner(math.radians(60 * abs(k)), r).a if k else 0.0 for k in turns] + [0.0]
    prof: list[tuple[int, float]] = []
    for i in range(len(turns) + 1):
        prof.append((0, (spacing - a[i] - a[i + 1]) / tr.v - (phase if i == 0 else 0.0)))
        if i < len(turns) and turns[i]:
            k = turns[i]
            sg = 1 if k > 0 else -1
            c = corner(math.radians(60 * abs(k)), r)
            prof += [(-sg, c.beta / tr.w), (sg, (c.theta + 2 * c.beta) / tr.w),
                     (-sg, c.beta / tr.w)]
    prof.append((0, 5.0))
    return tuple(prof)


def falsify(tr: Tracker, phases: int = 20, routes: int = 0, spacing: float = 4000.0,
            seed: int = 25, legs: int = 12) -> tuple[Flown, str, tuple[float, float, float]]:
    """The largest distance to the reference the tracker reaches: every corner of
    :data:`CORNERS` from on its reference at ``phases`` phases, then ``routes`` seeded random
    routes of up to ``legs`` legs. Returns the worst flight, its description, and the largest
    along, cross (m) and track (rad) errors at a decision instant over all flights."""
    worst: tuple[Flown, str] | None = None
    cases: list[tuple[Profile, str]] = []
    for th, sg in CORNERS:
        for j in range(phases):
            lead = 5.0 + j / phases
            cases.append((corner_profile(th, sg, tr.v / tr.w, tr.w, lead),
                          f"corner {th}° sense {sg:+d}, arcs from {lead:.3f} s"))
    rng = random.Random(seed)
    for _ in range(routes):
        turns = tuple(rng.choice((0, 1, -1, 2, -2, 3)) for _ in range(rng.randint(1, legs - 1)))
        ph = rng.random() * tr.dt
        cases.append((route_profile(turns, ph, spacing, tr),
                      f"route turns {list(turns)} (x60°), appearing {ph:.4f} s after its "
                      f"centroid time"))
    box = (0.0, 0.0, 0.0)
    for prof, name in cases:
        f = fly_profile(tr, prof)
        box = (max(box[0], f.along_m), max(box[1], f.cross_m), max(box[2], f.track_rad))
        if worst is None or f.worst_m > worst[0].worst_m:
            worst = (f, name)
    assert worst is not None
    return worst[0], worst[1], box


def _float_next(tr: Tracker, state: tuple[float, float, float],
                ctx: tuple[int, int, float]) -> tuple[tuple[int, float], tuple[float, ...]]:
    """The flown tracker's command from error ``state`` (along, cross, track) in context
    ``ctx``, and the float error one period later."""
    r0, r1, tau = ctx
    prof: Profile = ((r0, tau), (r1, 10.0))
    ea, ec, eh = state
    xyp = (ec, ea, eh % (2 * math.pi))
    cmd = step(tr, xyp, prof, 0.0)
    x, y, p = fly_period(xyp[0], xyp[1], xyp[2], cmd[0], cmd[1], tr.v, tr.w, tr.dt)
    xr, yr, pr = ref_state(prof, tr.dt, tr.v, tr.w)
    dx, dy = x - xr, y - yr
    dp = (p - pr + math.pi) % (2 * math.pi) - math.pi
    return cmd, (dx * math.sin(pr) + dy * math.cos(pr), dx * math.cos(pr) - dy * math.sin(pr), dp)


def box_witness(tr: Tracker, box: tuple[float, float, float], samples: int = 2000,
                seed: int = 25) -> tuple | None:
    """A state of ``box`` = (|along| ≤ A, |cross| ≤ C, |track| ≤ H) and a context whose step
    leaves the box, certified in arb: ``(state, ctx, cmd, next error balls)``; None if the
    samples find none (which proves nothing)."""
    rng = random.Random(seed)
    for i in range(samples):
        r0, r1 = CONTEXTS[i % len(CONTEXTS)]
        ctx = (r0, r1, rng.uniform(0.0, 2.0 * tr.dt))
        f = (rng.uniform(0.8, 1.0) if i % 2 else rng.uniform(0.0, 1.0))
        state = tuple(rng.choice((-1, 1)) * f * b for b in box)
        cmd, nxt = _float_next(tr, state, ctx)  # type: ignore[arg-type]
        if all(abs(n) <= b for n, b in zip(nxt, box, strict=True)):
            continue
        balls = tube_arb.next_error(tr.v, tr.w, tr.dt, state, ctx, cmd)  # type: ignore[arg-type]
        if any(abs(bl).lower() > b for bl, b in zip(balls, box, strict=True)):
            return state, ctx, cmd, balls
    return None


def prove_tube(width: float | None = None, tracker: Tracker | None = None, phases: int = 20,
               routes: int = 40, samples: int = 2000, spacing: float = 4000.0) -> TubeResult:
    """The tube claim for ``width`` (None: no width claimed, the falsifier's figure reported)
    of ``tracker`` (default: the paper's constants) on a lattice of ``spacing`` m.
    COUNTEREXAMPLE when the falsifier flies farther than ``width``; otherwise UNKNOWN with the
    reason: no invariant is proved, and where the candidate box's induction fails. Never
    PROVED (the falsifier's figure is a measurement)."""
    t0 = time.perf_counter()
    tr = tracker or Tracker(44.4, math.radians(6.5), 1.0)
    worst, where, seen = falsify(tr, phases, routes, spacing)
    found = worst.worst_m
    if width is not None and found > width:
        return TubeResult(Verdict.COUNTEREXAMPLE, width, ("falsifier",),
                          f"flown {found:.3f} m from the reference > w = {width} m: {where}, "
                          f"at t = {worst.at_s:.1f} s", found, where,
                          seconds=time.perf_counter() - t0)
    box = (seen[0] * 1.05, seen[1] * 1.05, seen[2] * 1.05)
    wit = box_witness(tr, box, samples)
    if wit is None:
        why = (f"the box |along| <= {box[0]:.2f} m, |cross| <= {box[1]:.2f} m, |track| <= "
               f"{box[2]:.3f} rad passed {samples} samples of one-step induction; no branch-"
               "and-bound proof of it is built")
    else:
        state, ctx, cmd, balls = wit
        why = (f"the candidate invariant (the box of the falsifier's errors x1.05: |along| <= "
               f"{box[0]:.2f} m, |cross| <= {box[1]:.2f} m, |track| <= {box[2]:.3f} rad) is not "
               f"inductive: from along {state[0]:.3f} m, cross {state[1]:.3f} m, track "
               f"{state[2]:.4f} rad, the reference turning {ctx[0]:+d}w then {ctx[1]:+d}w at "
               f"{ctx[2]:.3f} s, the tracker's command ({cmd[0]:+d}, {cmd[1]:.4f} s) gives along "
               f"{float(balls[0].mid()):.3f} m, cross {float(balls[1].mid()):.3f} m, track "
               f"{float(balls[2].mid()):.4f} rad (arb)")
    reason = (f"no invariant of the tracker is proved; {why}. Largest distance flown "
              f"{found:.3f} m ({where}): any valid w is at least that")
    return TubeResult(Verdict.UNKNOWN, width, (), reason, found, where, wit or (),
                      time.perf_counter() - t0)
