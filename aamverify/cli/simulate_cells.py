"""``aamverify simulate strategic``: one scenario's proved optimal plan flown cell to cell in
the continuous flight model, its metrics and the contract check; ``--plot`` draws it like the
paper's Fig. 6. (``simulate collaborative --plot`` flies a Collaborative play the same way.)"""

from __future__ import annotations

import argparse
import math

from aamverify.cli.common import (
    EPILOG,
    EXIT_OK,
    add_common,
    check_writable,
    load_model_arg,
    print_json,
    scenario_id,
)


def register(groups: dict) -> None:
    """Add ``simulate strategic``."""
    p = groups["simulate"].add_parser(
        "strategic", epilog=EPILOG,
        help="one scenario's optimal plan flown continuously, cell to cell (Fig. 6)")
    p.add_argument("--scenario", type=scenario_id, required=True, metavar="ID")
    p.add_argument("--plot", metavar="OUT.png", help="draw the trajectories (Fig. 6 style)")
    add_common(p, "strategic_u")
    p.set_defaults(func=cmd_simulate)


def _num(v: float, nd: int = 3) -> float | str | None:
    if math.isnan(v):
        return None
    return round(v, nd) + 0.0 if math.isfinite(v) else str(v)


def flight_report(flight) -> dict:
    """The JSON-able report of one flown cell scenario (a :class:`Flight`)."""
    from aamverify.flight.cells import CONTRACT_TOLERANCE_M

    setup, scenario_id, scenario = flight.setup, flight.case.scenario, flight.scenario
    m, excess, status = flight.metrics, flight.contract_excess, flight.status
    traj = flight.trajectory
    aircraft = []
    for i, (mission, sched) in enumerate(zip(scenario.missions, flight.schedules, strict=True)):
        c = m.cpa[i]
        aircraft.append({
            "id": f"V{i}", "origin": mission.origin, "destination": mission.destination,
            "cells": list(sched.cells), "centroid_times_s": [_num(t) for t in sched.times],
            "stuck": sched.stuck, "arrived": bool(traj.arrived[i]),
            "flight_time_s": _num(float(m.flight_time_s[i])), "extra_m": _num(float(m.extra_m[i])),
            "contract_excess_m": _num(float(excess[i])),
            "cpa": {"distance_m": _num(c.distance_m), "time_s": _num(c.time_s),
                    "other": f"V{c.other}" if c.other >= 0 else None},
        })
    data = {
        "set": setup.set_name, "scenario": scenario_id, "method": setup.method,
        "status": status, "hmd_m": _num(m.hmd_m), "hmd_time_s": _num(m.hmd_time_s),
        "hmd_sampled_m": _num(m.hmd_sampled_m), "hmd_violation": m.hmd_violation,
        "pairs_under_2000ft": m.pairs_under_astm, "pairs_under_500ft": m.pairs_under_nmac,
        "max_radius_m": _num(m.max_radius_m), "excursion": m.excursion, "timeout": m.timeout,
        "extra_mean_m": _num(m.extra_mean_m), "extra_std_m": _num(m.extra_std_m),
        "track_error_m": _num(flight.cells.track_error_m),
        "contract_excess_m": _num(float(excess.max())),
        "contract_tolerance_m": CONTRACT_TOLERANCE_M, "aircraft": aircraft,
    }
    return data


def print_flight(data: dict) -> None:
    """The text form of :func:`flight_report`."""
    flags = [k for k in ("hmd_violation", "excursion", "timeout") if data[k]]
    print(f"scenario {data['scenario']} of {data['set']} flown cell to cell ({data['status']}): "
          f"{', '.join(flags) if flags else 'no unsafe event'}")
    for a in data["aircraft"]:
        cells = " ".join(f"{c}@{t}s" for c, t in zip(a["cells"], a["centroid_times_s"],
                                                     strict=True))
        end = "arrived" if a["arrived"] else ("STUCK" if a["stuck"] else "TIMEOUT")
        print(f"  {a['id']} {a['origin']}->{a['destination']}: {cells}; {end}, flight "
              f"{a['flight_time_s']} s, extra {a['extra_m']} m; CPA {a['cpa']['distance_m']} m "
              f"with {a['cpa']['other']}")
    print(f"actual HMD {data['hmd_m']} m at {data['hmd_time_s']} s (sampled {data['hmd_sampled_m']}"
          f" m); extra distance mean {data['extra_mean_m']} m, std {data['extra_std_m']} m; "
          f"tracking error {data['track_error_m']} m, contract excess "
          f"{data['contract_excess_m']} m (tolerance {data['contract_tolerance_m']:g} m)")


def plot_flight(flight, data: dict, out: str, title: str) -> None:
    from aamverify.exchange.figures import plot_trajectories

    plot_trajectories(flight.setup.family.lattice, flight.scenario, flight.trajectory,
                      flight.metrics, out, title=title,
                      cell_paths=[s.cells for s in flight.schedules])
    data["plot"] = out


def cmd_simulate(args: argparse.Namespace) -> int:
    from aamverify.errors import InputError
    from aamverify.flight.kinds import fly_scenario, setup_of

    model = load_model_arg(args)
    spec = model.set(args.set)
    if spec.method != "strategic":
        allowed = [n for n, s in model.sets.items() if s.method == "strategic"]
        raise InputError(f"--set {args.set}: a {spec.method} set: allowed {', '.join(allowed)}")
    if args.aircraft is not None and args.aircraft != model.aircraft.count:
        raise InputError(f"--aircraft {args.aircraft}: allowed {model.aircraft.count}")
    setup = setup_of(model, args.set)
    setup.family.check_id(args.scenario)
    if args.plot:
        check_writable(args.plot, "--plot")
    flight = fly_scenario(setup, args.scenario)
    data = flight_report(flight)
    if args.plot:
        plot_flight(flight, data, args.plot,
                    f"{args.set} scenario {args.scenario}: optimal plan flown cell to cell")
    if args.json:
        print_json(data)
        return EXIT_OK
    print_flight(data)
    if args.plot:
        print(f"plot: {args.plot}")
    return EXIT_OK
