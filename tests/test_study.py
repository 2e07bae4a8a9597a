"""``aamverify study``: a small sampled study writes real charts and a README whose tables equal
the Parquet rows' aggregates (recomputed here with pandas); a set that cannot be set up is
reported "not run"; --resume continues; bad input is one line; the paper's claims are judged
by their stated rules."""

import json
import math
import re
from pathlib import Path
from types import MappingProxyType

import numpy as np
import pandas as pd
import pytest

from aamverify.cli import main
from aamverify.errors import InputError
from aamverify.model import FT_M, NMI_M, load_model
from aamverify.study.paper_figures import (
    AGREES,
    DIFFERS,
    NOT_EVALUATED,
    UNDECIDED,
    Claim,
    evaluate,
    hypergeometric_p,
    load_paper_figures,
)
from aamverify.study.report import CHARTS, HIST_BIN_NMI, write_report
from aamverify.study.runner import plan_study, run_study

SETS = ("daa_u1.00nmi", "strategic_u", "collab_u")
SAMPLE, SEED = 20, 3


@pytest.fixture(scope="module")
def study_dir(tmp_path_factory):
    out = tmp_path_factory.mktemp("s") / "study"
    code = main(["study", "--out", str(out), "--sets", "daa_u1.00nmi,strategic_u", "collab_u",
                 "--sample", str(SAMPLE), "--seed", str(SEED), "--workers", "1"])
    assert code == 0
    return out


def _section(text: str, heading: str) -> list[dict[str, str]]:
    """The first Markdown table after ``## heading…`` as dicts by column."""
    start = text.index("## " + heading)
    rows = []
    for line in text[start:].splitlines()[1:]:
        if line.startswith("## "):
            break
        if line.startswith("|"):
            rows.append([c.strip() for c in line.strip().strip("|").split(" | ")])
        elif rows:
            break
    head, body = rows[0], rows[2:]
    return [dict(zip(head, r, strict=True)) for r in body]


def _num(cell: str) -> float:
    return float(cell.replace(",", "").split()[0])


def test_charts_are_real_images(study_dir):
    from PIL import Image

    for name in CHARTS.values():
        with Image.open(study_dir / name) as im:
            assert im.format == "PNG" and im.width >= 600 and im.height >= 400
            pixels = np.asarray(im.convert("L"), dtype=float)
        assert pixels.std() > 5  # not a blank canvas: bars, axes and text drawn


def test_readme_tables_equal_the_parquet_aggregates(study_dir):
    text = (study_dir / "README.md").read_text()
    assert f"aamverify study --out {study_dir}" in text and f"--sample {SAMPLE}" in text
    assert "This is a sample" in text
    cover = {r["set"]: r for r in _section(text, "Coverage and cost")}
    fig8 = {r["set"]: r for r in _section(text, "Fig. 8")}
    fig9 = {r["set"]: r for r in _section(text, "Fig. 9")}
    fig10 = {r["set"]: r for r in _section(text, "Fig. 10")}
    assert list(cover) == list(SETS)
    for name in SETS:
        df = pd.read_parquet(study_dir / name / "scenarios.parquet")
        n = len(df)
        assert n == SAMPLE and int(cover[name]["scenarios run"]) == n
        assert int(cover[name]["of"]) == 122415 and f"seed {SEED}" in cover[name]["coverage"]
        assert _num(fig8[name]["HMD mean (m)"]) == pytest.approx(df.hmd_m.mean(), abs=0.051)
        assert _num(fig8[name]["HMD min (m)"]) == pytest.approx(df.hmd_m.min(), abs=0.051)
        assert _num(fig8[name]["HMD mean (nmi)"]) == pytest.approx(df.hmd_m.mean() / 1852,
                                                                   abs=6e-5)
        assert int(fig8[name]["min at scenario"]) == df.scenario[df.hmd_m.idxmin()]
        assert int(fig8[name]["under 2,000 ft"]) == (df.hmd_m < 2000 * 0.3048).sum()
        for col, key in (("HMD violations", "hmd_violation"), ("excursions", "excursion"),
                         ("timeouts", "timeout")):
            assert int(fig9[name][col]) == df[key].sum()
        assert _num(fig9[name]["timeout rate"]) == pytest.approx(100 * df.timeout.mean(),
                                                                 abs=6e-4)
        chains = fig9[name]["timeout chains linear / loop / other"].split(" / ")
        assert [int(c) for c in chains] == [(df.chain == k).sum()
                                            for k in ("linear", "loop", "other")]
        assert _num(fig10[name]["extra distance mean (m)"]) == pytest.approx(
            df.extra_mean_m.mean(), abs=0.051)
        assert _num(fig10[name]["per-scenario std, mean (m)"]) == pytest.approx(
            df.extra_std_m.mean(), abs=0.051)


