"""``aamverify daa bands``: DAIDALUS-format bands for an encounter file, scored when it has
answers."""

from __future__ import annotations

import argparse
import time

from aamverify.cli.common import (
    EPILOG,
    EXIT_OK,
    add_common,
    check_writable,
    load_model_arg,
    print_json,
    write_lines,
)
from aamverify.errors import InputError

_KEYS = ("alert_levels", "corrective_conflict_interval_s", "direction_bands_deg",
         "resolution_deg", "recovery")


def register(groups: dict) -> None:
    """Add ``daa bands``."""
    p = groups["daa"].add_parser(
        "bands", epilog=EPILOG,
        help="alert levels, track bands, resolutions and recovery for each encounter "
             "(conformance JSONL)")
    src = p.add_mutually_exclusive_group(required=True)
    src.add_argument("--input", metavar="FILE.jsonl",
                     help="encounters, one JSON object per line (ownship, traffic, optional "
                          "config and expected), each answered by a fresh stateless DAA")
    src.add_argument("--series", metavar="FILE.jsonl[.gz]",
                     help="stateful series, one per line (steps of one ownship over time), "
                          "each played through one stateful DAA (hysteresis of alerts, bands "
                          "and resolutions); plain or gzipped")
    p.add_argument("--dthr-nmi", type=float, default=None, metavar="NMI",
                   help="DTHR variant, one of the model's [daa] dthr_nmi (default: each "
                        "line's config, else the model's first, 0.66)")
    p.add_argument("--output", metavar="OUT.jsonl",
                   help="write one line per encounter (or series) with 'expected' set to the "
                        "computed answer (whole or not at all)")
    add_common(p, set_default=None)
    p.set_defaults(func=cmd_bands)


def _dthr_params(args: argparse.Namespace, model, items: list, src: str):
    """Each line's DTHR (``--dthr-nmi``, else its config, else the model's default) and the
    parameter vector of each DTHR used."""
    from aamverify.daa.conformance import config_dthr_nmi
    from aamverify.daa.params import params_array

    dthrs = []
    for item in items:
        d = args.dthr_nmi if args.dthr_nmi is not None else config_dthr_nmi(item)
        where = f"{src} line {item.line}: config {item.config!r} names DTHR"
        dthrs.append(model.daa.dthr_or_default(d, where))
    params = {d: params_array(model.daa, d, model.aircraft.ground_speed_mps,
                              model.aircraft.turn_rate_deg_s) for d in set(dthrs)}
    return dthrs, params


def cmd_bands(args: argparse.Namespace) -> int:
    from aamverify.daa.conformance import (
        compare,
        compute,
        read_cases,
        result_line,
        summarize,
    )

    if args.series is not None:
        return cmd_series(args)
    model = load_model_arg(args)
    if args.dthr_nmi is not None:
        model.daa.check_dthr(args.dthr_nmi, "--dthr-nmi")
    if args.output:
        check_writable(args.output, "--output")
    cases = read_cases(args.input)
    dthrs, params = _dthr_params(args, model, cases, args.input)
    for case in cases:
        if case.expected is not None:
            missing = [k for k in _KEYS if k not in case.expected]
            if missing:
                raise InputError(f"{args.input} line {case.line}: expected lacks "
                                 f"{', '.join(missing)}: allowed an object with "
                                 f"{', '.join(_KEYS)}")
    compute(cases[0], params[dthrs[0]])  # load (or compile) the kernels outside the timing
    start = time.perf_counter()
    results = [compute(case, params[d]) for case, d in zip(cases, dthrs, strict=True)]
    seconds = time.perf_counter() - start
    scored = [c for c in cases if c.expected is not None]
    scores = []
    for case, result in zip(cases, results, strict=True):
        if case.expected is None:
            continue
        try:
            scores.append(compare(case.id, result, case.expected))
        except (KeyError, TypeError, IndexError, AttributeError):
            raise InputError(f"{args.input} line {case.line}: expected is malformed: allowed "
                             f"the conformance format (see docs/daa.md)") from None
    if args.output:
        write_lines(args.output, (result_line(c, r) for c, r in zip(cases, results,
                                                                     strict=True)))
    summary = {"input": args.input, "cases": len(cases),
               "dthr_nmi": sorted(set(dthrs)), "seconds": round(seconds, 3),
               "output": args.output}
    if scored:
        summary["conformance"] = summarize(scores)
    if args.json:
        print_json(summary)
        return EXIT_OK
    print(f"{len(cases)} encounters (DTHR {', '.join(f'{d:g}' for d in sorted(set(dthrs)))} "
          f"nmi) computed in {seconds:.2f} s (kernels loaded)" + (f", written to {args.output}"
                                                 if args.output else ""))
    if scored:
        conf = summary["conformance"]
        print(f"conformance against 'expected' ({len(scored)} encounters):")
        labels = {"levels": "alert levels exact", "intervals": "conflict intervals (1e-3 s)",
                  "bands_exact": "bands, every edge within 1e-3 deg",
                  "bands": "bands within tolerance (<= 1 deg)",
                  "resolutions_exact": "resolutions within 1e-3 deg",
                  "resolutions": "resolutions within tolerance (<= 1 deg)",
                  "recovery": "recovery (0.5 s, n_factor exact)", "all_ok": "all of these"}
        for key, label in labels.items():
            c = conf[key]
            misses = c["misses"]
            tail = f"  misses: {', '.join(misses[:5])}{' ...' if len(misses) > 5 else ''}" \
                if misses else ""
            print(f"  {label:42s} {c['ok']:5d}/{len(scored)}  {c['percent']:7.3f} %{tail}")
    return EXIT_OK


