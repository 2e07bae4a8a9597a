"""``aamverify simulate --replay FILE``: fly a replay file (``export --format json``) again and
check it reproduces the recorded trajectory bit for bit."""

from __future__ import annotations

import argparse

from aamverify.cli.common import EXIT_OK, print_json


def add_group_flags(group: argparse.ArgumentParser) -> None:
    """``--replay`` (and its ``--model``) on the ``simulate`` group itself."""
    group.add_argument("--replay", metavar="FILE.json",
                       help="fly a replay file of export --format json again; exit 0 when it "
                            "reproduces the recorded trajectory bit for bit")
    group.add_argument("--model", dest="replay_model", metavar="FILE",
                       help="with --replay: the model file (default: the one recorded)")
    group.add_argument("--json", dest="replay_json", action="store_true",
                       help="with --replay: print JSON")
    group.set_defaults(func=cmd_replay)


def check_group_flags(args: argparse.Namespace) -> None:
    """The group's flags belong to ``--replay``: before a method they would be ignored."""
    from aamverify.errors import InputError

    if getattr(args, "command", None) != "simulate" or getattr(args, "method", None) is None:
        return
    given = [flag for flag, value in (("--replay", args.replay), ("--model", args.replay_model),
                                      ("--json", args.replay_json)) if value]
    if given:
        raise InputError(f"simulate {' '.join(given)} {args.method}: before the method these "
                         f"flags belong to --replay: allowed after the method (simulate "
                         f"{args.method} {' '.join(given)} ...), or --replay FILE.json alone")


def register(groups: dict) -> None:
    """Nothing to add: ``--replay`` sits on the ``simulate`` group (``add_group_flags``)."""


def cmd_replay(args: argparse.Namespace) -> int:
    from aamverify.errors import InputError
    from aamverify.exchange.replay import replay
    from aamverify.exchange.sources import load_source, title_of

    if getattr(args, "method", None) is not None:  # a subcommand's own func runs instead
        raise InputError("simulate: --replay is not allowed with a method")
    if args.replay is None:
        raise InputError("simulate: allowed a method (daa, strategic, collaborative) or "
                         "--replay FILE.json")
    data, flight = replay(args.replay, args.replay_model)
    m = flight.metrics
    title = title_of(load_source(args.replay), flight)
    out = {"replay": args.replay, "identical": True, "title": title,
           "trajectory_sha256": data["trajectory_sha256"], "hmd_m": float(m.hmd_m),
           "hmd_time_s": float(m.hmd_time_s), "timeout": bool(m.timeout),
           "n_arrived": int(m.arrived.sum())}
    if args.replay_json:
        print_json(out)
    else:
        print(f"replay of {args.replay}: {title}: the same trajectory bit for bit "
              f"(sha256 {data['trajectory_sha256'][:16]}…); HMD {m.hmd_m:.3f} m at "
              f"{m.hmd_time_s:.1f} s")
    return EXIT_OK
