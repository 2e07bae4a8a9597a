"""Campaign speed: scenarios per CPU second per set, the full-set projection, and (optionally)
the same measured for another revision of the code in the same run.

    python benchmarks/campaign.py [--sets S ...] [--sample N] [--seed S] [--repeats R]
                                  [--workers W] [--baseline REV] [--rotation N]

For each set, a fixed random sample of scenario ids (``--sample``, ``--seed``; the same for
every revision) is flown through the campaign engine's row function (simulation, metrics and
chain class, as a campaign does) in one process after a warm-up that compiles the kernels. The
figure is the median over ``--repeats`` of scenarios per CPU second; the projection is the
set's size over that rate times ``--workers`` (linear scaling: a campaign's own summary gives
the measured wall time), printed beside issue 27's goals: the full ``daa_u1.00nmi`` set within
10 minutes, and (when all seven study sets are measured) the study within 2 hours, on 2 cores.

``--baseline REV`` checks REV out into a temporary git worktree and measures it in a
subprocess, alternating with the working tree's code repeat by repeat, so that both see the
same load. REV must have ``aamverify.flight.kinds.setup_of`` or ``aamverify.campaign.daa_setup``
(every revision since the DAA simulator); sets REV cannot fly are reported as such.

``--rotation N`` also measures what simulating one scenario per rotation orbit would risk: N
random scenarios of each DAA set and their five rotations by 60°, and the share of rotated
runs whose outcome (timeout, excursion, HMD violation; HMD to 1 mm and 1 m) equals the
unrotated run's. The campaign engine flies every scenario unless that share is 100 %.
"""

from __future__ import annotations

import argparse
import json
import os
import signal
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
DEFAULT_SETS = ("daa_u1.00nmi", "daa_u0.66nmi", "strategic_u", "collab_u", "collab_rec")
STUDY_SETS = ("daa_u1.00nmi", "daa_u0.66nmi", "daa_rec1.00nmi", "daa_rec0.66nmi", "strategic_u",
              "collab_u", "collab_rec")
#: Issue 27's goals on 2 cores: the full daa_u1.00nmi set, and the seven-set study (minutes).
GOAL_MIN = {"daa_u1.00nmi": 10.0}
STUDY_GOAL_MIN = 120.0


def _row_function(set_name: str):
    """``(row(id), family size)`` for this revision of the code."""
    from aamverify.model import load_model

    model = load_model(None)
    try:
        from aamverify.flight.kinds import scenario_row, setup_of
    except ImportError:  # a revision before aamverify.flight: the flat campaign module
        pass
    else:
        setup = setup_of(model, set_name)
        return (lambda i: scenario_row(setup, i)), setup.family.count
    from aamverify import campaign

    if hasattr(campaign, "campaign_setup"):
        setup = campaign.campaign_setup(model, set_name)
        return (lambda i: campaign.scenario_row(setup, i)), setup.family.count
    setup = campaign.daa_setup(model, set_name)

    def row(i: int):
        scenario, _, m = campaign.simulate_scenario(setup, i)
        return campaign.metrics_row(i, scenario, m)

    return row, setup.family.count


def measure(set_name: str, sample: int, seed: int) -> dict:
    """One timed pass over the sample (after a warm-up): CPU seconds and the count."""
    import numpy as np

    try:
        row, count = _row_function(set_name)
    except Exception as exc:  # noqa: BLE001 - a revision that cannot fly the set says why
        return {"set": set_name, "error": f"{type(exc).__name__}: {exc}"}
    ids = np.random.default_rng(seed).choice(count, min(sample, count), replace=False)
    if set_name.startswith("strategic"):
        ids = _whole_orbits(set_name, ids, sample)
    row(int(ids[0]))
    cpu = time.process_time()
    for i in ids:
        row(int(i))
    return {"set": set_name, "count": count, "n": len(ids), "cpu_s": time.process_time() - cpu}


def _whole_orbits(set_name: str, ids, sample: int):
    """Whole symmetry orbits of the sampled ids, in their order, until ``sample`` scenarios: a
    Strategic plan is read (the plan store) or solved once per orbit and process
    (``flight.schedules``), so a sample of single scenarios (296 orbits in 300 ids) would pay
    that nearly every time, where a campaign pays it once per 11.9 scenarios (10,310 orbits in
    122,415)."""
    import numpy as np

    from aamverify.flight.kinds import setup_of
    from aamverify.model import load_model

    fam = setup_of(load_model(None), set_name).family
    out: list[int] = []
    seen: set[int] = set()
    for sid in ids:
        if len(out) >= sample:
            break
        orbit = sorted(set(fam.orbit(int(sid))))
        if orbit[0] not in seen:
            seen.add(orbit[0])
            out += orbit
    return np.array(out[:max(sample, 1)], dtype=np.int64)


def _measure_in(tree: Path, set_name: str, sample: int, seed: int) -> dict:
    env = dict(os.environ, PYTHONPATH=str(tree))
    out = subprocess.run([sys.executable, str(Path(__file__).resolve()), "--one", set_name,
                          "--sample", str(sample), "--seed", str(seed)],
                         cwd=tree, env=env, capture_output=True, text=True, check=False)
    if out.returncode != 0:
        return {"set": set_name, "error": out.stderr.strip().splitlines()[-1:]}
    return json.loads(out.stdout.strip().splitlines()[-1])


