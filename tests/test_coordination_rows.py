"""Every committed coordination campaign (``reports/coordination/*``) flies again from its own
model file to the same rows: its timeouts and losses of separation first, then a few drawn
rows, every column to the repr (the rows the beyond-the-paper table is made from are today's
code's, not a past commit's)."""

import json
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
import pytest

from aamverify.flight import kinds
from aamverify.model import load_model

ROOT = Path(__file__).resolve().parents[1]
FOLDERS = sorted(p for p in (ROOT / "reports" / "coordination").iterdir()
                 if (p / "scenarios.parquet").is_file())


@pytest.mark.parametrize("folder", FOLDERS, ids=[p.name for p in FOLDERS])
def test_the_committed_rows_fly_again(folder: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.chdir(ROOT)  # the campaigns name their model files relative to the tree
    meta = json.loads((folder / "campaign.json").read_text())
    setup = kinds.setup_of(load_model(meta["model_file"]), meta["set"])
    assert list(setup.columns) == meta["columns"]
    rows = pq.read_table(folder / "scenarios.parquet").to_pandas().set_index("scenario")
    bad = rows.index[(rows["timeout"] > 0) | (rows["hmd_violation"] > 0)
                     & (meta["dthr_nmi"] == 1.0)]
    drawn = np.random.default_rng(len(rows)).choice(rows.index, 3, replace=False)
    for sid in [*bad[:3], *drawn]:
        row = dict(zip(setup.columns, kinds.scenario_row(setup, int(sid)), strict=True))
        for col, value in row.items():
            if col != "scenario":
                assert repr(value) == repr(type(value)(rows.loc[sid, col])), (sid, col)


def test_variant_i_maps_everywhere_with_more_leader_stalls(monkeypatch: pytest.MonkeyPatch
                                                              ) -> None:
    """(i)'s flights that break C4 in the whole daa_rec1.00nmi set (a leader forced more than
    10 times: 13) fly bit for bit the same under coordination-yield-home-stalls13.toml, where
    ``leader_stalls`` is 13 (PROVED, bound 503 rounds: test_coordination.py), and map there;
    ``leader_stalls`` is only an upper bound of the mapping, so a flight mapped under 10 stays
    mapped under 13 (drawn rows)."""
    monkeypatch.chdir(ROOT)
    folder = ROOT / "reports" / "coordination" / "yield-home-full-daa_rec1.00nmi"
    meta = json.loads((folder / "campaign.json").read_text())
    assert meta["model_file"] == "models/coordination-yield-home.toml"
    setup = kinds.setup_of(load_model("models/coordination-yield-home-stalls13.toml"),
                           meta["set"])
    rows = pq.read_table(folder / "scenarios.parquet").to_pandas().set_index("scenario")
    broken = rows.index[rows["coord_mapped"] == 0]
    assert len(broken) == 4 and rows.loc[broken, "coord_violation"].str.startswith("C4").all()
    drawn = np.random.default_rng(11).choice(rows.index[rows["coord_mapped"] == 1], 3,
                                             replace=False)
    for sid in [*broken, *drawn]:
        row = dict(zip(setup.columns, kinds.scenario_row(setup, int(sid)), strict=True))
        assert row["coord_mapped"] == 1, (sid, row["coord_violation"])
        for col, value in row.items():
            if col not in ("scenario", "coord_mapped", "coord_violation"):
                assert repr(value) == repr(type(value)(rows.loc[sid, col])), (sid, col)
