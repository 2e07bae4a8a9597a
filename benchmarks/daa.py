"""DAA benchmarks: band computations per second, and (part ``sim``) scenarios per second.

    python benchmarks/daa.py [--part bands|stateful|sim|all] [--repeats N] [--data DIR]
                             [--variant stateful|alert-only]

Part ``bands`` times, on the conformance encounters shipped in tests/data/daidalus (both DTHR
files, 3,000 encounters), single-threaded and after a warm-up that compiles every kernel:

* full band computations per second (alert levels + kinematic bands + recovery + resolutions)
  in a numba loop over the encounters, and through the Python API one call per encounter;
* the ``kernels.resolutions`` fast path per second (what the simulator calls);
* the same over the encounters that alert (level >= 2), where no shortcut applies.

Each figure is the median of ``--repeats`` runs (default 5).

Part ``stateful`` plays the shipped stateful conformance files (tests/data/daidalus) through
the stateful DAA and prints calls per CPU second (median of ``--repeats``).

Part ``sim`` simulates a fixed sample of scenario ids of ``--set`` (every ``stride``-th id, the
same every run) with the closed-loop DAA, after a numba warm-up, ``--repeats`` times in one
process (metrics and the CSV row included, as in a campaign); it prints the median scenarios
per second on one core and projects the full set's wall time on ``--workers`` processes
assuming linear scaling (a campaign's own summary gives the measured figure).
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import time
from pathlib import Path

import numpy as np
from numba import njit

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
DATA = ROOT / "tests" / "data" / "daidalus"

from aamverify.daa import kernels as kx  # noqa: E402
from aamverify.daa.conformance import read_cases  # noqa: E402
from aamverify.model import load_model  # noqa: E402


def pack(cases) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Encounters as arrays: own (n, 4), traffic (n, m, 4) padded, counts (n,)."""
    m = max(len(c.traffic) for c in cases)
    own = np.array([c.own for c in cases], dtype=np.float64)
    traffic = np.zeros((len(cases), m, 4), dtype=np.float64)
    counts = np.zeros(len(cases), dtype=np.int64)
    for i, c in enumerate(cases):
        counts[i] = len(c.traffic)
        if c.traffic:
            traffic[i, : len(c.traffic)] = np.array(c.traffic)
    return own, traffic, counts


@njit(cache=True)
def full_loop(own, traffic, counts, p):
    acc = 0.0
    for i in range(own.shape[0]):
        tr = traffic[i, : counts[i]].copy()
        levels = kx.alert_levels_raw(own[i], tr, p)
        out = kx.bands_core(own[i], tr, levels, p)
        acc += out[0].shape[0]
    return acc


@njit(cache=True)
def resolution_loop(own, traffic, counts, p):
    acc = 0.0
    for i in range(own.shape[0]):
        tr = traffic[i, : counts[i]].copy()
        levels = kx.alert_levels_raw(own[i], tr, p)
        r, left = kx.resolutions(own[i], tr, levels, p)
        if np.isfinite(r):
            acc += r
    return acc


def python_loop(cases, p):
    for c in cases:
        own, tr = c.arrays()
        kx.bands_core(own, tr, kx.alert_levels_raw(own, tr, p), p)


def rate(fn, n: int, repeats: int) -> tuple[float, list[float]]:
    fn()  # warm-up / compile
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return n / statistics.median(times), times


def part_bands(args) -> None:
    model = load_model(None)
    folder = Path(args.data) if args.data else DATA
    groups = []
    for dthr, name in ((0.66, "dthr-0.66nmi.jsonl.gz"), (1.0, "dthr-1.00nmi.jsonl.gz")):
        cases = read_cases(folder / name)
        p = kx.params_array(model.daa, dthr, model.aircraft.ground_speed_mps,
                            model.aircraft.turn_rate_deg_s)
        alerting = [c for c in cases
                    if max(kx.alert_levels_raw(*c.arrays(), p), default=0) >= 2]
        groups.append((dthr, cases, alerting, p))
    n = sum(len(g[1]) for g in groups)
    na = sum(len(g[2]) for g in groups)
    packed = [(pack(c), p) for _, c, _, p in groups]
    packed_alerting = [(pack(a), p) for _, _, a, p in groups]

    def run(loop, data):
        def go():
            for (own, tr, cnt), p in data:
                loop(own, tr, cnt, p)
        return go

    print(f"DAA bands benchmark: {n} conformance encounters ({na} alerting), single thread, "
          f"median of {args.repeats}")
    for label, fn, count in (
        ("full bands, numba loop", run(full_loop, packed), n),
        ("full bands, Python call per encounter",
         lambda: [python_loop(c, p) for _, c, _, p in groups], n),
        ("resolutions fast path, numba loop", run(resolution_loop, packed), n),
        ("full bands, alerting encounters only", run(full_loop, packed_alerting), na),
        ("resolutions, alerting encounters only", run(resolution_loop, packed_alerting), na),
    ):
        r, times = rate(fn, count, args.repeats)
        print(f"  {label:42s} {r:10.0f} /s   (runs: "
              f"{', '.join(f'{t * 1e3:.0f}' for t in times)} ms for {count})")


