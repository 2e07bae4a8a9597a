"""Pack the set folders of a running (or stopped) full study into this folder, so that the
study can be resumed in another session from the committed rows.

    python reports/study/pack.py SRC [--into reports/study]

For each ``SRC/<set>/`` with a ``campaign.json``: the manifest is copied, and every committed
chunk (``chunks/part-*.parquet``) is merged into one chunk, ``chunks/part-000000.parquet``
(zstd level 19, its ``cpu_s`` metadata the sum of the chunks'), which is what a campaign folder
holds after a run that committed once. The final tables and summaries are left out: a
``--resume`` rebuilds them from the chunks. Before anything is replaced, the packed rows are
compared with the source's, row by row and bit for bit (sorted by scenario id), and the script
stops on any difference. Chunks being written while it runs (``*.partial``) are not read.
"""

from __future__ import annotations

import argparse
import json
import shutil
import sys
import tempfile
from pathlib import Path

import pyarrow as pa
import pyarrow.compute as pc
import pyarrow.parquet as pq

HERE = Path(__file__).resolve().parent


def _rows(files: list[Path]) -> tuple[pa.Table, float]:
    tables, cpu = [], 0.0
    for f in files:
        t = pq.read_table(f)
        cpu += float((t.schema.metadata or {}).get(b"cpu_s", b"0"))
        tables.append(t.replace_schema_metadata(None))
    table = pa.concat_tables(tables).combine_chunks()
    return table.take(pc.sort_indices(table, [("scenario", "ascending")])), cpu


def _same_bits(a: pa.Table, b: pa.Table) -> bool:
    """Whether two tables hold the same columns and values bit for bit (NaN is equal to a NaN
    of the same bits, which ``Table.equals`` does not grant)."""
    if a.schema.remove_metadata() != b.schema.remove_metadata() or a.num_rows != b.num_rows:
        return False
    for x, y in zip(a.columns, b.columns, strict=True):
        x, y = x.combine_chunks(), y.combine_chunks()
        if not pc.is_null(x).equals(pc.is_null(y)):
            return False
        if pa.types.is_floating(x.type):
            xs = x.fill_null(0).to_numpy(zero_copy_only=False)
            ys = y.fill_null(0).to_numpy(zero_copy_only=False)
            if xs.tobytes() != ys.tobytes():
                return False
        elif not x.equals(y):
            return False
    return True


def pack_set(src: Path, dst: Path) -> tuple[int, float]:
    """Pack one set folder; returns (rows, CPU seconds)."""
    files = sorted((src / "chunks").glob("part-*.parquet"))
    if not files:
        return 0, 0.0
    table, cpu = _rows(files)
    with tempfile.TemporaryDirectory(dir=dst.parent) as tmp:
        stage = Path(tmp) / dst.name
        (stage / "chunks").mkdir(parents=True)
        shutil.copy2(src / "campaign.json", stage / "campaign.json")
        out = stage / "chunks" / "part-000000.parquet"
        pq.write_table(table.replace_schema_metadata({"cpu_s": repr(cpu)}), out,
                       compression="zstd", compression_level=19)
        again, cpu_again = _rows([out])
        if not _same_bits(again, table) or cpu_again != cpu:
            raise SystemExit(f"{src.name}: the packed rows differ from the source's; nothing "
                             "replaced")
        if len(set(table.column("scenario").to_pylist())) != table.num_rows:
            raise SystemExit(f"{src.name}: a scenario is held twice; nothing replaced")
        if dst.exists():
            shutil.rmtree(dst)
        stage.rename(dst)
    return table.num_rows, cpu


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("src", type=Path)
    ap.add_argument("--into", type=Path, default=HERE)
    args = ap.parse_args()
    for folder in sorted(p for p in args.src.iterdir() if (p / "campaign.json").is_file()):
        manifest = json.loads((folder / "campaign.json").read_text(encoding="utf-8"))
        rows, cpu = pack_set(folder, args.into / folder.name)
        print(f"{folder.name}: {rows} of {manifest['scenarios']} rows, {cpu:.0f} CPU s, code "
              f"{manifest['code_version']}", file=sys.stdout)


if __name__ == "__main__":
    main()
