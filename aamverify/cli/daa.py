"""``aamverify daa bands``: DAIDALUS-format bands for an encounter file, scored when it has
answers."""

from __future__ import annotations

import argparse
import contextlib
import time

from aamverify.cli.common import (
    EPILOG,
    EXIT_OK,
    add_common,
    check_writable,
    load_model_arg,
    positive_int,
    print_json,
    workers_of,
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
    src.add_argument("--daa", metavar="FILE.daa[.gz]",
                     help="a DAIDALUS traffic file, played as one stateful series (the first "
                          "aircraft of each time, or --ownship, is the ownship); level traffic "
                          "only (the bands are horizontal); parameters from --conf/--config")
    p.add_argument("--conf", metavar="FILE.conf",
                   help="--daa: a DAIDALUS configuration file (key = value [unit])")
    p.add_argument("--config", metavar="NAME",
                   help="--daa: a shipped configuration: DO_365A_no_SUM, DO_365B_no_SUM "
                        "(default), paper-0.66nmi, paper-1.00nmi")
    p.add_argument("--ownship", metavar="ID", help="--daa: the ownship's name in the file")
    p.add_argument("--time-backwards", choices=("error", "reset"), default="error",
                   help="--series: a step whose time_s is earlier than the previous one is an "
                        "error (default), or a full reset there as DAIDALUS does (its own "
                        "hand-made series time-backwards-reset needs this)")
    p.add_argument("--dthr-nmi", type=float, default=None, metavar="NMI",
                   help="DTHR variant, one of the model's [daa] dthr_nmi (default: each "
                        "line's config, else the model's first, 0.66)")
    p.add_argument("--output", metavar="OUT.jsonl",
                   help="write one line per encounter (or series) with 'expected' set to the "
                        "computed answer (whole or not at all)")
    add_common(p, set_default=None)
    p.set_defaults(func=cmd_bands)
    _register_alerting(groups)


def _register_alerting(groups: dict) -> None:
    """Add ``daa alerting``."""
    p = groups["daa"].add_parser(
        "alerting", epilog=EPILOG,
        help="DaidalusAlerting's CSV (alert levels, times to volume, separations, HMD/VMD, "
             "TCPA, TCOA, modified tau) for DAIDALUS traffic files (.daa)",
        description="Read DAIDALUS traffic files (.daa: sx sy sz or lat lon alt; trk gs vs or "
                    "vx vy vz; any units) and a DAIDALUS configuration, and write what "
                    "DAIDALUS v2.0.4's DaidalusAlerting writes: one CSV row per time and "
                    "traffic aircraft, stateful (hysteresis, M-of-N, persistence) as DAIDALUS. "
                    "Configuration keys and columns the DAA does not model are ignored where "
                    "DAIDALUS's answer does not depend on them, else one error (SUM, other "
                    "detectors, spreads, DTA logic, traffic of other alerters). See docs/daa.md.")
    p.add_argument("files", nargs="*", metavar="FILE.daa",
                   help="traffic files (plain or gzipped), each played through its own DAA")
    which = p.add_mutually_exclusive_group()
    which.add_argument("--conf", nargs="+", metavar="FILE.conf",
                       help="a DAIDALUS configuration file (key = value [unit]); one for all "
                            "files, or one per file in order")
    which.add_argument("--config", nargs="+", metavar="NAME",
                       help="a shipped configuration: DO_365A_no_SUM, DO_365B_no_SUM (the "
                            "default), paper-0.66nmi, paper-1.00nmi; one, or one per file")
    p.add_argument("--ownship", metavar="ID",
                   help="the ownship's name (default: the first aircraft of each time, as "
                        "DaidalusAlerting; times without it are skipped)")
    p.add_argument("--output", metavar="OUT.csv",
                   help="one file: write its CSV here (default: standard output); several "
                        "files: a folder, one NAME.csv per file")
    p.add_argument("--expected", nargs="+", metavar="ANSWER.csv",
                   help="DaidalusAlerting's CSV for each file (plain or gzipped, same order): "
                        "score the answers column by column (alert levels exact)")
    p.add_argument("--workers", type=positive_int, default=None, metavar="K",
                   help="worker processes for several files (default: every core)")
    p.add_argument("--json", action="store_true", help="print a JSON summary")
    p.set_defaults(func=cmd_alerting)


def _read_csv(path: str) -> list[str]:
    import gzip
    from pathlib import Path

    try:
        raw = Path(path).read_bytes()
        if raw[:2] == b"\x1f\x8b":
            raw = gzip.decompress(raw)
        return raw.decode("utf-8").splitlines()
    except (OSError, EOFError, UnicodeDecodeError) as e:
        raise InputError(f"--expected {path}: cannot be read ({e}): allowed DaidalusAlerting's "
                         f"CSV, plain or gzipped") from None


def _stem(path: str) -> str:
    from pathlib import Path

    name = Path(path).name
    for ext in (".gz", ".daa"):
        if name.endswith(ext):
            name = name[:-len(ext)]
    return name


def cmd_alerting(args: argparse.Namespace) -> int:
    """``daa alerting``: DaidalusAlerting's CSV for each traffic file, scored with
    ``--expected``.

    Python's cycle collector is off meanwhile: the files' rows are lists of strings, which
    made it walk numba's several hundred thousand objects again and again (about a tenth of
    the call); the command makes no cycles worth collecting. And numba loads the kernel
    without its BLAS probe (:func:`_without_blas_probe`)."""
    import gc

    collecting = gc.isenabled()
    gc.disable()
    try:
        with _without_blas_probe():
            return _alerting(args)
    finally:
        if collecting:
            gc.enable()


class _BlasProbe:
    """numba's ``_HAVE_BLAS`` after :func:`_without_blas_probe`: numba's own check, made the
    first time a kernel being compiled asks (``np.convolve``, ``np.correlate``; no kernel of
    aamverify does)."""

    def __init__(self, check) -> None:
        self._check = check
        self._value: bool | None = None

    def __bool__(self) -> bool:
        if self._value is None:
            self._value = bool(self._check())
        return self._value


@contextlib.contextmanager
def _without_blas_probe():
    """numba's first kernel of a process, even loaded from its cache, imports
    ``numba.np.arraymath``, whose import probes for BLAS by importing ``scipy.linalg`` (0.15 to
    0.2 s, a sixth of the 21 files' goal) to choose how a jitted ``np.convolve`` or
    ``np.correlate`` is compiled. The alerting kernel calls no BLAS: while it loads, the
    probe's import fails at once; afterwards the import is allowed again and the probe's
    answer is numba's own check, made only if a kernel compiled later asks for it."""
    import sys

    probe = "scipy.linalg.cython_blas"
    if "numba.np.arraymath" in sys.modules or probe in sys.modules:
        yield
        return
    sys.modules[probe] = None  # type: ignore[assignment]  # import fails: ImportError
    try:
        yield
    finally:
        if probe in sys.modules and sys.modules[probe] is None:
            del sys.modules[probe]
        arraymath = sys.modules.get("numba.np.arraymath")
        if arraymath is not None and getattr(arraymath, "_HAVE_BLAS", None) is False:
            arraymath._HAVE_BLAS = _BlasProbe(arraymath._check_blas)  # type: ignore[attr-defined]


def _alerting(args: argparse.Namespace) -> int:
    import os
    import sys
    from pathlib import Path

    from aamverify.daa.alerting_csv import alerting_files, compare_csv
    from aamverify.daa.conf import DaaConf, load_conf

    chosen = args.conf if args.conf is not None else args.config
    flag = "--conf" if args.conf is not None else "--config"
    if chosen is not None and any(c.endswith((".daa", ".daa.gz")) for c in chosen):
        raise InputError(f"{flag} {' '.join(chosen)}: takes configurations, not traffic "
                         f"files: allowed the files first, then {flag} (one, or one per file)")
    if not args.files:
        raise InputError("daa alerting: no traffic file: allowed one or more FILE.daa")
    if chosen is not None and len(chosen) not in (1, len(args.files)):
        raise InputError(f"{flag}: {len(chosen)} configurations for {len(args.files)} files: "
                         f"allowed one for all, or one per file in order")
    cache: dict[str | None, DaaConf] = {}

    def conf_of(k: int) -> DaaConf:
        key = None if chosen is None else chosen[0] if len(chosen) == 1 else chosen[k]
        if key not in cache:
            cache[key] = (load_conf(key, None) if args.conf is not None
                          else load_conf(None, key))
        return cache[key]

    confs = [conf_of(k) for k in range(len(args.files))]
    for c in confs:
        if c.corrective_level == 0:
            # DaidalusAlerting then drops its modified-tau column; not reproduced here.
            raise InputError(f"{c.name}: no alert level of the first alerter has the "
                             f"corrective region {c.corrective_region}: allowed a "
                             f"configuration with a corrective level")
    several = len(args.files) > 1
    if args.expected is not None and len(args.expected) != len(args.files):
        raise InputError(f"--expected: {len(args.expected)} answers for {len(args.files)} "
                         f"files: allowed one DaidalusAlerting CSV per file, in order")
    outputs: list[str | None]
    if args.output is None:
        if several and args.expected is None:
            raise InputError("--output: several files need a folder for their CSVs: allowed "
                             "--output DIR (or one file to standard output)")
        outputs = [None] * len(args.files)
    elif several:
        out_dir = Path(args.output)
        if out_dir.exists() and not out_dir.is_dir():
            raise InputError(f"--output {args.output}: is a file: allowed a folder for "
                             f"several files' CSVs")
        try:
            out_dir.mkdir(parents=True, exist_ok=True)
        except OSError as e:
            raise InputError(f"--output {args.output}: cannot create the folder "
                             f"({e.strerror}): allowed a writable folder") from None
        if not os.access(out_dir, os.W_OK):
            raise InputError(f"--output {args.output}: cannot write there: allowed a "
                             f"writable folder")
        stems = [_stem(f) for f in args.files]
        if len(set(stems)) != len(stems):
            raise InputError("--output: two files share a name: allowed distinct file names")
        outputs = [str(out_dir / f"{st}.csv") for st in stems]
    else:
        check_writable(args.output, "--output")
        outputs = [args.output]
    start = time.perf_counter()
    results = alerting_files(args.files, confs, args.ownship, workers_of(args))
    for out, lines in zip(outputs, results, strict=True):
        if out is not None:
            write_lines(out, lines)
        elif args.expected is None:
            sys.stdout.write("\n".join(lines) + "\n")
    seconds = time.perf_counter() - start
    names = sorted({c.name for c in confs})
    summary: dict = {"files": len(args.files), "config": ", ".join(names),
                     "rows": sum(len(r) - 2 for r in results), "seconds": round(seconds, 3),
                     "output": args.output}
    if args.expected is not None:
        scores = []
        for path, exp, lines in zip(args.files, args.expected, results, strict=True):
            sc = compare_csv(lines, _read_csv(exp), exp)
            scores.append({"file": path, "rows": sc.rows, "rows_expected": sc.rows_expected,
                           "levels_exact": sc.levels_ok, "all_ok": sc.all_ok,
                           "columns": {c: {"ok": ok, "max_diff": worst}
                                       for c, ok, worst in sc.columns}})
        summary["conformance"] = scores
    if args.json:
        print_json(summary)
        return EXIT_OK
    if args.output is not None or args.expected is not None:
        print(f"{len(args.files)} file(s), {summary['rows']} rows, configuration "
              f"{summary['config']}, "
              f"in {seconds:.2f} s" + (f", written to {args.output}" if args.output else ""))
    if args.expected is not None:
        for sc_ in summary["conformance"]:
            bad = [c for c, v in sc_["columns"].items() if v["ok"] != sc_["rows_expected"]]
            print(f"  {sc_['file']}: rows {sc_['rows']}/{sc_['rows_expected']}, alert levels "
                  f"exact {sc_['levels_exact']}/{sc_['rows_expected']}, "
                  + ("every column within tolerance" if not bad else
                     f"columns off tolerance: {', '.join(bad)}"))
    return EXIT_OK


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

    if args.series is not None or args.daa is not None:
        return cmd_series(args)
    model = _model_and_output(args)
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

    if args.daa is not None:
        from aamverify.daa.conf import load_conf, params_from_conf
        from aamverify.daa.daafile import read_daa, to_series

        if args.dthr_nmi is not None:
            raise InputError("--dthr-nmi: not with --daa: allowed --conf FILE.conf or "
                             "--config NAME (the DTHR is the configuration's)")
        if args.conf is not None and args.config is not None:
            raise InputError("--conf and --config: allowed one of them")
        conf = load_conf(args.conf, args.config)
        p_conf = params_from_conf(conf)
        if args.output:
            check_writable(args.output, "--output")
        series = [to_series(read_daa(args.daa, conf.alerters[0]), args.ownship)]
        dthr = p_conf[0] / 1852.0
        dthrs, params = [dthr], {dthr: p_conf}
        source = args.daa
    else:
        model = _model_and_output(args)
        series = read_series(args.series, args.time_backwards)
        dthrs, params = _dthr_params(args, model, series, args.series)
        source = args.series
    compute_series(series[0], params[dthrs[0]])  # load (or compile) the kernels
    start = time.perf_counter()
    results = [compute_series(s, params[d]) for s, d in zip(series, dthrs, strict=True)]
    seconds = time.perf_counter() - start
    try:
        score = score_series(series, results)
    except (KeyError, TypeError, IndexError, AttributeError, ValueError):
        raise InputError(f"{source}: an 'expected' is malformed: allowed the stateful "
                         f"conformance format (see docs/daa.md)") from None
    if args.output:
        write_lines(args.output, (series_line(s, r) for s, r in zip(series, results,
                                                                     strict=True)))
    steps = sum(len(s.steps) for s in series)
    summary = {"series_file": source, "series": len(series), "steps": steps,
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


def _model_and_output(args: argparse.Namespace):
    """The model file of a conformance-format run (not a ``.daa`` one), its ``--dthr-nmi``
    checked, and ``--output`` checked writable before anything is computed."""
    _only_with_daa(args)
    model = load_model_arg(args)
    if args.dthr_nmi is not None:
        model.daa.check_dthr(args.dthr_nmi, "--dthr-nmi")
    if args.output:
        check_writable(args.output, "--output")
    return model


def _only_with_daa(args: argparse.Namespace) -> None:
    for flag, value in (("--conf", args.conf), ("--config", args.config),
                        ("--ownship", args.ownship)):
        if value is not None:
            raise InputError(f"{flag}: allowed only with --daa FILE.daa (or in daa alerting)")
