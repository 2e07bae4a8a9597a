"""The study's report: the paper's Figs 8–11 as PNG charts and tables, beside every figure the
paper states in its text, findings (a)–(e) with a verdict each, and every difference with its
explanation (or "difference not yet explained").

matplotlib with the non-interactive Agg backend. The README's tables print the study table's
figures (:mod:`aamverify.study.runner`), which come from the sets' Parquet rows.
"""

from __future__ import annotations

import math
import os
from collections.abc import Sequence
from pathlib import Path

import matplotlib
import numpy as np

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402

from aamverify.errors import InputError  # noqa: E402
from aamverify.model import FT_M, NMI_M  # noqa: E402
from aamverify.study.paper_figures import (  # noqa: E402
    AGREES,
    DIFFERS,
    FINDINGS,
    NOT_EVALUATED,
    UNDECIDED,
    Comparison,
    PaperFigures,
    definition_claims,
    evaluate,
    finding_verdict,
    load_paper_figures,
)
from aamverify.study.runner import SetResult, Study  # noqa: E402

__all__ = [
    "CHARTS",
    "HIST_BIN_NMI",
    "hmd_histogram",
    "plot_fig8",
    "plot_fig9",
    "plot_fig10",
    "plot_fig11",
    "readme_text",
    "study_verdicts",
    "write_report",
]

CHARTS = {"fig8": "fig8_hmd.png", "fig9": "fig9_rates.png", "fig10": "fig10_extra.png",
          "fig11": "fig11_hmd_histogram_daa_u1.00nmi.png"}
HIST_BIN_NMI = 0.02
"""Width of the Fig. 11 histogram's bins (nmi)."""
HIST_SET = "daa_u1.00nmi"
METHOD_COLOUR = {"daa": "tab:blue", "strategic": "tab:green", "collaborative": "tab:orange"}
DPI = 120


def _labels(study: Study) -> list[str]:
    return [r.name + ("" if r.ran else "\n(not run)") for r in study.results]


def _bars(ax, study: Study, series: Sequence[tuple[str, Sequence[float], str]],
          annotate: str = "") -> None:
    """Grouped bars, one group per set, one bar per series ``(label, values, colour)``;
    a set not run gets no bars."""
    x = np.arange(len(study.results))
    width = 0.8 / len(series)
    for k, (label, values, colour) in enumerate(series):
        pos = x - 0.4 + width * (k + 0.5)
        vals = np.array(values, dtype=float)
        ax.bar(pos, np.nan_to_num(vals), width, label=label, color=colour, edgecolor="0.2",
               lw=0.5)
        if annotate:
            for p, v in zip(pos, vals, strict=True):
                if math.isfinite(v):
                    ax.annotate(annotate.format(v), (p, v), ha="center", va="bottom",
                                fontsize=6, rotation=90, xytext=(0, 2),
                                textcoords="offset points")
    top = max((v for _, vals, _ in series for v in vals if math.isfinite(v)), default=0.0)
    ax.set_ylim(0, 1.2 * top if top > 0 else 1.0)  # room for the labels
    ax.set_xticks(x, _labels(study), rotation=30, ha="right", fontsize=8)
    ax.grid(axis="y", lw=0.3)


def _vals(study: Study, metric: str, scale: float = 1.0, rate: bool = False) -> list[float]:
    out = []
    for r in study.results:
        if not r.ran:
            out.append(math.nan)
        else:
            v = r.value(metric) * scale
            out.append(v / r.scenarios if rate else v)
    return out


def _title(ax, text: str, study: Study) -> None:
    ax.set_title(text + (f"\n(sample of {study.plan.sample:,} per set, seed {study.plan.seed})"
                         if study.plan.sampled else "\n(full sets)"), fontsize=10)


def _save(fig, path: Path) -> Path:
    fig.tight_layout()
    try:
        fig.savefig(path, dpi=DPI)
    except OSError as exc:
        raise InputError(f"--out {path.parent}: writing {path.name} failed "
                         f"({exc.strerror})") from None
    finally:
        plt.close(fig)
    return path


