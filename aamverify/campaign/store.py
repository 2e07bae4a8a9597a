"""A campaign's results on disk: crash-safe chunks, resume, the final Parquet (or CSV) table.

Layout of a campaign folder::

    DIR/campaign.json            what the campaign is (set, model and protocol hashes, code
                                 version, coverage, the id list's hash); written first
    DIR/chunks/part-NNNNNN.parquet   committed rows, each written to a ``.partial`` name,
                                 flushed to disk, then renamed: a chunk exists whole or not;
                                 kept after the end (a resume of a finished run rewrites the
                                 same table)
    DIR/scenarios.parquet        the final table, one row per scenario in id order
    DIR/scenarios.csv            (``--format csv`` or ``both``)
    DIR/summary.json

A killed run (even ``kill -9``) leaves its manifest and whole chunks only; ``--resume`` reads the
chunks, simulates the ids no chunk holds and writes the final table from all chunks, so it has
exactly the rows of an uninterrupted run (rows are deterministic; the final file's metadata
holds no time). Resuming into a folder whose manifest differs (another set, model file, protocol
file, coverage or code version) is refused before anything is touched.
"""

from __future__ import annotations

import csv
import io
import json
import math
import os
from collections.abc import Sequence
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.compute as pc
import pyarrow.parquet as pq

from aamverify.errors import InputError

__all__ = [
    "FORMAT",
    "Store",
    "schema",
]

FORMAT = "aamverify-campaign/1"
MANIFEST = "campaign.json"
CHUNKS = "chunks"
PARQUET_NAME = "scenarios.parquet"
#: Manifest fields a resume does not compare (the files are compared by their hashes).
INFORMATIONAL = ("model_file", "protocol_file", "libraries")
#: Committed rows a ``--resume`` flies again and compares, bit for bit, before it goes on.
SPOT_CHECKS = 3

_BOOL = {"hmd_violation", "hmd_violation_sampled", "excursion", "timeout", "arrived",
         "coord_mapped"}
_INT = {"scenario", "pairs_under_2000ft", "pairs_under_500ft", "n_arrived", "origin",
        "destination", "cpa_other", "coord_holds", "coord_forced", "coord_reorders"}
_STR = {"status", "chain", "coord_violation"}


def column_kind(name: str) -> str:
    """``bool``, ``int``, ``str`` or ``float`` (per-aircraft columns ``vI_x`` by ``x``)."""
    base = name.split("_", 1)[1] if name[0] == "v" and name[1:2].isdigit() else name
    if base in _BOOL:
        return "bool"
    if base in _INT:
        return "int"
    if base in _STR:
        return "str"
    return "float"


def schema(columns: Sequence[str]):
    """The typed pyarrow schema of a campaign's columns."""
    types = {"bool": pa.bool_(), "int": pa.int64(), "str": pa.string(), "float": pa.float64()}
    return pa.schema([pa.field(c, types[column_kind(c)], nullable=False) for c in columns])


def table_of(rows: Sequence[tuple], columns: Sequence[str]):
    """A pyarrow table of metrics rows (booleans given as 0/1)."""
    sch = schema(columns)
    arrays = []
    for k, field in enumerate(sch):
        values = [r[k] for r in rows]
        if pa.types.is_boolean(field.type):
            values = [bool(v) for v in values]
        arrays.append(pa.array(values, type=field.type))
    return pa.Table.from_arrays(arrays, schema=sch)


def pa_array(values: Sequence[int]):
    """An int64 Arrow array (for ``is_in`` filters)."""
    return pa.array(list(values), type=pa.int64())


def same_value(a: object, b: object) -> bool:
    """Equality of two stored values, NaN equal to NaN (rows are compared bit for bit)."""
    if isinstance(a, float) and isinstance(b, float):
        return a == b or (math.isnan(a) and math.isnan(b))
    return a == b


