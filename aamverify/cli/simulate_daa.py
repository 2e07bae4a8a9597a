"""``aamverify simulate daa``: fly one scenario of a DAA set and print its trajectories and
metrics; ``--plot`` draws it like the paper's Fig. 5. A recovery set (``daa_rec*``) flies the
regulars on their strategic plans with DAA and the late intruder (:mod:`aamverify.flight.recovery`);
its rows add each aircraft's mode (plan, daa, or the resume criterion) per instant."""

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
from aamverify.errors import InputError


def dthr_nmi(text: str) -> float:
    """``--dthr-nmi``: a number; which numbers are allowed is the model's rule
    (``Daa.check_dthr``), checked where the model is loaded."""
    try:
        return float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"--dthr-nmi {text!r} is not a number: allowed one "
                                         "of the model's [daa] dthr_nmi") from None


def register(groups: dict) -> None:
    """Add ``simulate daa``."""
    p = groups["simulate"].add_parser("daa", epilog=EPILOG,
                                      help="one scenario flown with DAA (the paper's Fig. 4)")
    p.add_argument("--scenario", type=scenario_id, required=True, metavar="ID")
    p.add_argument("--dthr-nmi", type=dthr_nmi, default=None, metavar="NMI",
                   help="DAA well-clear distance, overriding the set's (paper: 0.66 or 1.0)")
    p.add_argument("--plot", metavar="OUT.png", help="draw the trajectories (Fig. 5 style)")
    add_common(p, "daa_u1.00nmi")
    p.set_defaults(func=cmd_simulate)


def _xy(p: tuple[float, float]) -> list[float | None]:
    return [round(v, 3) + 0.0 if math.isfinite(v) else None for v in p]


def _num(v: float, nd: int = 3) -> float | str | None:
    if math.isnan(v):
        return None
    return round(v, nd) + 0.0 if math.isfinite(v) else str(v)  # + 0.0: no "-0.0"


def _fly(model, args):
    """``(setup, scenario, trajectory, metrics, recovery flight or None)``."""
    from aamverify.flight.kinds import fly_scenario, setup_of

    setup = setup_of(model, args.set, args.dthr_nmi, kinds=("daa", "daa-recovery"))
    setup.family.check_id(args.scenario)
    if args.plot:
        check_writable(args.plot, "--plot")
    f = fly_scenario(setup, args.scenario)
    return setup, f.scenario, f.trajectory, f.metrics, f.recovery