def plot_fig8(study: Study, path: str | os.PathLike) -> Path:
    """Fig. 8: mean and minimum actual HMD per set (nmi), with the required 0.66 nmi."""
    fig, ax = plt.subplots(figsize=(8, 4.5))
    _bars(ax, study, [("HMD mean", _vals(study, "hmd_mean_nmi"), "tab:blue"),
                      ("HMD minimum", _vals(study, "hmd_min_nmi"), "tab:gray")], "{:.3f}")
    limit = _limit(study)
    ax.axhline(limit, color="tab:red", ls="--", lw=1, label=f"required HMD {limit:g} nmi")
    ax.set_ylabel("actual HMD (nmi)")
    ax.legend(fontsize=8, loc="lower right")
    _title(ax, "Fig. 8: actual horizontal miss distance", study)
    return _save(fig, Path(path))


def _limit(study: Study) -> float:
    ran = [r for r in study.results if r.ran]
    return ran[0].value("hmd_violation_nmi") if ran else 0.66


def plot_fig9(study: Study, path: str | os.PathLike) -> Path:
    """Fig. 9: rates of HMD violation, airspace excursion and timeout per set (%)."""
    fig, ax = plt.subplots(figsize=(8, 4.5))
    _bars(ax, study, [("HMD violation", _vals(study, "hmd_violation", 100, True), "tab:red"),
                      ("excursion", _vals(study, "excursion", 100, True), "tab:purple"),
                      ("timeout", _vals(study, "timeout", 100, True), "tab:brown")], "{:.2f}")
    ax.set_ylabel("scenarios (%)")
    ax.legend(fontsize=8)
    _title(ax, "Fig. 9: rates of unsafe events", study)
    return _save(fig, Path(path))


def plot_fig10(study: Study, path: str | os.PathLike) -> Path:
    """Fig. 10: mean extra distance and the mean of its per-scenario standard deviation (m)."""
    fig, ax = plt.subplots(figsize=(8, 4.5))
    _bars(ax, study, [("extra distance, mean", _vals(study, "extra_distance_mean_m"),
                       "tab:cyan"),
                      ("per-scenario std, mean", _vals(study, "extra_distance_std_mean_m"),
                       "tab:olive")],
          "{:.0f}")
    ax.set_ylabel("extra distance (m)")
    ax.legend(fontsize=8)
    _title(ax, "Fig. 10: extra distance mean and standard deviation", study)
    return _save(fig, Path(path))


def hmd_histogram(hmd_m: np.ndarray, bin_nmi: float = HIST_BIN_NMI):
    """``(edges in nmi, counts)`` of actual HMDs in bins of ``bin_nmi`` from 0."""
    nmi = np.asarray(hmd_m, dtype=float) / NMI_M
    top = (math.floor(nmi.max() / bin_nmi) + 1) * bin_nmi if len(nmi) else bin_nmi
    edges = np.arange(0.0, top + bin_nmi / 2, bin_nmi)
    counts, edges = np.histogram(nmi, bins=edges)
    return edges, counts


def plot_fig11(result: SetResult, path: str | os.PathLike, study: Study) -> Path:
    """Fig. 11: the probability distribution of the actual HMD of ``daa_u1.00nmi``, with the
    0.66 nmi and 2,000 ft lines (log scale, so that single scenarios show)."""
    edges, counts = hmd_histogram(result.hmd_m)
    fig, ax = plt.subplots(figsize=(8, 4.5))
    ax.bar(edges[:-1], counts / max(1, counts.sum()), width=np.diff(edges), align="edge",
           color="tab:blue", edgecolor="0.2", lw=0.3, label=f"{result.scenarios:,} scenarios")
    ax.set_yscale("log")
    ax.axvline(result.value("hmd_violation_nmi"), color="tab:red", ls="--", lw=1,
               label=f"{result.value('hmd_violation_nmi'):g} nmi (HMD violation)")
    astm = result.value("astm_ft") * FT_M / NMI_M
    ax.axvline(astm, color="k", ls=":", lw=1,
               label=f"{result.value('astm_ft'):,.0f} ft = {astm:.3f} nmi (ASTM F3442)")
    ax.set_xlim(0, edges[-1])
    ax.set_xlabel(f"actual HMD (nmi), bins of {HIST_BIN_NMI:g} nmi")
    ax.set_ylabel("probability (log scale)")
    ax.legend(fontsize=8, loc="upper left")
    _title(ax, f"Fig. 11: actual HMD distribution of {result.name}", study)
    return _save(fig, Path(path))