class Store:
    """The campaign folder of one run; see the module docstring."""
    def __init__(self, out_dir: str | os.PathLike, manifest: dict, columns: Sequence[str],
                 resume: bool) -> None:
        self.dir = Path(out_dir)
        self.manifest = {"format": FORMAT, **manifest}
        self.columns = tuple(columns)
        self.chunk_dir = self.dir / CHUNKS
        self.created_manifest = False
        self.committed_here = 0
        self.found_manifest: dict = {}
        path = self.dir / MANIFEST
        flag = "--resume" if resume else "--out"
        self.dir.mkdir(parents=True, exist_ok=True)
        if path.exists():
            try:
                found = json.loads(path.read_text(encoding="utf-8"))
            except (OSError, json.JSONDecodeError) as exc:
                raise InputError(f"{flag} {out_dir}: {MANIFEST} is unreadable ({exc}): allowed "
                                 "a folder of this campaign or a new one") from None
            self.found_manifest = found if isinstance(found, dict) else {}
            if not resume:
                raise InputError(f"--out {out_dir}: holds a campaign already ({found.get('set')}"
                                 f"): allowed --resume to finish it, or another folder")
            keys = list(self.manifest) + [k for k in found if k not in self.manifest]
            diff = [k for k in keys if k not in INFORMATIONAL
                    and found.get(k) != self.manifest.get(k)]
            if diff:
                k = diff[0]
                raise InputError(f"--resume {out_dir}: made by another campaign ({k} "
                                 f"{found.get(k)!r}, this run {self.manifest.get(k)!r}): "
                                 "allowed the same set, model, protocol, coverage and code "
                                 "version; nothing was changed")
        else:
            if any(self.dir.glob("scenarios.*")) or self.chunk_dir.exists():
                raise InputError(f"{flag} {out_dir}: holds results without {MANIFEST}: allowed "
                                 "an empty folder or a campaign folder")
            self._write_atomic(path, json.dumps(self.manifest, indent=2) + "\n")
            self.created_manifest = True
        self.chunk_dir.mkdir(exist_ok=True)
        for stale in self.chunk_dir.glob("*.partial"):  # a chunk a kill interrupted
            stale.unlink(missing_ok=True)

    # --- chunks ------------------------------------------------------------------------------

    def _chunk_files(self) -> list[Path]:
        return sorted(self.chunk_dir.glob("part-*.parquet"))

    def done_ids(self) -> set[int]:
        """Scenario ids the committed chunks hold."""
        done: set[int] = set()
        for f in self._chunk_files():
            done.update(pq.read_table(f, columns=["scenario"]).column(0).to_pylist())
        return done

    def rows_of(self, ids: Sequence[int]) -> dict[int, dict]:
        """The committed rows of ``ids`` (those present), as column-to-value mappings."""
        want = {int(i) for i in ids}
        out: dict[int, dict] = {}
        for f in self._chunk_files():
            t = pq.read_table(f)
            t = t.filter(pc.is_in(t.column("scenario"), value_set=pa_array(sorted(want))))
            for row in t.to_pylist():
                out[int(row["scenario"])] = row
        return out

    def committed_cpu_s(self) -> float:
        """CPU seconds recorded by every committed chunk (all runs)."""
        total = 0.0
        for f in self._chunk_files():
            meta = pq.read_schema(f).metadata or {}
            total += float(meta.get(b"cpu_s", b"0"))
        return total

    def commit(self, rows: Sequence[tuple], cpu_s: float) -> None:
        """Write ``rows`` as one new chunk, whole or not at all."""
        if not rows:
            return
        table = table_of(rows, self.columns).replace_schema_metadata({"cpu_s": repr(cpu_s)})
        files = self._chunk_files()
        seq = int(files[-1].stem.split("-")[1]) + 1 if files else 0
        target = self.chunk_dir / f"part-{seq:06d}.parquet"
        tmp = target.with_name(target.name + ".partial")
        try:
            pq.write_table(table, tmp)
            with open(tmp, "rb") as fh:
                os.fsync(fh.fileno())
            os.replace(tmp, target)
        except OSError as exc:
            tmp.unlink(missing_ok=True)
            raise InputError(f"--out {self.dir}: writing results failed ({exc.strerror}); the "
                             "rows committed before are kept, --resume continues") from None
        self.committed_here += 1

    def abandon(self) -> None:
        """After an interruption: keep committed chunks (for ``--resume``); if there are none
        and this run wrote the manifest, remove it so nothing is left behind."""
        for f in self.chunk_dir.glob("*.partial"):
            f.unlink(missing_ok=True)
        if self.created_manifest and not self._chunk_files():
            try:
                self.chunk_dir.rmdir()
            except OSError:
                return
            (self.dir / MANIFEST).unlink(missing_ok=True)

    # --- the final table ---------------------------------------------------------------------

    def final_table(self, ids: Sequence[int]):
        """Every committed row, in the order of ``ids``; exactly one row per id."""
        parts = [pq.read_table(f).replace_schema_metadata(None) for f in self._chunk_files()]
        table = pa.concat_tables(parts) if parts else table_of([], self.columns)
        got = table.column("scenario").to_numpy()
        want = np.asarray(ids, dtype=np.int64)
        if len(got) != len(want) or len(np.unique(got)) != len(got):
            raise InputError(f"--out {self.dir}: the chunks hold {len(got)} rows for "
                             f"{len(want)} scenarios: allowed a folder this command wrote")
        position = {int(s): k for k, s in enumerate(want.tolist())}
        order = np.argsort([position[int(s)] for s in got.tolist()], kind="stable")
        table = table.take(pa.array(order)).combine_chunks()
        meta = {k: (v if isinstance(v, str) else json.dumps(v)) for k, v in
                self.manifest.items()}
        return table.replace_schema_metadata({f"aamverify.{k}": v for k, v in meta.items()})

    def write_final(self, table, summary: dict, fmt: str = "parquet") -> list[Path]:
        """The final table (``parquet``, ``csv`` or ``both``) and ``summary.json``, each whole.
        The chunks stay: they are what a later ``--resume`` reads (it then rewrites the same
        table)."""
        written: list[Path] = []
        try:
            if fmt in ("parquet", "both"):
                target = self.dir / PARQUET_NAME
                tmp = target.with_name(target.name + ".partial")
                pq.write_table(table, tmp)
                os.replace(tmp, target)
                written.append(target)
            if fmt in ("csv", "both"):
                target = self.dir / "scenarios.csv"
                self._write_atomic(target, csv_text(table))
                written.append(target)
            target = self.dir / "summary.json"
            self._write_atomic(target, json.dumps(summary, indent=2) + "\n")
            written.append(target)
        except OSError as exc:
            raise InputError(f"--out {self.dir}: writing the results failed ({exc.strerror}); "
                             "the committed rows are kept, --resume finishes") from None
        return written

    @staticmethod
    def _write_atomic(path: Path, text: str) -> None:
        tmp = path.with_name(path.name + ".partial")
        try:
            tmp.write_text(text, encoding="utf-8")
            os.replace(tmp, path)
        finally:
            tmp.unlink(missing_ok=True)


def csv_text(table) -> str:
    """The CSV of a campaign table: header row, floats to 0.001, booleans as 0/1, ``inf`` and
    ``nan`` spelled so (as ``campaign.write_outputs`` writes)."""
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(table.column_names)
    cols = [c.to_pylist() for c in table.columns]
    for row in zip(*cols, strict=True):
        w.writerow([(f"{round(v, 3) + 0.0:.3f}" if math.isfinite(v) else str(v))
                    if isinstance(v, float) else (int(v) if isinstance(v, bool) else v)
                    for v in row])
    return buf.getvalue()
