"""The figures the paper states in its text (``paper_figures.toml``) and their verdicts against a
study's measured figures: agrees, differs, or not evaluated, each with the reason.

Only statements of the paper's text are judged; its Figs 8–11 are charts whose values the text
does not give. Qualitative words ("high", "acceptable") are read by the rule each claim's
``reading`` states. On a sampled study a count of the paper's full set is judged by an exact
hypergeometric test of the sample's count, and left undecided when the paper's count would put
fewer than :data:`MIN_EXPECTED` events in the sample.
"""

from __future__ import annotations

import math
import tomllib
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Protocol

from aamverify.errors import InputError

__all__ = [
    "AGREES",
    "CHECKS",
    "DIFFERS",
    "FINDINGS",
    "MIN_EXPECTED",
    "NOT_EVALUATED",
    "UNDECIDED",
    "Claim",
    "PaperFigures",
    "SetFigures",
    "Comparison",
    "definition_claims",
    "evaluate",
    "finding_verdict",
    "hypergeometric_p",
    "load_paper_figures",
]

PATH = Path(__file__).with_name("paper_figures.toml")
CHECKS = ("count", "zero", "equal", "rate_at_least", "rate_at_most", "lowest", "highest",
          "less_than", "greater_than", "as_high_as", "all_in")
AGREES, DIFFERS, NOT_EVALUATED, UNDECIDED = ("agrees", "differs", "not evaluated",
                                            "undecided on this sample")
MIN_EXPECTED = 5.0
"""A paper count is tested on a sample only if it puts at least this many events there."""
FINDINGS = {
    "a": "strategic_u is the safest and most equitable method, and the second most efficient "
         "(only daa_u0.66nmi flies less extra distance).",
    "b": "daa_u0.66nmi's high rates of unsafe events rule it out; strategic_u is the most "
         "efficient of the feasible methods.",
    "c": "daa_u1.00nmi might be acceptable on its HMD-violation rate, but needs other means "
         "against excursions and timeouts; its inefficiency is high and its equitability the "
         "worst.",
    "d": "Both DAA-recovery sets have timeout and excursion rates as high as the unperturbed "
         "DAA sets; on HMD violations alone daa_rec1.00nmi might be acceptable.",
    "e": "collab_rec has no timeouts, no airspace excursions and no HMD violations.",
}
"""The paper's findings (a)–(e) of §V.D, in short."""


class SetFigures(Protocol):
    """What a claim reads of one set's measured figures (``aamverify.study.runner.SetResult``)."""

    @property
    def name(self) -> str: ...

    @property
    def ran(self) -> bool: ...

    @property
    def scenarios(self) -> int: ...

    @property
    def total(self) -> int: ...

    def value(self, metric: str) -> float: ...


@dataclass(frozen=True)
class Claim:
    """One checkable statement of the paper (fields as in ``paper_figures.toml``)."""

    id: str
    finding: str
    source: str
    set: str
    text: str
    paper: str
    check: str
    metric: str = ""
    metrics: tuple[str, ...] = ()
    value: float | None = None
    of: int | None = None
    tolerance: float = 0.0
    rate: float | None = None
    except_: tuple[str, ...] = ()
    exclude: tuple[str, ...] = ()
    other: str = ""
    factor: float = 1.0
    within: str = ""
    reading: str = ""
    explanation: str = ""
    explanation_source: str = ""


@dataclass(frozen=True)
class PaperFigures:
    """The whole file: set sizes, thresholds (value, section) and claims."""

    set_counts: Mapping[str, tuple[int, str]]
    thresholds: Mapping[str, tuple[float, str]]
    claims: tuple[Claim, ...]


@dataclass(frozen=True)
class Comparison:
    """A claim judged: ``ours`` is the measured figure as printed, ``note`` why the verdict,
    ``explanation`` the repository's known explanation of a difference ("" if none)."""

    claim: Claim
    verdict: str
    ours: str
    note: str = ""
    explanation: str = field(default="")