# --- the README --------------------------------------------------------------------------------


def study_verdicts(study: Study, paper: PaperFigures) -> list[Comparison]:
    """Every claim of the paper's text judged against the study (definitions first)."""
    figs = study.by_name()
    paper_sets = [r.name for r in study.results if r.in_paper]
    ran = [r.name for r in study.results if r.ran]
    claims = list(definition_claims(paper, ran[0] if ran else "")) if ran else []
    claims = [c for c in claims if c.set in figs] + list(paper.claims)
    return evaluate(claims, figs, paper_sets)


def _row(cells: Sequence[object]) -> str:
    return "| " + " | ".join(str(c).replace("|", "\\|").replace("\n", " ") for c in cells) + " |"


def _table(head: Sequence[str], rows: Sequence[Sequence[object]]) -> list[str]:
    return [_row(head), _row(["---"] * len(head)), *(_row(r) for r in rows), ""]


def _pct(count: float, n: int) -> str:
    return f"{100 * count / n:.3f} %" if n else "—"


def readme_text(study: Study, command: str, verdicts: Sequence[Comparison],
                charts: dict[str, str]) -> str:
    """The README of a study folder (pure: the figures, the verdicts and the chart names)."""
    plan = study.plan
    ran = [r for r in study.results if r.ran]
    lines = ["# The study: the paper's Figs 8–11 and its stated figures, side by side", ""]
    if plan.sampled:
        lines += [f"**This is a sample, not the full study:** {plan.sample:,} scenarios drawn "
                  f"uniformly from each set (seed {plan.seed}; the same ids as `aamverify "
                  f"campaign run --sample {plan.sample} --seed {plan.seed}`). Counts the "
                  "paper gives for a whole set are judged by an exact hypergeometric test of "
                  "the sample's count, or left *undecided on this sample* when the paper's "
                  "count would put too few events in the sample.", ""]
    else:
        lines += ["Every scenario of every set that ran (full sets).", ""]
    cpu = sum(r.cpu_time_s for r in ran)
    lines += [
        "Made by:", "", "```", command, "```", "",
        f"- code version `{study.code_version}`; model file `{Path(study.model_file).name}` "
        f"(sha256 `{study.model_sha256[:16]}…`)",
        f"- wall time of this command {study.wall_time_s:,.0f} s; CPU time of the sets' "
        f"simulations {cpu:,.0f} s (all runs, resumed rows included); load average at the end "
        f"{study.load_average[0]:g} / {study.load_average[1]:g} / {study.load_average[2]:g} "
        "(1 / 5 / 15 min: the machine was shared, so wall times depend on its load)",
        "- per-scenario rows: `<set>/scenarios.parquet` (one row per scenario; columns in "
        "`docs/sim.md`); `<set>/summary.json`; the table below as JSON: `study.json`",
        "- the paper's stated figures: `aamverify/paper_figures.toml` (with their sections)",
        "",
        "## Coverage and cost", "",
    ]
    rows = []
    for r in study.results:
        status = "ran" if r.ran else f"not run: {r.reason}"
        rate = f"{r.scenarios / r.cpu_time_s:.1f}" if r.ran and r.cpu_time_s > 0 else "—"
        rows.append([r.name, r.method, "yes" if r.in_paper else "no (beyond the paper)", status,
                     r.scenarios if r.ran else 0, r.total, r.coverage or "—",
                     f"{r.wall_time_s:.1f}" if r.ran else "—",
                     f"{r.cpu_time_s:.1f}" if r.ran else "—", rate,
                     r.rows_resumed if r.ran else "—"])
    lines += _table(["set", "method", "in the paper", "status", "scenarios run", "of",
                     "coverage", "wall s (this run)", "CPU s", "scenarios per CPU s",
                     "rows resumed"], rows)
    lines += _fig8(study, charts) + _fig9(study, charts) + _fig10(study, charts)
    lines += _fig11(study, charts)
    lines += _side_by_side(verdicts) + _findings(verdicts) + _differences(verdicts)
    return "\n".join(lines).rstrip() + "\n"


