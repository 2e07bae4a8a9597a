"""Where the closed loop's time goes: every stateful DAA call of sampled scenarios, replayed.

    python benchmarks/daa_calls.py [--set daa_u1.00nmi] [--sample 40] [--seed 2]

Flies each sampled scenario, then replays every DAA call it made (the same ownship and traffic
rows, the same stateful DAA state, checked against the flown alert levels) and sorts the calls
by kind: whether any intruder can take part in the bands (``may_band``), whether the displayed
alert is >= 2 (only then does Fig. 4 use a resolution), whether recovery bands were computed,
and whether the raw bands were NONE all round. It prints the timeouts' share of the flight
time and each kind's share of the calls, then
the cost inside numba (no Python call overhead) of the stateless band computation
(``band_gaps``) and of its parts, on the calls whose bands it computes, against the whole
scenario's cost per call.
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from collections import Counter
from pathlib import Path

import numpy as np
from numba import njit

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from aamverify.daa import bands as B  # noqa: E402
from aamverify.daa.alerting import conflict_intervals, hysteresis_init  # noqa: E402
from aamverify.daa.kernels import (  # noqa: E402
    EDGE_WIDTH,
    MAX_EDGES,
    NB,
    band_state_reset,
    stateful_step,
)
from aamverify.flight.kinds import fly_scenario, setup_of  # noqa: E402
from aamverify.model import load_model  # noqa: E402


@njit(cache=True)
def _lines(own, traffic, p):
    maxk = B._maxk(p)
    lat, _ = B._lattice(own, p, maxk)
    we, _ = B._wcv_lines_of(lat, traffic, p[B.P_DTHR], p[B.P_TTHR])
    return we[0, 0]


@njit(cache=True)
def _gaps(own, traffic, levels, p):
    return B.band_gaps(own, traffic, levels, p)[0][0]


def replay(setup, ids, v: float):
    """Kinds of every DAA call of the scenarios, and the band inputs of those that band."""
    p = setup.daa_params
    kinds: Counter = Counter()
    inputs = []
    cpu = 0.0
    timeouts = [0, 0.0]  # scenarios that time out, and their flight CPU seconds
    for sid in ids:
        t0 = time.process_time()
        f = fly_scenario(setup, int(sid))
        tr, m = f.trajectory, f.metrics
        dt = time.process_time() - t0
        cpu += dt
        if m.timeout:
            timeouts[0] += 1
            timeouts[1] += dt
        s, n = tr.state, tr.state.shape[1]
        hyst = np.stack([hysteresis_init(n) for _ in range(n)])
        scal = np.empty((n, NB))
        edges = np.empty((n, MAX_EDGES, EDGE_WIDTH))
        for i in range(n):
            band_state_reset(scal[i])
        for k in range(s.shape[0] - 1):
            active = [j for j in range(n) if not (tr.arrived[j] and k >= tr.end_step[j])]
            rows = np.array([[s[k, j, 0], s[k, j, 1], v * math.sin(s[k, j, 2]),
                              v * math.cos(s[k, j, 2])] for j in range(n)])
            for i in active:
                others = [j for j in active if j != i]
                if not others:
                    continue
                own, traffic = rows[i].copy(), rows[others].copy()
                near = B.may_band(own, traffic, conflict_intervals(own, traffic, p), p)
                out = stateful_step(hyst[i], np.array(others, dtype=np.int64), scal[i],
                                    edges[i], own, traffic, float(k), p)
                top = int(max(out[0]))
                if top != tr.alert[k, i]:
                    raise SystemExit(f"replay differs from the flight: scenario {sid}, "
                                     f"step {k}, aircraft {i}")
                allnone = True
                if near.any():
                    levels = out[0][near].astype(np.int64)
                    allnone = not B.band_gaps(own, traffic[near], levels, p)[0].any()
                    inputs.append((own, traffic[near].copy(), levels))
                kinds[("intruder near" if near.any() else "none near",
                       "alert >= 2" if top >= 2 else "alert < 2",
                       "recovery" if out[9] else "no recovery",
                       "bands NONE" if allnone else "bands")] += 1
    return kinds, inputs, cpu, timeouts


def in_kernel_us(fn, inputs, p, repeats: int = 3) -> float:
    for args in inputs[:10]:
        fn(*args, p)
    best = math.inf
    for _ in range(repeats):
        t0 = time.process_time()
        for args in inputs:
            fn(*args, p)
        best = min(best, time.process_time() - t0)
    return 1e6 * best / len(inputs)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--set", default="daa_u1.00nmi")
    ap.add_argument("--sample", type=int, default=40)
    ap.add_argument("--seed", type=int, default=2)
    args = ap.parse_args()
    model = load_model(None)
    setup = setup_of(model, args.set, kinds=("daa",))
    ids = np.random.default_rng(args.seed).choice(setup.family.count, args.sample, replace=False)
    fly_scenario(setup, int(ids[0]))  # compile
    kinds, inputs, cpu, timeouts = replay(setup, ids, model.aircraft.ground_speed_mps)
    total = sum(kinds.values())
    print(f"{args.set}: {args.sample} scenarios, {total:,} DAA calls, "
          f"{1e6 * cpu / total:.1f} us of flight per call (simulation alone); "
          f"{timeouts[0]} scenarios time out and take {timeouts[1] / cpu:.0%} of the flight time")
    for kind, count in kinds.most_common():
        print(f"  {' / '.join(kind):58s} {count:7,d}  {count / total:6.1%}")
    p = setup.daa_params
    lines = in_kernel_us(lambda o, t, lv, p: _lines(o, t, p), inputs, p)
    gaps = in_kernel_us(_gaps, inputs, p)
    print(f"  in numba, on the {len(inputs):,} calls that band: band_gaps {gaps:.1f} us per "
          f"call, of which lattice and well-clear lines {lines:.1f} us")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