_SERIES_LABELS = {"levels": "alert levels exact", "bands": "bands, every edge within 1e-3 deg",
                  "resolutions": "resolutions within 1e-3 deg",
                  "recovery": "recovery (0.5 s, n_factor exact)",
                  "decision": "Fig. 4 decision (not graded)"}


def cmd_series(args: argparse.Namespace) -> int:
    """``daa bands --series``: play each series through one stateful DAA; score it."""
    from aamverify.daa.conformance import (
        compute_series,
        read_series,
        score_series,
        series_line,
    )

    model = load_model_arg(args)
    if args.dthr_nmi is not None:
        model.daa.check_dthr(args.dthr_nmi, "--dthr-nmi")
    if args.output:
        check_writable(args.output, "--output")
    series = read_series(args.series)
    dthrs, params = _dthr_params(args, model, series, args.series)
    compute_series(series[0], params[dthrs[0]])  # load (or compile) the kernels
    start = time.perf_counter()
    results = [compute_series(s, params[d]) for s, d in zip(series, dthrs, strict=True)]
    seconds = time.perf_counter() - start
    try:
        score = score_series(series, results)
    except (KeyError, TypeError, IndexError, AttributeError, ValueError):
        raise InputError(f"{args.series}: an 'expected' is malformed: allowed the stateful "
                         f"conformance format (see docs/daa.md)") from None
    if args.output:
        write_lines(args.output, (series_line(s, r) for s, r in zip(series, results,
                                                                     strict=True)))
    steps = sum(len(s.steps) for s in series)
    summary = {"series_file": args.series, "series": len(series), "steps": steps,
               "dthr_nmi": sorted(set(dthrs)), "seconds": round(seconds, 3),
               "output": args.output}
    if score["steps"]:
        summary["conformance"] = score
    if args.json:
        print_json(summary)
        return EXIT_OK
    print(f"{len(series)} series, {steps} steps (DTHR "
          f"{', '.join(f'{d:g}' for d in sorted(set(dthrs)))} nmi) played in {seconds:.2f} s "
          f"(kernels loaded)" + (f", written to {args.output}" if args.output else ""))
    if score["steps"]:
        print(f"conformance against 'expected' ({score['steps']} steps):")
        for key, label in _SERIES_LABELS.items():
            c = score[key]
            misses = c["misses"]
            tail = f"  misses: {', '.join(misses[:3])}{' ...' if len(misses) > 3 else ''}" \
                if misses else ""
            print(f"  {label:42s} {c['ok']:6d}/{score['steps']}  {c['percent']:7.3f} %{tail}")
        verdict = "conformant" if score["conformant"] else "NOT conformant"
        print(f"  {verdict} (alerts 100 %, bands, resolutions and recovery >= 99.5 % of steps)")
    return EXIT_OK
