"""``aamverify study``: run (or resume) the paper's sets through the campaign engine and write
the report of its Figs 8–11 beside the paper's stated figures."""

from __future__ import annotations

import argparse
import shlex
import signal

from aamverify.cli.common import (
    EPILOG,
    EXIT_OK,
    Termination,
    load_model_arg,
    positive_int,
    print_json,
    progress_bar,
    worker_count,
    workers_of,
)


def _sets(values: list[str] | None) -> list[str] | None:
    """``--sets a,b c`` → ``[a, b, c]``."""
    if not values:
        return None
    return [name for v in values for name in v.split(",") if name]


def register(groups: dict) -> None:
    """Add ``study`` (a command of its own, not in a group)."""
    p = groups["root"].add_parser(
        "study", epilog=EPILOG,
        help="run the paper's sets and write its Figs 8-11 beside the paper's figures")
    p.add_argument("--out", required=True, metavar="DIR",
                   help="the study folder: DIR/<set>/ per set, DIR/README.md, the charts")
    p.add_argument("--sets", nargs="+", metavar="SET",
                   help="sets to run, comma- or space-separated (default: every set of the "
                        "model file)")
    p.add_argument("--sample", type=positive_int, default=None, metavar="N",
                   help="N scenarios drawn uniformly from each set (needs --seed)")
    p.add_argument("--seed", type=int, default=None, help="seed of --sample")
    p.add_argument("--workers", type=worker_count, default=None, metavar="K",
                   help="worker processes (default: all cores)")
    p.add_argument("--resume", action="store_true",
                   help="continue every set of DIR where it stopped")
    p.add_argument("--model", metavar="FILE", help="model file (default: models/paper.toml)")
    p.add_argument("--json", action="store_true", help="print the study table as JSON")
    p.set_defaults(func=cmd_study)


def command_line(args: argparse.Namespace) -> str:
    """The command that reproduces this study, as the README records it (a resume is
    recorded by the table's "rows resumed" column, not in the command)."""
    argv = ["aamverify", "study", "--out", args.out]
    if args.sets:
        argv += ["--sets", ",".join(_sets(args.sets) or [])]
    if args.sample is not None:
        argv += ["--sample", str(args.sample)]
    if args.seed is not None:
        argv += ["--seed", str(args.seed)]
    if args.workers is not None:
        argv += ["--workers", str(args.workers)]
    if args.model:
        argv += ["--model", args.model]
    return shlex.join(argv)  # without --resume: a resumed run gives the same rows


def cmd_study(args: argparse.Namespace) -> int:
    from aamverify.cli.campaign import prepare_out_dir, remove_created
    from aamverify.study.report import write_report
    from aamverify.study.runner import plan_study, run_study, study_dict

    model = load_model_arg(args)
    plan = plan_study(model, _sets(args.sets), args.sample, args.seed)
    created = prepare_out_dir(args.out)
    terminate = Termination()
    previous = signal.signal(signal.SIGTERM, terminate)  # keep the committed chunks
    try:
        study = run_study(model, plan, args.out, workers_of(args), args.resume,
                          progress=lambda name, total, done: terminate.bar(progress_bar(
                              total, "scn", f"study {name}", initial=done)))
        written = write_report(study, args.out, command_line(args))
    except BaseException:
        remove_created(created)
        raise
    finally:
        signal.signal(signal.SIGTERM, previous)
    if args.json:
        print_json(study_dict(study))
        return EXIT_OK
    for r in study.results:
        if not r.ran:
            print(f"{r.name:15} not run: {r.reason}")
            continue
        v = r.value
        print(f"{r.name:15} {r.scenarios:,} of {r.total:,}: HMD mean {v('hmd_mean_m'):.1f} m, "
              f"min {v('hmd_min_m'):.1f} m; violations {int(v('hmd_violation'))}, excursions "
              f"{int(v('excursion'))}, timeouts {int(v('timeout'))}; extra mean "
              f"{v('extra_distance_mean_m'):.1f} m (std mean "
              f"{v('extra_distance_std_mean_m'):.1f} m); "
              f"{r.cpu_time_s:.1f} CPU s")
    print(f"wrote {', '.join(str(p) for p in written)}")
    return EXIT_OK