def test_fig11_histogram_table_counts_the_daa_u100_rows(study_dir):
    text = (study_dir / "README.md").read_text()
    rows = _section(text, "Fig. 11")
    df = pd.read_parquet(study_dir / "daa_u1.00nmi" / "scenarios.parquet")
    nmi = df.hmd_m / 1852.0
    got = {}
    for r in rows:
        lo, hi = (float(x) for x in re.match(r"([\d.]+)–([\d.]+)", r["HMD (nmi)"]).groups())
        got[round(lo / HIST_BIN_NMI)] = int(r["scenarios"])
        assert _num(r["probability"]) == pytest.approx(int(r["scenarios"]) / len(df), abs=6e-6)
    want = (np.floor(nmi / HIST_BIN_NMI)).astype(int).value_counts().to_dict()
    assert got == want and sum(got.values()) == SAMPLE


def test_study_json_and_side_by_side(study_dir):
    data = json.loads((study_dir / "study.json").read_text())
    assert [s["name"] for s in data["sets"]] == list(SETS)
    assert data["plan"] == {"sets": list(SETS), "sample": SAMPLE, "seed": SEED}
    assert data["code_version"].startswith("0.1.0+src.") and len(data["model_sha256"]) == 64
    text = (study_dir / "README.md").read_text()
    side = _section(text, "The paper's stated figures")
    by_text = {r["statement"]: r for r in side}
    four = by_text["daa_u1.00nmi: 4 distinct instances with HMD < 0.66 nmi in its 122,415 "
                   "configurations"]
    assert four["verdict"] == UNDECIDED and "only the full set decides" in four["rule / note"]
    assert by_text["strategic_u has no unsafe events"]["verdict"] in (AGREES, DIFFERS)
    assert by_text["collab_rec has no unsafe events"]["verdict"] == NOT_EVALUATED
    assert "not in this study: collab_rec" in by_text["collab_rec has no unsafe events"][
        "rule / note"]
    for key in "abcde":
        assert f"- **({key})**" in text
    for r in side:  # every difference explained, or said to be unexplained: never hidden
        assert (r["verdict"] == DIFFERS) <= bool(r["explanation"])
        if r["verdict"] == DIFFERS:
            assert r["statement"] in text[text.index("## Differences"):]
    tally = re.search(r"Of (\d+) statements: (.*)\.", text)
    counts = {k: sum(r["verdict"] == k for r in side)
              for k in (AGREES, DIFFERS, UNDECIDED, NOT_EVALUATED)}
    assert int(tally.group(1)) == len(side) == sum(counts.values())
    assert tally.group(2) == ", ".join(f"{n} {k}" for k, n in counts.items()
                                       if n or k in (AGREES, DIFFERS))


def test_resume_continues_and_rewrites_the_same_rows(study_dir, capsys):
    before = {s: (study_dir / s / "scenarios.parquet").read_bytes() for s in SETS}
    code = main(["study", "--out", str(study_dir), "--sets", ",".join(SETS), "--sample",
                 str(SAMPLE), "--seed", str(SEED), "--workers", "1", "--resume", "--json"])
    out = json.loads(capsys.readouterr().out)
    assert code == 0
    assert [s["rows_resumed"] for s in out["sets"]] == [SAMPLE] * len(SETS)
    assert {s: (study_dir / s / "scenarios.parquet").read_bytes() for s in SETS} == before
    made_by = (study_dir / "README.md").read_text().split("Made by:")[1].split("\n- ")[0]
    assert "aamverify study --out" in made_by and "--resume" not in made_by


def test_resume_of_an_interrupted_study_finishes_with_the_same_rows(tmp_path, capsys):
    """A study stopped inside a set (its final table not written, only some chunks committed,
    as a kill leaves it) finishes under --resume with the rows of an uninterrupted run."""
    argv = ["study", "--out", str(tmp_path), "--sets", "collab_u", "--sample", "40", "--seed",
            "1", "--workers", "1"]
    assert main(argv) == 0
    whole = (tmp_path / "collab_u" / "scenarios.parquet").read_bytes()
    chunks = sorted((tmp_path / "collab_u" / "chunks").glob("part-*.parquet"))
    import pyarrow as pa
    import pyarrow.parquet as pq

    table = pa.concat_tables([pq.read_table(c) for c in chunks])
    for c in chunks:
        c.unlink()
    pq.write_table(table.slice(0, 15), chunks[0])  # 15 of the 40 rows committed
    for name in ("scenarios.parquet", "summary.json", "README.md", "study.json"):
        (tmp_path / name if name in ("README.md", "study.json") else
         tmp_path / "collab_u" / name).unlink()
    capsys.readouterr()
    assert main([*argv, "--resume", "--json"]) == 0
    (result,) = json.loads(capsys.readouterr().out)["sets"]
    assert result["rows_resumed"] == 15 and result["scenarios"] == 40
    assert (tmp_path / "collab_u" / "scenarios.parquet").read_bytes() == whole
    assert (tmp_path / "README.md").exists()


