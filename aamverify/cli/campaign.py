"""``aamverify campaign run``: simulate a whole DAA set (or its first N scenarios) and write one
metrics row per scenario plus the paper's Fig. 8–10 summary."""

from __future__ import annotations

import argparse
import signal
from pathlib import Path

from aamverify.cli.common import (
    EPILOG,
    EXIT_OK,
    Termination,
    add_common,
    add_executor,
    check_executor,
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


def _ids_file(text: str) -> str:
    return text


def register(groups: dict) -> None:
    """Add ``campaign run`` and ``campaign compare``."""
    p = groups["campaign"].add_parser(
        "run", epilog=EPILOG,
        help="simulate a whole set (any method); per-scenario Parquet table and summary")
    cover = p.add_mutually_exclusive_group()
    cover.add_argument("--limit", type=_limit, default=None, metavar="N",
                       help="only the first N scenarios in id order (default: the whole set)")
    cover.add_argument("--sample", type=_limit, default=None, metavar="N",
                       help="N scenarios drawn uniformly with --seed (in id order)")
    cover.add_argument("--ids", type=_ids_file, default=None, metavar="FILE",
                       help="the scenario ids of a file, one a line (run in id order)")
    p.add_argument("--seed", type=int, default=0, help="seed of --sample (default 0)")
    p.add_argument("--workers", type=_workers, default=None, metavar="K",
                   help="worker processes of the local executor (default: all cores)")
    add_executor(p, "scenarios per task (default 32 local, 256 dask)")
    p.add_argument("--checkpoint-s", type=float, default=10.0, metavar="S",
                   help="commit finished rows to disk at least every S seconds (default 10)")
    p.add_argument("--resume", action="store_true",
                   help="finish the campaign already in --out (after a crash or kill)")
    p.add_argument("--format", choices=("parquet", "csv", "both"), default="parquet",
                   help="the per-scenario table: scenarios.parquet (default), .csv, or both")
    p.add_argument("--dthr-nmi", type=dthr_nmi, default=None, metavar="NMI",
                   help="DAA well-clear distance, overriding the set's (DAA sets only)")
    p.add_argument("--protocol", metavar="FILE",
                   help="Collaborative protocol file (default models/collaborative-safe.toml)")
    p.add_argument("--out", required=True, metavar="DIR",
                   help="the campaign folder (created if missing)")
    add_common(p, "daa_u1.00nmi")
    p.set_defaults(func=cmd_run)
    c = groups["campaign"].add_parser(
        "compare", epilog=EPILOG,
        help="campaign folders beside a study's sets: the beyond-the-paper table")
    c.add_argument("campaigns", nargs="+", metavar="DIR", help="finished campaign folders")
    c.add_argument("--study", default="reports/study", metavar="DIR",
                   help="the committed study folder (default reports/study)")
    c.add_argument("--out", metavar="FILE",
                   help="write the table (Markdown) and FILE.json beside it; default: print")
    c.set_defaults(func=cmd_compare)


def cmd_compare(args: argparse.Namespace) -> int:
    import json

    from aamverify.study.beyond import beyond_rows, beyond_table

    rows = beyond_rows(args.study, args.campaigns)
    table = beyond_table(rows)
    if args.out is None:
        print(table, end="")
        return EXIT_OK
    out = Path(args.out)
    out.write_text(table, encoding="utf-8")
    out.with_suffix(".json").write_text(json.dumps(rows, indent=2) + "\n", encoding="utf-8")
    print(f"wrote {out}, {out.with_suffix('.json')}")
    return EXIT_OK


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


def _read_ids(path: str, count: int) -> list[int]:
    try:
        lines = Path(path).read_text(encoding="utf-8").split()
    except (OSError, UnicodeDecodeError) as exc:
        raise InputError(f"--ids {path}: cannot read it ({exc}): allowed a text file of "
                         "scenario ids, one a line") from None
    ids = []
    for k, text in enumerate(lines, start=1):
        try:
            value = int(text)
        except ValueError:
            raise InputError(f"--ids {path}: item {k} {text!r} is not an integer: allowed "
                             f"scenario ids 0..{count - 1}, one a line") from None
        if not 0 <= value < count:
            raise InputError(f"--ids {path}: id {value} is out of range: allowed 0..{count - 1}")
        ids.append(value)
    if not ids:
        raise InputError(f"--ids {path}: no ids: allowed scenario ids 0..{count - 1}, one a line")
    if len(set(ids)) != len(ids):
        dup = next(i for i in ids if ids.count(i) > 1)
        raise InputError(f"--ids {path}: id {dup} is listed twice: allowed each id once")
    return sorted(ids)


def cmd_run(args: argparse.Namespace) -> int:
    from aamverify.flight.kinds import setup_of

    model = load_model_arg(args)
    model.set(args.set)
    if args.aircraft is not None and args.aircraft != model.aircraft.count:
        raise InputError(f"--aircraft {args.aircraft}: allowed {model.aircraft.count} (the "
                         "model file's count)")
    cluster = check_executor(args)
    if not args.checkpoint_s > 0:
        raise InputError(f"--checkpoint-s {args.checkpoint_s}: allowed > 0 seconds")
    setup = setup_of(model, args.set, args.dthr_nmi, args.protocol)
    count = setup.family.count
    for flag, value in (("--limit", args.limit), ("--sample", args.sample)):
        if value is not None and not 1 <= value <= count:
            raise InputError(f"{flag} {value} is out of range: allowed 1..{count}")
    created = prepare_out_dir(args.out)
    try:
        return _run(args, model, setup, count, cluster)
    except BaseException:
        remove_created(created)
        raise


def _coverage(args: argparse.Namespace, count: int) -> tuple[list[int] | range, str]:
    if args.ids is not None:
        ids = _read_ids(args.ids, count)
        return ids, f"{len(ids)} ids of {count} from {args.ids}"
    from aamverify.campaign.engine import select_ids

    return select_ids(count, args.limit, args.sample, args.seed)


def _run(args: argparse.Namespace, model, setup, count: int, cluster) -> int:
    from aamverify.campaign.engine import campaign_manifest, run_stored

    ids, coverage = _coverage(args, count)
    manifest = campaign_manifest(model, setup, ids, coverage)
    workers = workers_of(args) if args.executor == "local" else None
    terminate = Termination(defer=args.executor == "local" and workers == 1)
    previous = signal.signal(signal.SIGTERM, terminate)  # stop the workers, keep the chunks
    try:
        summary, written = run_stored(
            setup, ids, args.out, manifest, resume=args.resume, fmt=args.format,
            executor=args.executor, workers=workers, scheduler=cluster,
            batch=args.batch, checkpoint_s=args.checkpoint_s,
            progress=lambda total, done: terminate.bar(
                progress_bar(total, "scn", f"campaign {args.set}", initial=done)))
    finally:
        signal.signal(signal.SIGTERM, previous)
    if args.json:
        print_json(summary)
        return EXIT_OK
    _print_summary(summary, written)
    return EXIT_OK


def _print_summary(s: dict, written) -> None:
    where = (f"on {s['workers']} workers" if s.get("executor") == "local"
             else f"on the Dask cluster {s.get('scheduler')}")
    what = s["set"] + (f" (DTHR {s['dthr_nmi']:g} nmi)" if s.get("dthr_nmi") else
                       f" ({s['guidance']})")
    print(f"campaign {what}: {s['scenarios']} scenarios ({s['coverage']}; "
          f"{s['rows_this_run']} simulated by this run, {s['rows_resumed']} resumed) in "
          f"{s['wall_time_s']} s {where} ({s['scenarios_per_s']} scenarios/s; "
          f"{s['cpu_time_s']} CPU s, {s['scenarios_per_cpu_s']} scenarios per CPU second; "
          f"load average {s['load_average_1min_at_end']})")
    print(f"  HMD          mean {s['hmd_mean_m']:.1f} m ({s['hmd_mean_nmi']:.3f} nmi), min "
          f"{s['hmd_min_m']:.1f} m ({s['hmd_min_nmi']:.3f} nmi, scenario "
          f"{s['hmd_min_scenario']}); sampled mean {s['hmd_sampled_mean_m']:.1f} m, min "
          f"{s['hmd_sampled_min_m']:.1f} m")
    for key in ("hmd_violation", "excursion", "timeout"):
        print(f"  {key:12} {s[key]['count']} ({100 * s[key]['rate']:.3f} %)")
    if "timeout_chains" in s:
        c = s["timeout_chains"]
        print(f"  chains       linear {c['linear']}, loop {c['loop']}, other {c['other']} "
              "(paper Appendix A; aamverify/flight/chains.py)")
    print(f"  < 2,000 ft   {s['scenarios_under_2000ft']} scenarios, {s['pairs_under_2000ft']} "
          f"pairs; < 500 ft {s['scenarios_under_500ft']} scenarios, "
          f"{s['pairs_under_500ft']} pairs")
    print(f"  extra        mean {s['extra_distance_mean_m']:.1f} m, mean std across aircraft "
          f"{s['extra_distance_std_mean_m']:.1f} m; flight time mean "
          f"{s['flight_time_mean_s']:.1f} s per aircraft")
    if "cells" in s:
        c = s["cells"]
        status = ", ".join(f"{k} {v}" for k, v in c["status"].items())
        print(f"  cells        plays: {status}; tracking error max {c['track_error_max_m']:.2f} m"
              f"; contract excess max {c['contract_excess_max_m']:.2f} m (tolerance "
              f"{c['contract_tolerance_m']:g} m)")
    if "recovery" in s:
        r = s["recovery"]
        res = r["resumes"]
        print(f"  recovery     {r['scenarios_with_a_deviation']} scenarios with a regular off "
              f"its plan ({r['regulars_deviated']} regulars); resumes by criterion 1/2/3: "
              f"{res['criterion1']}/{res['criterion2']}/{res['criterion3']}")
    if "coordination" in s:
        c = s["coordination"]
        broken = ", ".join(f"{k} {v}" for k, v in c["first_assumption_broken"].items())
        print(f"  coordination {c['mapped']} of {s['scenarios']} flights map onto the "
              f"abstraction ({100 * c['mapped_rate']:.1f} %; first assumption broken: "
              f"{broken or 'none'}); holds {c['holds_mean']:.2f}, leader's forced manoeuvres "
              f"{c['forced_mean']:.2f} per flight (docs/coordination.md)")
    print(f"  wrote        {', '.join(str(p) for p in written)}")