def cmd_simulate(args: argparse.Namespace) -> int:
    from aamverify.flight.recovery import MODE_NAMES

    if args.aircraft is not None and args.aircraft != 4:
        raise InputError(f"--aircraft {args.aircraft}: allowed 4 (the DAA sets fly 4 aircraft)")
    model = load_model_arg(args)
    if args.dthr_nmi is not None:
        model.daa.check_dthr(args.dthr_nmi, "--dthr-nmi")
    setup, scenario, traj, m, rec = _fly(model, args)
    columns = ["t_s", "x_m", "y_m", "track_deg", "alert"] + (["mode"] if rec else [])
    aircraft = []
    for i, mission in enumerate(scenario.missions):
        c = m.cpa[i]
        e = int(traj.end_step[i])
        aircraft.append({
            "id": f"V{i}", "origin": mission.origin, "destination": mission.destination,
            "arrived": bool(traj.arrived[i]), "end_time_s": _num(float(traj.end_time_s[i])),
            "flown_m": _num(float(m.flown_m[i])), "straight_m": _num(float(m.straight_m[i])),
            "extra_m": _num(float(m.extra_m[i])),
            "cpa": {"distance_m": _num(c.distance_m), "time_s": _num(c.time_s),
                    "own_xy_m": _xy(c.own_xy), "other": f"V{c.other}" if c.other >= 0 else None,
                    "other_xy_m": _xy(c.other_xy)},
            "trajectory": {
                "columns": columns,
                "rows": [[round(k * setup.flight.decision_period_s, 3),
                          round(float(traj.state[k, i, 0]), 3),
                          round(float(traj.state[k, i, 1]), 3),
                          round(math.degrees(float(traj.state[k, i, 2])), 4),
                          int(traj.alert[k, i])]
                         + ([MODE_NAMES[int(rec.mode[k, i])].split(" (")[0]] if rec else [])
                         for k in range(int(traj.start_step[i]), e + 1)],
            },
        })
        if rec is not None:
            intruder = i == len(scenario.missions) - 1
            aircraft[-1].update({
                "role": "intruder" if intruder else "regular",
                "appears_s": float(rec.start_s[i]),
                "flight_time_s": _num(float(m.flight_time_s[i])),
                "cells": None if intruder else list(rec.schedules[i].cells),
                "deviated": bool(rec.deviated[i]),
                "resumes": {f"criterion{k + 1}": int(rec.resumes[i, k]) for k in range(3)},
            })
    data = {
        "set": args.set, "scenario": args.scenario, "dthr_nmi": setup.dthr_nmi,
        "guidance": "daa" if rec is None else "daa recovery (strategic plans with DAA)",
        "hmd_m": _num(m.hmd_m), "hmd_time_s": _num(m.hmd_time_s),
        "hmd_sampled_m": _num(m.hmd_sampled_m), "hmd_violation": m.hmd_violation,
        "pairs_under_2000ft": m.pairs_under_astm, "pairs_under_500ft": m.pairs_under_nmac,
        "max_radius_m": _num(m.max_radius_m), "excursion": m.excursion, "timeout": m.timeout,
        "extra_mean_m": _num(m.extra_mean_m), "extra_std_m": _num(m.extra_std_m),
        "exact_min_error_bound_m": _num(m.exact_error_bound_m, 4),
        "aircraft": aircraft,
    }
    if args.plot:
        from aamverify.exchange.figures import plot_trajectories

        extra = {}
        if rec is not None:
            from aamverify.flight.recovery import MODE_DAA

            extra = {"cell_paths": [s.cells for s in rec.schedules],
                     "marks": rec.mode == MODE_DAA, "marks_label": "obeyed DAA alert"}
        plot_trajectories(setup.family.lattice, scenario, traj, m, args.plot,
                          title=f"{args.set} scenario {args.scenario} "
                                f"(DTHR {setup.dthr_nmi:g} nmi)", **extra)
        data["plot"] = args.plot
    if args.json:
        print_json(data)
        return EXIT_OK
    flags = [k for k in ("hmd_violation", "excursion", "timeout") if data[k]]
    print(f"scenario {args.scenario} of {args.set} (DTHR {setup.dthr_nmi:g} nmi): "
          f"{', '.join(flags) if flags else 'no unsafe event'}")
    for a in aircraft:
        cpa = a["cpa"]
        role = ""
        if rec is not None:
            r = a["resumes"]
            role = (f" [intruder from {a['appears_s']:g} s]" if a["role"] == "intruder" else
                    f" [regular, cells {' '.join(map(str, a['cells']))}; "
                    + ("deviated, resumes by criteria 1/2/3: "
                       f"{r['criterion1']}/{r['criterion2']}/{r['criterion3']}]"
                       if a["deviated"] else "on plan throughout]"))
        print(f"  {a['id']} {a['origin']}->{a['destination']}{role}: "
              f"{'arrived' if a['arrived'] else 'TIMEOUT'} at {a['end_time_s']} s, "
              f"extra {a['extra_m']} m; CPA {cpa['distance_m']} m with {cpa['other']} at "
              f"{cpa['time_s']} s")
    print(f"actual HMD {data['hmd_m']} m at {data['hmd_time_s']} s (sampled every "
          f"{setup.metrics.sample_period_s:g} s: {data['hmd_sampled_m']} m); max radius "
          f"{data['max_radius_m']} m; extra distance mean {data['extra_mean_m']} m, "
          f"std {data['extra_std_m']} m")
    if args.plot:
        print(f"plot: {args.plot}")
    return EXIT_OK
