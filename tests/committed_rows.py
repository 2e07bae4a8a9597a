"""The committed study's rows, and the check that a setup flies them bit for bit (shared by the
coordination tests of both DAA loops: without a ``[coordination]`` table nothing may change)."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import pyarrow.compute as pc
import pyarrow.dataset as ds

from aamverify.flight import kinds

STUDY = Path(__file__).resolve().parents[1] / "reports" / "study"


def committed(set_name: str, ids: Sequence[int]):
    """The study's rows of ``ids`` (a DataFrame indexed by scenario, in the order of ``ids``)."""
    table = ds.dataset(STUDY / set_name / "chunks", format="parquet").to_table(
        filter=pc.field("scenario").isin(list(ids)))
    return table.to_pandas().set_index("scenario").loc[list(ids)]


def assert_flies_the_committed_rows(setup: kinds.FlightSetup, ids: Sequence[int]) -> None:
    """Every row ``setup`` flies for ``ids`` equals the committed study's, column by column (to
    the repr of each value), and carries no coordination column."""
    want = committed(setup.set_name, ids)
    for sid in ids:
        row = dict(zip(setup.columns, kinds.scenario_row(setup, sid), strict=True))
        assert not any(c.startswith("coord_") for c in row)
        for col, value in row.items():
            if col != "scenario":
                assert repr(value) == repr(type(value)(want.loc[sid, col])), (sid, col)
