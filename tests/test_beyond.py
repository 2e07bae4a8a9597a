"""The beyond-the-paper table (aamverify.study.beyond, ``campaign compare``): coordination
campaigns beside the committed study's sets."""

import json
from pathlib import Path

import pyarrow.parquet as pq
import pytest

from aamverify.cli import main
from aamverify.errors import InputError
from aamverify.study.beyond import beyond_rows

ROOT = Path(__file__).resolve().parents[1]
STUDY = ROOT / "reports" / "study"


@pytest.fixture(scope="module")
def campaign(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("coord")
    assert main(["campaign", "run", "--model", str(ROOT / "models" / "coordination.toml"),
                 "--set", "daa_u1.00nmi", "--limit", "6", "--workers", "1",
                 "--out", str(out)]) == 0
    return out


def test_the_table_puts_the_campaign_beside_the_paper_and_the_cell_methods(
        campaign: Path, tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    rows = beyond_rows(STUDY, [campaign])
    by = {(r["set"], r["method"]): r for r in rows}
    paper = json.loads((STUDY / "daa_u1.00nmi" / "summary.json").read_text())
    assert by[("daa_u1.00nmi", "DAA (paper)")]["timeouts"] == paper["timeout"]["count"]
    mine = by[("daa_u1.00nmi", "DAA + coordination.toml")]
    assert mine["scenarios"] == 6 and mine["mapped"][1] == 6
    assert 0 <= mine["mapped"][0] <= 6
    own = json.loads((campaign / "summary.json").read_text())["coordination"]
    assert own["mapped"] + own["not_mapped"] == 6 == mine["mapped"][1]
    assert own["mapped"] == mine["mapped"][0]
    assert ("strategic_u", "strategic plans flown cell to cell") in by
    assert [r["set"] for r in rows].count("daa_rec1.00nmi") == 1  # no campaign of it here
    # a part of the set: the study's rows of the same six scenarios beside it, re-summarised
    same = by[("daa_u1.00nmi", "DAA (paper), the same scenarios")]
    assert same["scenarios"] == 6 and same["coverage"] == mine["coverage"]
    committed = pq.read_table(STUDY / "daa_u1.00nmi" / "chunks" / "part-000000.parquet",
                              columns=["scenario", "timeout", "hmd_m"]).to_pandas()
    first = committed.set_index("scenario").sort_index().iloc[:6]
    assert same["timeouts"] == int(first["timeout"].sum())
    assert same["hmd_min_m"] == pytest.approx(float(first["hmd_m"].min()))
    out = tmp_path / "beyond.md"
    assert main(["campaign", "compare", str(campaign), "--study", str(STUDY),
                 "--out", str(out)]) == 0
    text = out.read_text()
    assert "| daa_u1.00nmi | DAA + coordination.toml | 6 |" in text
    assert json.loads(out.with_suffix(".json").read_text())[0]["set"] == rows[0]["set"]


def test_a_folder_that_is_no_campaign_is_one_clear_error(tmp_path: Path,
                                                         capsys: pytest.CaptureFixture) -> None:
    with pytest.raises(InputError, match="no scenarios.parquet"):
        beyond_rows(STUDY, [tmp_path])
    assert main(["campaign", "compare", str(tmp_path), "--study", str(STUDY)]) == 2
    assert "allowed a finished campaign folder" in capsys.readouterr().err


def test_the_committed_table_is_made_again_from_the_committed_rows(
        monkeypatch: pytest.MonkeyPatch) -> None:
    """reports/study/beyond_the_paper.json is what ``campaign compare`` gives today from the
    committed coordination campaigns' rows and the committed study (nothing typed in)."""
    monkeypatch.chdir(ROOT)  # the campaigns name their model files relative to the tree
    folders = sorted(p for p in (ROOT / "reports" / "coordination").iterdir()
                     if (p / "scenarios.parquet").is_file())
    assert {json.loads((p / "campaign.json").read_text())["set"] for p in folders} == {
        "daa_u1.00nmi", "daa_u0.66nmi", "daa_rec1.00nmi", "daa_rec0.66nmi"}
    rows = json.loads(json.dumps(beyond_rows(STUDY, folders)))
    assert rows == json.loads((STUDY / "beyond_the_paper.json").read_text())