def rotation_agreement(set_name: str, n: int, seed: int) -> dict:
    """Share of rotated runs whose outcome equals the unrotated run's (see the docstring)."""
    import numpy as np

    from aamverify.flight.kinds import fly_scenario, setup_of
    from aamverify.model import load_model

    setup = setup_of(load_model(None), set_name)
    fam = setup.family
    ids = np.random.default_rng(seed).choice(fam.count, n, replace=False)
    keys = ("flags", "hmd_1mm", "hmd_1m")
    agree = dict.fromkeys(keys, 0)
    runs, worst = 0, 0.0
    for sid in ids:
        orbit = fam.orbit(int(sid))
        base = fly_scenario(setup, orbit[0]).metrics
        for other in sorted(set(orbit[1:]) - {orbit[0]}):
            m = fly_scenario(setup, other).metrics
            runs += 1
            agree["flags"] += all(bool(getattr(m, f)) == bool(getattr(base, f))
                                  for f in ("timeout", "excursion", "hmd_violation"))
            d = abs(m.hmd_m - base.hmd_m)
            worst = max(worst, d)
            agree["hmd_1mm"] += d < 1e-3
            agree["hmd_1m"] += d < 1.0
    return {"set": set_name, "rotated_runs": runs, "worst_hmd_diff_m": worst,
            **{k: v / runs for k, v in agree.items()}}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--sets", nargs="+", default=list(DEFAULT_SETS))
    ap.add_argument("--sample", type=int, default=300)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--baseline", metavar="REV")
    ap.add_argument("--rotation", type=int, default=0, metavar="N")
    ap.add_argument("--one", help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    sys.path.insert(0, os.environ.get("PYTHONPATH") or str(ROOT))
    if args.one:
        print(json.dumps(measure(args.one, args.sample, args.seed)))
        return 0

    # a SIGTERM unwinds like Ctrl-C, so that the baseline worktree is removed
    signal.signal(signal.SIGTERM, lambda *_: sys.exit(143))
    with tempfile.TemporaryDirectory(prefix="aamverify-baseline-") as tmp:
        base_tree = None
        if args.baseline:
            base_tree = Path(tmp) / "tree"
            subprocess.run(["git", "worktree", "add", "--detach", str(base_tree),
                            args.baseline], cwd=ROOT, check=True, capture_output=True)
        try:
            print(f"campaign benchmark: sample {args.sample} (seed {args.seed}), median of "
                  f"{args.repeats}, projection on {args.workers} workers, {os.cpu_count()} "
                  f"cores, load {os.getloadavg()[0]:.1f}")
            projected: dict[str, float] = {}
            for s in args.sets:
                runs: dict[str, list[dict]] = {"this tree": []}
                if base_tree is not None:
                    runs[f"baseline {args.baseline}"] = []
                for _ in range(args.repeats):
                    runs["this tree"].append(_measure_in(ROOT, s, args.sample, args.seed))
                    if base_tree is not None:
                        runs[f"baseline {args.baseline}"].append(
                            _measure_in(base_tree, s, args.sample, args.seed))
                for label, rs in runs.items():
                    bad = [r for r in rs if "error" in r]
                    if bad:
                        print(f"  {s:15s} {label:22s} cannot fly: {bad[0]['error']}")
                        continue
                    cpu = ", ".join(f"{r['cpu_s']:.1f}" for r in rs)
                    rate = statistics.median(r["n"] / r["cpu_s"] for r in rs)
                    full = rs[0]["count"] / (rate * args.workers)
                    goal = GOAL_MIN.get(s)
                    met = "" if goal is None else (
                        f"   goal <= {goal:.0f} min: {'met' if full / 60 <= goal else 'NOT met'}")
                    print(f"  {s:15s} {label:22s} {rate:8.1f} scenarios/CPU s   full set "
                          f"({rs[0]['count']:,}) ≈ {full / 60:6.1f} min on {args.workers} "
                          f"workers   (runs: {cpu} CPU s){met}")
                    if label == "this tree":
                        projected[s] = full / 60
            if set(STUDY_SETS) <= set(projected):
                total = sum(projected[s] for s in STUDY_SETS)
                print(f"  the seven-set study ≈ {total:.1f} min on {args.workers} workers   goal "
                      f"<= {STUDY_GOAL_MIN:.0f} min: "
                      f"{'met' if total <= STUDY_GOAL_MIN else 'NOT met'}")
        finally:
            if base_tree is not None:
                subprocess.run(["git", "worktree", "remove", "--force", str(base_tree)],
                               cwd=ROOT, check=False, capture_output=True)
    if args.rotation:
        for s in args.sets:
            if s.startswith("daa_u"):
                r = rotation_agreement(s, args.rotation, args.seed)
                print(f"  rotation {s}: {r['rotated_runs']} rotated runs; same flags "
                      f"{r['flags']:.2%}, HMD within 1 mm {r['hmd_1mm']:.2%}, within 1 m "
                      f"{r['hmd_1m']:.2%}; worst HMD difference {r['worst_hmd_diff_m']:.1f} m")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