def part_sim(args) -> None:
    import dataclasses

    from aamverify.flight.kinds import fly_scenario, metrics_row, setup_of

    model = load_model(None)
    if args.variant == "alert-only":
        model = dataclasses.replace(model, daa=dataclasses.replace(model.daa,
                                                                   bands_hysteresis=False))
    setup = setup_of(model, args.set, kinds=("daa",))
    count = setup.family.count
    stride = max(1, count // args.sample)
    ids = list(range(0, count, stride))[: args.sample]
    t0 = time.perf_counter()
    fly_scenario(setup, ids[0])  # numba compile or cache load
    warm = time.perf_counter() - t0
    rates, cpu_rates = [], []
    for _ in range(args.repeats):
        t0, c0 = time.perf_counter(), time.process_time()
        for i in ids:
            f = fly_scenario(setup, i)
            metrics_row(i, f.scenario, f.metrics)
        rates.append(len(ids) / (time.perf_counter() - t0))
        cpu_rates.append(len(ids) / (time.process_time() - c0))
    r = statistics.median(rates)
    rc = statistics.median(cpu_rates)
    projected = count / (r * args.workers)
    projected_cpu = count / (rc * args.workers)
    print(f"DAA simulator benchmark ({args.variant} DAA), {args.set}: {len(ids)} scenarios "
          f"(ids 0, {stride}, {2 * stride}, ...), single thread, median of {args.repeats} "
          f"after a {warm:.1f} s warm-up")
    print(f"  scenarios per second per core          {r:10.2f} /s   (runs: "
          f"{', '.join(f'{x:.2f}' for x in rates)} /s; {1000 / r:.1f} ms each)")
    print(f"  scenarios per CPU second               {rc:10.2f} /s   (runs: "
          f"{', '.join(f'{x:.2f}' for x in cpu_rates)} /s; {1000 / rc:.1f} CPU ms each)")
    print(f"  projected full set ({count}) on {args.workers} workers  {projected:10.0f} s "
          f"({projected / 60:.1f} min; budget 15 min); from CPU time, on {args.workers} idle "
          f"cores: {projected_cpu:.0f} s ({projected_cpu / 60:.1f} min)")
    print(f"  load average (1 min) now {os.getloadavg()[0]:.2f} on {os.cpu_count()} cores "
          "(wall-time figures are slower on a busy machine)")


def part_stateful(args) -> None:
    """Stateful calls per second: both shipped hysteresis files played series by series."""
    from aamverify.daa.conformance import compute_series, read_series

    model = load_model(None)
    data = DATA
    for dthr, name in ((0.66, "hysteresis-0.66nmi.jsonl.gz"), (1.0, "hysteresis-1.00nmi.jsonl.gz")):
        series = read_series(data / name, time_backwards="reset")
        p = kx.params_array(model.daa, dthr, model.aircraft.ground_speed_mps,
                            model.aircraft.turn_rate_deg_s)
        compute_series(series[0], p)
        steps = sum(len(s.steps) for s in series)
        runs = []
        for _ in range(args.repeats):
            c0 = time.process_time()
            for s in series:
                compute_series(s, p)
            runs.append(steps / (time.process_time() - c0))
        print(f"stateful DAA, {name}: {steps} calls in {len(series)} series, median "
              f"{statistics.median(runs):,.0f} calls per CPU second (runs: "
              f"{', '.join(f'{r:,.0f}' for r in runs)}; Python driver included)")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--part", choices=("bands", "stateful", "sim", "all"), default="all")
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--data", help="the DAIDALUS conformance folder (default tests/data/daidalus)")
    ap.add_argument("--set", default="daa_u1.00nmi", help="part sim: the DAA set")
    ap.add_argument("--sample", type=int, default=100, help="part sim: scenario ids timed")
    ap.add_argument("--workers", type=int, default=2, help="part sim: workers of the projection")
    ap.add_argument("--variant", choices=("stateful", "alert-only"), default="stateful",
                    help="part sim: the closed loop's DAA: stateful bands and resolutions (the "
                         "default) or the earlier alert-hysteresis-only variant")
    args = ap.parse_args(argv)
    if args.part in ("bands", "all"):
        part_bands(args)
    if args.part in ("stateful", "all"):
        part_stateful(args)
    if args.part in ("sim", "all"):
        part_sim(args)
    return 0


if __name__ == "__main__":
    sys.exit(main())