def test_rerun_without_resume_is_refused_before_anything_runs(study_dir, capsys):
    code = main(["study", "--out", str(study_dir), "--sets", "collab_u", "--sample",
                 str(SAMPLE), "--seed", str(SEED)])
    err = capsys.readouterr().err
    assert code == 2 and "holds a campaign already" in err and "--resume" in err
    assert len(err.strip().splitlines()) == 1


def test_resume_with_another_sample_is_refused(study_dir, capsys):
    code = main(["study", "--out", str(study_dir), "--sets", "collab_u", "--sample", "21",
                 "--seed", str(SEED), "--resume"])
    err = capsys.readouterr().err
    assert code == 2 and "made by another campaign" in err
    assert len(err.strip().splitlines()) == 1


def test_a_set_that_cannot_be_set_up_is_reported_not_run(tmp_path):
    from aamverify.flight.kinds import setup_of

    model = load_model(None)

    def make_setup(m, name):
        if name == "strategic_u":
            raise InputError(f"set {name!r}: not yet: a test stand-in")
        return setup_of(m, name)

    plan = plan_study(model, ["strategic_u", "collab_u"], 6, 0)
    study = run_study(model, plan, tmp_path, make_setup=make_setup)
    write_report(study, tmp_path, "aamverify study (test)")
    first, second = study.results
    assert not first.ran and "a test stand-in" in first.reason and second.ran
    assert not (tmp_path / "strategic_u").exists()
    text = (tmp_path / "README.md").read_text()
    cover = {r["set"]: r for r in _section(text, "Coverage and cost")}
    assert cover["strategic_u"]["status"].startswith("not run: set 'strategic_u': not yet")
    assert cover["collab_u"]["status"] == "ran"
    assert {r["set"]: r["scenarios"] for r in _section(text, "Fig. 8")}["strategic_u"] == \
        "not run"
    side = {r["statement"]: r for r in _section(text, "The paper's stated figures")}
    assert side["strategic_u has no unsafe events"]["verdict"] == NOT_EVALUATED
    assert "not run: strategic_u" in side["strategic_u has no unsafe events"]["rule / note"]
    assert "Not drawn: daa_u1.00nmi not in this study" in text


@pytest.mark.parametrize("argv, fragment", [
    (["--sets", "daa_u9nmi"], "unknown set 'daa_u9nmi': allowed daa_u0.66nmi"),
    (["--sets", "collab_u,collab_u"], "collab_u is listed twice"),
    (["--sets", "collab_u", "--sample", "5"], "--sample and --seed go together"),
    (["--sets", "collab_u", "--seed", "5"], "--sample and --seed go together"),
    (["--sets", "collab_u", "--sample", "122416", "--seed", "0"],
     "--sample 122416 is out of range: allowed 1..122415"),
    (["--sets", "collab_u", "--sample", "0", "--seed", "0"], "out of range: allowed >= 1"),
    (["--sets", "collab_u", "--workers", "0"], "--workers"),
])
def test_bad_input_one_line(tmp_path, capsys, argv, fragment):
    out = tmp_path / "out"
    code = main(["study", "--out", str(out), *argv])
    err = capsys.readouterr().err
    assert code == 2 and fragment in err and len(err.strip().splitlines()) == 1
    assert not out.exists()


def test_unwritable_out_dir_one_line(tmp_path, capsys):
    blocker = tmp_path / "a-file"
    blocker.write_text("")
    for out, fragment in ((blocker, "is a file"), (blocker / "study", "cannot write there")):
        code = main(["study", "--out", str(out), "--sets", "collab_u", "--sample", "2",
                     "--seed", "0"])
        err = capsys.readouterr().err
        assert code == 2 and fragment in err and len(err.strip().splitlines()) == 1


# --- the paper's claims -----------------------------------------------------------------------


class Fig:
    """A stand-in for a set's measured figures."""

    def __init__(self, name, scenarios=1000, total=122415, ran=True, **values):
        self.name, self.scenarios, self.total, self.ran = name, scenarios, total, ran
        self.values = MappingProxyType(values)

    def value(self, metric):
        return float(self.total if metric == "total" else self.values[metric])


