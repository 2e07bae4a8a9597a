"""What finishing a periodic timeout chain in closed form could save (issue 11, item 6).

    python benchmarks/timeout_chains.py [--set S] [--sample N] [--seed S] [--tol M ...]

For a fixed random sample of a DAA uniform set, each scenario is flown once through the
campaign engine's row function (after a warm-up that compiles the kernels) and its CPU time
recorded, so the share of CPU spent in timeout scenarios is an upper bound of any saving on
timeout chains. Then, for each timeout scenario, the earliest step from which the joint state
repeats with some period P ≤ 400 s *to the end of the flight* is searched for, up to a
translation: the positions relative to one aircraft still flying at the end, the tracks (to
``--tol`` m and rad), the turn commands and the set of aircraft still flying. The steps after
that point plus one period are what a closed-form finish could skip; the share of all flown
steps is printed for each tolerance. (The DAA's hysteresis state is not compared, so the
figure is an upper bound for an exact detector.)
"""

from __future__ import annotations

import argparse
import os
import time

import numpy as np

from aamverify.campaign.engine import select_ids
from aamverify.flight.kinds import fly_scenario, scenario_row, setup_of
from aamverify.model import load_model

MAX_PERIOD = 400


def periodic_from(traj, tol: float) -> int | None:
    """The first step after one period from which the flight repeats to its end, or None."""
    k_end = traj.state.shape[0] - 1
    live = ~traj.arrived
    ref = int(np.argmax(live))
    rel = traj.state[:, live, :2] - traj.state[:, ref:ref + 1, :2]
    trk = traj.state[:, live, 2]
    flying = np.arange(k_end + 1)[:, None] <= traj.end_step[None, :]
    turn = traj.turn[:, live]
    best = None
    for p in range(1, min(MAX_PERIOD, k_end) + 1):
        d = (np.abs(rel[:-p] - rel[p:]).max(axis=(1, 2))
             + np.abs(np.angle(np.exp(1j * (trk[:-p] - trk[p:])))).max(axis=1))
        same = (d < tol) & (flying[:-p] == flying[p:]).all(axis=1)
        same[:-1] &= (turn[:-p] == turn[p:]).all(axis=1)
        bad = np.flatnonzero(~same)
        k0 = 0 if bad.size == 0 else int(bad[-1]) + 1
        if k0 < same.size and (best is None or k0 + p < best):
            best = k0 + p
    return best


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--set", default="daa_u1.00nmi")
    ap.add_argument("--sample", type=int, default=300)
    ap.add_argument("--seed", type=int, default=11)
    ap.add_argument("--tol", type=float, nargs="+", default=[1e-6, 1.0, 20.0])
    args = ap.parse_args()
    setup = setup_of(load_model(), args.set)
    if setup.kind != "daa":
        raise SystemExit(f"--set {args.set}: a DAA uniform set is needed")
    ids, coverage = select_ids(setup.family.count, sample=args.sample, seed=args.seed)
    timeout_col = setup.columns.index("timeout")
    scenario_row(setup, ids[0])  # compile
    cpu, timed_out = [], []
    for sid in ids:
        t0 = time.process_time()
        row = scenario_row(setup, sid)
        cpu.append(time.process_time() - t0)
        timed_out.append(bool(row[timeout_col]))
    cpu_a, to = np.array(cpu), np.array(timed_out)
    print(f"{args.set}, {coverage}; machine: {os.cpu_count()} cores, load "
          f"{os.getloadavg()[0]:.1f}")
    print(f"timeouts {to.sum()} of {to.size}; CPU {cpu_a.sum():.2f} s, of it in timeout "
          f"scenarios {cpu_a[to].sum() / cpu_a.sum():.1%} (mean {cpu_a[to].mean() * 1e3:.1f} ms "
          f"against {cpu_a[~to].mean() * 1e3:.1f} ms)")
    flights = [fly_scenario(setup, sid).trajectory
               for sid, t in zip(ids, to, strict=True) if t]
    steps = sum(fly_scenario(setup, sid).trajectory.state.shape[0] - 1 for sid in ids)
    for tol in args.tol:
        starts = [periodic_from(f, tol) for f in flights]
        skip = sum(f.state.shape[0] - 1 - s for f, s in zip(flights, starts, strict=True)
                   if s is not None)
        n_per = sum(s is not None for s in starts)
        print(f"tolerance {tol:g}: {n_per} of {len(flights)} timeout flights end periodic; a "
              f"closed-form finish skips {skip} of {steps} steps ({skip / steps:.2%})")


if __name__ == "__main__":
    main()