def load_paper_figures(path: str | Path = PATH) -> PaperFigures:
    """Read and check ``paper_figures.toml``; InputError naming a bad entry."""
    try:
        data = tomllib.loads(Path(path).read_text(encoding="utf-8"))
    except (OSError, tomllib.TOMLDecodeError) as exc:
        raise InputError(f"{path}: cannot read the paper's figures ({exc})") from None
    counts = {k: (int(v["count"]), str(v["source"])) for k, v in data.get("sets", {}).items()}
    thresholds = {k: (float(v["value"]), str(v["source"]))
                  for k, v in data.get("thresholds", {}).items()}
    claims = []
    for raw in data.get("claims", []):
        entry = dict(raw)
        if entry.get("check") not in CHECKS:
            raise InputError(f"{path}: claim {entry.get('id')!r}: check {entry.get('check')!r}: "
                             f"allowed {', '.join(CHECKS)}")
        entry["except_"] = tuple(entry.pop("except", ()))
        for key in ("metrics", "exclude"):
            entry[key] = tuple(entry.get(key, ()))
        try:
            claims.append(Claim(**entry))
        except TypeError as exc:
            raise InputError(f"{path}: claim {entry.get('id')!r}: {exc}") from None
    ids = [c.id for c in claims]
    if len(set(ids)) != len(ids):
        raise InputError(f"{path}: claim ids repeat: allowed each id once")
    return PaperFigures(counts, thresholds, tuple(claims))


def _log_comb(n: int, k: int) -> float:
    return math.lgamma(n + 1) - math.lgamma(k + 1) - math.lgamma(n - k + 1)


def hypergeometric_p(population: int, successes: int, draws: int, observed: int) -> float:
    """Two-sided exact p-value of drawing ``observed`` events in ``draws`` scenarios without
    replacement from ``population`` holding ``successes`` (the sum of the outcomes no more
    probable than the observed one)."""
    lo, hi = max(0, draws - (population - successes)), min(successes, draws)
    if not lo <= observed <= hi:
        return 0.0
    denom = _log_comb(population, draws)

    def pmf(x: int) -> float:
        return math.exp(_log_comb(successes, x) + _log_comb(population - successes, draws - x)
                        - denom)

    p_obs = pmf(observed)
    return min(1.0, sum(p for p in map(pmf, range(lo, hi + 1)) if p <= p_obs * (1 + 1e-9)))


def _fmt(v: float) -> str:
    if float(v).is_integer():
        return f"{int(v):,}"
    return f"{v:,.1f}" if abs(v) >= 100 else f"{v:.4g}"


def _rate(fig: SetFigures, metric: str) -> float:
    return fig.value(metric) / fig.scenarios if fig.scenarios else math.nan


def _pct(r: float) -> str:
    return f"{100 * r:.3f} %"


def evaluate(claims: Sequence[Claim], figures: Mapping[str, SetFigures],
             paper_sets: Sequence[str]) -> list[Comparison]:
    """Each claim judged against the measured ``figures`` (by set name); comparisons across
    sets (lowest, highest) are among ``paper_sets`` that ran."""
    return [_judge(c, figures, paper_sets) for c in claims]


def _missing(claim: Claim, figures: Mapping[str, SetFigures], names: Sequence[str]) -> str:
    absent = [n for n in names if n not in figures]
    failed = [n for n in names if n in figures and not figures[n].ran]
    parts = ([f"not in this study: {', '.join(absent)}"] if absent else []) + (
        [f"not run: {', '.join(failed)}"] if failed else [])
    return "; ".join(parts)