def _ran_rows(study: Study, fn, ncols: int) -> list[list[object]]:
    """One row per set; a set not run says so and leaves its figures empty."""
    return [[r.name, *fn(r)] if r.ran else [r.name, "not run", *([""] * (ncols - 2))]
            for r in study.results]


def _fig8(study: Study, charts: dict[str, str]) -> list[str]:
    def cells(r: SetResult) -> list[object]:
        v = r.value
        return [r.scenarios, f"{v('hmd_mean_m'):.1f}", f"{v('hmd_mean_nmi'):.4f}",
                f"{v('hmd_min_m'):.1f}", f"{v('hmd_min_nmi'):.4f}", int(v("hmd_min_scenario")),
                int(v("scenarios_under_2000ft")), int(v("scenarios_under_500ft"))]

    return ["## Fig. 8: actual HMD, mean and minimum", "",
            f"![Fig. 8]({charts['fig8']})", "",
            "The paper's text gives no value of Fig. 8; its statements are in the side-by-side "
            "table below. HMD is the exact minimum pairwise distance of a scenario "
            "(`docs/sim.md`).", "",
            *_table(["set", "scenarios", "HMD mean (m)", "HMD mean (nmi)", "HMD min (m)",
                     "HMD min (nmi)", "min at scenario", "under 2,000 ft", "under 500 ft"],
                    _ran_rows(study, cells, 9))]


def _fig9(study: Study, charts: dict[str, str]) -> list[str]:
    def cells(r: SetResult) -> list[object]:
        v, n = r.value, r.scenarios
        ch = r.chains
        return [n, int(v("hmd_violation")), _pct(v("hmd_violation"), n), int(v("excursion")),
                _pct(v("excursion"), n), int(v("timeout")), _pct(v("timeout"), n),
                f"{ch.get('linear', 0)} / {ch.get('loop', 0)} / {ch.get('other', 0)}"]

    return ["## Fig. 9: rates of unsafe events", "", f"![Fig. 9]({charts['fig9']})", "",
            "HMD violation: actual HMD below 0.66 nmi; excursion: an aircraft beyond 10,400 m "
            "of the centre; timeout: not all arrived by 1,000 s (paper §V.B). Timeout chains "
            "as in the paper's Appendix A (`aamverify/flight/chains.py`).", "",
            *_table(["set", "scenarios", "HMD violations", "HMD-violation rate", "excursions",
                     "excursion rate", "timeouts", "timeout rate",
                     "timeout chains linear / loop / other"], _ran_rows(study, cells, 9))]


def _fig10(study: Study, charts: dict[str, str]) -> list[str]:
    def cells(r: SetResult) -> list[object]:
        return [r.scenarios, f"{r.value('extra_distance_mean_m'):.1f}",
                f"{r.value('extra_distance_std_mean_m'):.1f}"]

    return ["## Fig. 10: extra distance, mean and standard deviation", "",
            f"![Fig. 10]({charts['fig10']})", "",
            "Extra distance: flown minus the unimpeded straight line, per aircraft; its mean "
            "over a scenario's aircraft, then over the scenarios (efficiency); the sample "
            "standard deviation over a scenario's aircraft, then its mean over the scenarios "
            "(equity; paper §V.C).", "",
            *_table(["set", "scenarios", "extra distance mean (m)",
                     "per-scenario std, mean (m)"], _ran_rows(study, cells, 4))]


def _fig11(study: Study, charts: dict[str, str]) -> list[str]:
    head = [f"## Fig. 11: the actual HMD distribution of {HIST_SET}", ""]
    r = study.by_name().get(HIST_SET)
    if r is None or not r.ran:
        why = "not in this study" if r is None else f"not run: {r.reason}"
        return head + [f"Not drawn: {HIST_SET} {why}.", ""]
    edges, counts = hmd_histogram(r.hmd_m)
    limit, astm = r.value("hmd_violation_nmi"), r.value("astm_ft") * FT_M / NMI_M
    rows = []
    for lo, hi, c in zip(edges[:-1], edges[1:], counts, strict=True):
        if c:
            mark = " (below 0.66 nmi)" if hi <= limit else ""
            mark = " (below 2,000 ft)" if hi <= astm else mark
            rows.append([f"{lo:.2f}–{hi:.2f}{mark}", int(c), f"{c / counts.sum():.5f}"])
    return head + [f"![Fig. 11]({charts['fig11']})", "",
                   f"{r.scenarios:,} scenarios: {int(r.value('hmd_violation'))} below "
                   f"{limit:g} nmi, {int(r.value('scenarios_under_2000ft'))} below 2,000 ft; "
                   f"the smallest {r.value('hmd_min_m'):.1f} m = {r.value('hmd_min_ft'):,.0f} "
                   f"ft (scenario {int(r.value('hmd_min_scenario'))}). The paper: 4 below "
                   "0.66 nmi and one below 2,000 ft (1,725 ft) in all 122,415.", "",
                   *_table(["HMD (nmi)", "scenarios", "probability"], rows)]