def _claim(**kw):
    base = dict(id="x", finding="", source="§", set="s", text="t", paper="p")
    return Claim(**(base | kw))


def test_hypergeometric_p_against_scipy():
    stats = pytest.importorskip("scipy.stats")
    for N, K, n, k in [(122415, 4, 2000, 0), (122415, 4, 2000, 1), (500, 60, 80, 3),
                       (500, 60, 80, 10), (1000, 300, 100, 30)]:
        pmf = stats.hypergeom(N, K, n).pmf(np.arange(0, min(K, n) + 1))
        want = pmf[pmf <= pmf[k] * (1 + 1e-7)].sum()
        assert hypergeometric_p(N, K, n, k) == pytest.approx(min(1.0, want), rel=1e-6)
    assert hypergeometric_p(100, 4, 10, 5) == 0.0  # more events than the set holds


def test_count_claims_full_set_sample_and_undecided():
    c = _claim(check="count", metric="hmd_violation", value=4, of=122415,
               explanation="known reason", explanation_source="reports/x")
    full = {"s": Fig("s", 122415, hmd_violation=0, hmd_min_ft=5000)}
    (v,) = evaluate([c], full, ["s"])
    assert v.verdict == DIFFERS and v.explanation == "known reason (reports/x)"
    (v,) = evaluate([c], {"s": Fig("s", 122415, hmd_violation=4, hmd_min_ft=1725)}, ["s"])
    assert v.verdict == AGREES and v.explanation == ""
    (v,) = evaluate([c], {"s": Fig("s", 2000, hmd_violation=0, hmd_min_ft=5000)}, ["s"])
    assert v.verdict == UNDECIDED and "0.065 in a sample of 2,000" in v.note
    big = _claim(check="count", metric="hmd_violation", value=20000, of=122415)
    (v,) = evaluate([big], {"s": Fig("s", 2000, hmd_violation=0, hmd_min_ft=5000)}, ["s"])
    assert v.verdict == DIFFERS and v.explanation == ""
    (v,) = evaluate([big], {"s": Fig("s", 2000, hmd_violation=330, hmd_min_ft=5000)}, ["s"])
    assert v.verdict == AGREES


def test_ranking_zero_and_rate_claims():
    figs = {"a": Fig("a", extra=1.0, ev=0), "b": Fig("b", extra=2.0, ev=3),
            "c": Fig("c", extra=3.0, ev=0), "d": Fig("d", ran=False)}
    second = _claim(set="b", check="lowest", metric="extra", except_=("a",))
    lowest = _claim(set="b", check="lowest", metric="extra")
    excluded = _claim(set="b", check="lowest", metric="extra", exclude=("a",))
    top = _claim(set="c", check="highest", metric="extra")
    zero = _claim(set="b", check="zero", metrics=("ev",))
    high = _claim(set="b", check="rate_at_least", metric="ev", rate=0.01)
    low = _claim(set="b", check="rate_at_most", metric="ev", rate=0.01)
    gone = _claim(set="d", check="zero", metrics=("ev",))
    got = [v.verdict for v in evaluate([second, lowest, excluded, top, zero, high, low, gone],
                                       figs, ["a", "b", "c", "d"])]
    assert got == [AGREES, DIFFERS, AGREES, AGREES, DIFFERS, DIFFERS, AGREES, NOT_EVALUATED]


def test_the_shipped_paper_figures_file():
    pf = load_paper_figures()
    assert pf.set_counts["daa_u1.00nmi"] == (122415, "§IV.A")
    assert pf.set_counts["collab_rec"][0] == 373680 and "collab_u" not in pf.set_counts
    assert {c.finding for c in pf.claims} >= set("abcde")
    model = load_model(None)
    for c in pf.claims:
        assert c.set in model.sets and c.source.startswith("§")
        assert c.explanation == "" or c.explanation_source
    assert math.isclose(pf.thresholds["astm_ft"][0] * FT_M / NMI_M, 0.329, abs_tol=1e-3)


def test_bad_paper_figures_file_one_error(tmp_path):
    bad = tmp_path / "f.toml"
    bad.write_text('[[claims]]\nid = "x"\ncheck = "bigger"\n')
    with pytest.raises(InputError, match="check 'bigger': allowed count"):
        load_paper_figures(bad)
    Path(bad).write_text('[[claims]]\nid = "x"\ncheck = "zero"\nsurprise = 1\n')
    with pytest.raises(InputError, match="claim 'x'"):
        load_paper_figures(bad)