def _judge(c: Claim, figures: Mapping[str, SetFigures], paper_sets: Sequence[str]) -> Comparison:
    need = [c.set] + ([c.other] if c.other else []) + list(c.except_)
    gone = _missing(c, figures, need)
    if gone:
        return Comparison(c, NOT_EVALUATED, "—", gone)
    fig = figures[c.set]
    ok: bool | None
    note = c.reading
    if c.check == "count":
        assert c.value is not None and c.of is not None
        k, n = int(fig.value(c.metric)), fig.scenarios
        ours = f"{k:,} of {n:,}"
        if c.metric == "scenarios_under_2000ft" or c.metric == "hmd_violation":
            ours += f" (min HMD {fig.value('hmd_min_ft'):,.0f} ft)"
        if n >= c.of:
            ok = k == int(c.value)
        else:
            expected = c.value * n / c.of
            if expected < MIN_EXPECTED:
                return Comparison(c, UNDECIDED, ours,
                               f"the paper's {int(c.value)} of {c.of:,} would put {expected:.2g} "
                               f"in a sample of {n:,}: only the full set decides",
                               _known(c))
            p = hypergeometric_p(c.of, int(c.value), n, k)
            ok = p >= 0.05
            note = f"exact hypergeometric test p = {p:.3g} (p >= 0.05 agrees)"
    elif c.check == "zero":
        counts = {m: int(fig.value(m)) for m in c.metrics}
        ours = ", ".join(f"{m} {v:,}" for m, v in counts.items()) + f" of {fig.scenarios:,}"
        ok = not any(counts.values())
    elif c.check == "equal":
        assert c.value is not None
        v = fig.value(c.metric)
        ours = _fmt(v)
        ok = abs(v - c.value) <= c.tolerance
    elif c.check in ("rate_at_least", "rate_at_most"):
        assert c.rate is not None
        r = _rate(fig, c.metric)
        ours = f"{int(fig.value(c.metric)):,} of {fig.scenarios:,} ({_pct(r)})"
        ok = r >= c.rate if c.check == "rate_at_least" else r <= c.rate
    elif c.check in ("lowest", "highest"):
        pool = [n for n in paper_sets if n in figures and figures[n].ran
                and n not in c.exclude and n != c.set]
        v = fig.value(c.metric)
        sign = 1 if c.check == "lowest" else -1
        beaten = [n for n in pool if sign * figures[n].value(c.metric) < sign * v]
        ours = _fmt(v)
        if not pool:
            return Comparison(c, NOT_EVALUATED, ours, "no other paper set ran")
        ours += " (" + ", ".join(f"{n} {_fmt(figures[n].value(c.metric))}" for n in pool) + ")"
        ok = sorted(beaten) == sorted(c.except_)
        note = (f"among the paper's sets that ran ({', '.join([c.set, *pool])})"
                + (f"; {', '.join(c.exclude)} left out" if c.exclude else ""))
    elif c.check in ("less_than", "greater_than"):
        v, w = fig.value(c.metric), figures[c.other].value(c.metric)
        ours = f"{_fmt(v)} against {c.other} {_fmt(w)}"
        ok = v < w if c.check == "less_than" else v > w
    elif c.check == "as_high_as":
        r, s = _rate(fig, c.metric), _rate(figures[c.other], c.metric)
        ours = f"{_pct(r)} against {c.other} {_pct(s)}"
        ok = r >= c.factor * s
    else:  # all_in
        total, joint = int(fig.value(c.metric)), int(fig.value(f"{c.metric}&{c.within}"))
        ours = f"{joint:,} of {total:,} {c.metric} scenarios are {c.within}s"
        if total == 0:
            return Comparison(c, NOT_EVALUATED, ours, f"no {c.metric} scenario to look at")
        ok = joint == total
    verdict = AGREES if ok else DIFFERS
    return Comparison(c, verdict, ours, note, _known(c) if verdict == DIFFERS else "")


def _known(c: Claim) -> str:
    """The explanation the repository already has (with its source), or ""."""
    return f"{c.explanation} ({c.explanation_source})" if c.explanation else ""


def definition_claims(figures: PaperFigures, threshold_set: str) -> list[Claim]:
    """Claims of the set sizes (``total`` of each paper set) and of the thresholds (read on
    ``threshold_set``'s figures, every set sharing the model's)."""
    out = [Claim(f"count_{name}", "", source, name, f"{name}: configurations in the set",
                 f"{count:,}", "equal", metric="total", value=float(count))
           for name, (count, source) in figures.set_counts.items()]
    for key, (value, source) in figures.thresholds.items():
        out.append(Claim(f"threshold_{key}", "", source, threshold_set,
                         f"threshold {key}", _fmt(value), "equal", metric=key, value=value,
                         tolerance=1e-6 * max(1.0, abs(value))))
    return out


def finding_verdict(verdicts: Sequence[Comparison]) -> str:
    """A finding's verdict from its claims': differs if any differs, agrees if all agree,
    else partly evaluated (naming how many)."""
    kinds = [v.verdict for v in verdicts]
    if DIFFERS in kinds:
        return DIFFERS
    if kinds and all(k == AGREES for k in kinds):
        return AGREES
    done = sum(k == AGREES for k in kinds)
    if done == 0:
        return NOT_EVALUATED
    return f"agrees where evaluated ({done} of {len(kinds)} statements)"