def _side_by_side(verdicts: Sequence[Comparison]) -> list[str]:
    rows = [[v.claim.text, v.claim.source, v.claim.set, v.claim.paper, v.ours, v.verdict,
             v.note, _why(v)] for v in verdicts]
    return ["## The paper's stated figures, side by side", "",
            "Every figure the paper's text states about its results (`aamverify/"
            "paper_figures.toml`), beside ours. *agrees* / *differs* by the rule in the last "
            "column (for words such as \"high\", the reading written in the file); "
            "*not evaluated* when a set it needs was not run.", "",
            *_table(["statement", "paper §", "set", "paper", "ours", "verdict", "rule / note",
                     "explanation"], rows)]


def _why(v: Comparison) -> str:
    """A difference's explanation: the known one, else said to be unexplained."""
    if v.verdict == DIFFERS:
        return v.explanation or "difference not yet explained"
    return v.explanation if v.verdict == UNDECIDED else ""


def _findings(verdicts: Sequence[Comparison]) -> list[str]:
    lines = ["## Findings (a)–(e) of the paper's §V.D", ""]
    for key, text in FINDINGS.items():
        mine = [v for v in verdicts if v.claim.finding == key]
        lines.append(f"- **({key})** {text} — **{finding_verdict(mine)}**")
        for v in mine:
            lines.append(f"  - {v.claim.text}: {v.verdict} ({v.ours})")
    return lines + [""]


def _differences(verdicts: Sequence[Comparison]) -> list[str]:
    lines = ["## Differences and their explanations", ""]
    odd = [v for v in verdicts if v.verdict in (DIFFERS, UNDECIDED)]
    if not odd:
        lines += ["No evaluated statement of the paper differs from this study's figures.", ""]
    for v in odd:
        why = (f"Known: {v.explanation}" if v.explanation else
               "Difference not yet explained." if v.verdict == DIFFERS else "")
        note = v.note[0].upper() + v.note[1:] + ". " if v.note else ""
        lines.append(f"- **{v.claim.text}** ({v.claim.source}; {v.verdict}): paper "
                     f"{v.claim.paper}, ours {v.ours}. {note}{why}".rstrip())
    counts = {k: sum(v.verdict == k for v in verdicts)
              for k in (AGREES, DIFFERS, UNDECIDED, NOT_EVALUATED)}
    shown = [f"{n} {k}" for k, n in counts.items() if n or k in (AGREES, DIFFERS)]
    return lines + ["", f"Of {len(verdicts)} statements: " + ", ".join(shown) + ".", ""]


def write_report(study: Study, out_dir: str | os.PathLike, command: str,
                 paper: PaperFigures | None = None) -> list[Path]:
    """The charts and ``README.md`` of a study folder; returns the files written."""
    out = Path(out_dir)
    paper = paper or load_paper_figures()
    written = [plot_fig8(study, out / CHARTS["fig8"]), plot_fig9(study, out / CHARTS["fig9"]),
               plot_fig10(study, out / CHARTS["fig10"])]
    r = study.by_name().get(HIST_SET)
    if r is not None and r.ran:
        written.append(plot_fig11(r, out / CHARTS["fig11"], study))
    text = readme_text(study, command, study_verdicts(study, paper), CHARTS)
    target = out / "README.md"
    tmp = target.with_name(target.name + ".partial")
    try:
        tmp.write_text(text, encoding="utf-8")
        os.replace(tmp, target)
    except OSError as exc:
        raise InputError(f"--out {out}: writing README.md failed ({exc.strerror})") from None
    finally:
        tmp.unlink(missing_ok=True)
    return [*written, target]
