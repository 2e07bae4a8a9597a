"""``aamverify campaign run``: simulate a whole DAA set (or its first N scenarios) and write one
metrics row per scenario plus the paper's Fig. 8–10 summary."""

from __future__ import annotations

import argparse
import random
import signal
from pathlib import Path

from aamverify.cli.common import (
    EPILOG,
    EXIT_OK,
    add_common,
    load_model_arg,
    print_json,
    progress_bar,
    workers_of,
)
from aamverify.cli.simulate_daa import dthr_nmi
from aamverify.errors import InputError


def _limit(text: str) -> int:
    try:
        return int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"--limit {text!r} is not an integer") from None


def _workers(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"--workers {text!r} is not an integer") from None
    if not 1 <= value <= 256:
        raise argparse.ArgumentTypeError(f"--workers {value} is out of range: allowed 1..256")
    return value


def register(groups: dict) -> None:
    """Add ``campaign run``."""
    p = groups["campaign"].add_parser("run", epilog=EPILOG,
                                      help="simulate a DAA set; per-scenario CSV and summary")
    cover = p.add_mutually_exclusive_group()
    cover.add_argument("--limit", type=_limit, default=None, metavar="N",
                       help="only the first N scenarios in id order (default: the whole set)")
    cover.add_argument("--sample", type=_limit, default=None, metavar="N",
                       help="N scenarios drawn uniformly with --seed (in id order)")
    p.add_argument("--seed", type=int, default=0, help="seed of --sample (default 0)")
    p.add_argument("--workers", type=_workers, default=None, metavar="K",
                   help="worker processes (default: all cores)")
    p.add_argument("--dthr-nmi", type=dthr_nmi, default=None, metavar="NMI",
                   help="DAA well-clear distance, overriding the set's")
    p.add_argument("--out", required=True, metavar="DIR",
                   help="folder for scenarios.csv and summary.json (created if missing)")
    add_common(p, "daa_u1.00nmi")
    p.set_defaults(func=cmd_run)


def prepare_out_dir(path: str) -> list[Path]:
    """Fail before any work when DIR cannot hold the outputs: create it if missing and write a
    probe file. Returns the folders it created (to remove again if the run fails)."""
    target = Path(path)
    if target.exists() and not target.is_dir():
        raise InputError(f"--out {path}: is a file: allowed a folder (existing or to create)")
    created = [p for p in (target, *target.parents) if not p.exists()]
    try:
        target.mkdir(parents=True, exist_ok=True)
        probe = target / ".aamverify-write-probe"
        probe.write_text("")
        probe.unlink()
    except OSError as exc:
        remove_created(created)
        raise InputError(f"--out {path}: cannot write there ({exc.strerror}): allowed a "
                         "writable folder") from None
    return created


def remove_created(created: list[Path]) -> None:
    """Remove the folders :func:`prepare_out_dir` created, innermost first, if still empty."""
    for folder in created:
        try:
            folder.rmdir()
        except OSError:
            return


def _interrupt(signum, frame) -> None:
    raise KeyboardInterrupt


def cmd_run(args: argparse.Namespace) -> int:
    from aamverify.campaign import daa_family

    if args.aircraft is not None and args.aircraft != 4:
        raise InputError(f"--aircraft {args.aircraft}: allowed 4 (the DAA sets fly 4 aircraft)")
    model = load_model_arg(args)
    count = daa_family(model, args.set).count
    for flag, value in (("--limit", args.limit), ("--sample", args.sample)):
        if value is not None and not 1 <= value <= count:
            raise InputError(f"{flag} {value} is out of range: allowed 1..{count}")
    created = prepare_out_dir(args.out)
    try:
        return _run(args, model, count)
    except BaseException:
        remove_created(created)
        raise


def _run(args: argparse.Namespace, model, count: int) -> int:
    from aamverify.campaign import daa_setup, run_campaign, summarise, timed, write_outputs

    setup = daa_setup(model, args.set, args.dthr_nmi)
    if args.sample is not None:
        ids = sorted(random.Random(args.seed).sample(range(count), args.sample))
        coverage = f"random sample of {args.sample} of {count} (seed {args.seed})"
    else:
        ids = range(count if args.limit is None else args.limit)
        coverage = ("all scenarios" if len(ids) == count
                    else f"first {len(ids)} of {count} in id order")
    n = len(ids)
    workers = workers_of(args)
    previous = signal.signal(signal.SIGTERM, _interrupt)  # stop the workers too, write nothing
    try:
        with progress_bar(n, "scn", f"campaign {args.set}") as bar:
            rows, wall, cpu = timed(lambda: run_campaign(setup, ids, workers, bar.update))
    finally:
        signal.signal(signal.SIGTERM, previous)
    summary = summarise(setup, rows, wall, workers, coverage, cpu)
    try:
        csv_path, summary_path = write_outputs(args.out, setup.columns, rows, summary)
    except OSError as exc:
        raise InputError(f"--out {args.out}: writing the results failed ({exc.strerror}); "
                         "nothing was written") from None
    if args.json:
        print_json(summary)
        return EXIT_OK
    s = summary
    print(f"campaign {s['set']} (DTHR {s['dthr_nmi']:g} nmi): {s['scenarios']} scenarios "
          f"({coverage}) in {s['wall_time_s']} s on {workers} workers "
          f"({s['scenarios_per_s']} scenarios/s; {s['cpu_time_s']} CPU s, "
          f"{s['scenarios_per_cpu_s']} scenarios per CPU second; load average "
          f"{s['load_average_1min_at_end']})")
    print(f"  HMD          mean {s['hmd_mean_m']:.1f} m ({s['hmd_mean_nmi']:.3f} nmi), min "
          f"{s['hmd_min_m']:.1f} m ({s['hmd_min_nmi']:.3f} nmi, scenario "
          f"{s['hmd_min_scenario']}); sampled mean {s['hmd_sampled_mean_m']:.1f} m, min "
          f"{s['hmd_sampled_min_m']:.1f} m")
    for key in ("hmd_violation", "excursion", "timeout"):
        print(f"  {key:12} {s[key]['count']} ({100 * s[key]['rate']:.3f} %)")
    print(f"  < 2,000 ft   {s['scenarios_under_2000ft']} scenarios, {s['pairs_under_2000ft']} "
          f"pairs; < 500 ft {s['scenarios_under_500ft']} scenarios, "
          f"{s['pairs_under_500ft']} pairs")
    print(f"  extra        mean {s['extra_distance_mean_m']:.1f} m, mean std across aircraft "
          f"{s['extra_distance_std_mean_m']:.1f} m")
    print(f"  wrote        {csv_path}, {summary_path}")
    return EXIT_OK
