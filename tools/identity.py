"""Show that a change of code layout changed no result: ``record DIR`` before, ``compare DIR``
after (run from the repository root; both drive the installed CLI, so they work across any
module layout).

What is checked:

- ``rows``: a sample of 1,000 scenarios of each of the seven study sets flown again by
  ``campaign run --ids`` and compared column by column with the committed study rows
  (``reports/study/<set>/chunks/``, flown by the frozen commit the study names) — a reference
  no layout change can touch;
- ``exports``: every export format of a campaign scenario of each kind of set and of a fuzz
  counterexample, and the fuzz run's own files (counterexamples, summary, merged Hypothesis
  database), compared file by file with those ``record`` wrote (JSON without what names the
  source tree or the clock: ``code_version``, ``wall_s``, the statement's seconds).

``compare`` exits 1 naming every difference.
"""

from __future__ import annotations

import hashlib
import json
import math
import random
import re
import subprocess
import sys
from pathlib import Path

import pyarrow.parquet as pq

SETS = ("strategic_u", "collab_u", "collab_rec", "daa_u0.66nmi", "daa_u1.00nmi",
        "daa_rec0.66nmi", "daa_rec1.00nmi")
SAMPLE = 1000
EXPORTS = {  # set -> scenario: one campaign scenario per kind of flight
    "daa_u1.00nmi": 5721, "daa_rec1.00nmi": 205640, "strategic_u": 1, "collab_u": 1,
    "collab_rec": 7,
}
FORMATS = ("json", "csv", "kml", "daa", "geojson", "scn", "png", "gif")
CELL_SETS = ("strategic_u", "collab_u", "collab_rec")
FUZZ = ["fuzz", "--set", "daa_u0.66nmi", "--property", "hmd", "--examples", "60",
        "--round-size", "60", "--seed", "3", "--scenarios", "5721"]


def _cli(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "aamverify", *args], capture_output=True,
                          text=True)


def _sha(path: Path) -> str:
    data = path.read_bytes()
    if path.suffix == ".json":
        try:
            doc = json.loads(data)
        except ValueError:
            doc = None
        if isinstance(doc, dict):
            doc.pop("code_version", None)
            doc.pop("wall_s", None)
            doc.pop("files", None)  # absolute paths of this run's folder
            if isinstance(doc.get("model"), dict):  # where the checkout is
                doc["model"].pop("file", None)
            if isinstance(doc.get("statement"), str):
                doc["statement"] = re.sub(r", [0-9.]+ s,", ",", doc["statement"])
            data = json.dumps(doc, sort_keys=True).encode()
    return hashlib.sha256(data).hexdigest()


def _same(a: object, b: object) -> bool:
    if isinstance(a, float) and isinstance(b, float):
        return (math.isnan(a) and math.isnan(b)) or a == b
    return a == b


def rows(work: Path) -> list[str]:
    """Differences between fresh campaign rows and the committed study's, per set."""
    problems = []
    for name in SETS:
        committed = pq.read_table(sorted(Path("reports/study", name, "chunks").glob("*.parquet")))
        ids = sorted(random.Random(0).sample(range(committed.num_rows), SAMPLE))
        by_id = dict(zip(committed.column("scenario").to_pylist(), range(committed.num_rows),
                         strict=True))
        ids_file = work / f"{name}.ids"
        ids_file.write_text("".join(f"{i}\n" for i in ids))
        out = work / "rows" / name
        done = _cli("campaign", "run", "--set", name, "--ids", str(ids_file), "--workers", "2",
                    "--out", str(out))
        if done.returncode:
            problems.append(f"{name}: campaign run failed: {done.stderr.strip()[-300:]}")
            continue
        fresh = pq.read_table(out / "scenarios.parquet").to_pylist()
        ref = committed.take([by_id[i] for i in ids]).to_pylist()
        bad = [(r["scenario"], c) for f, r in zip(fresh, ref, strict=True) for c in r
               if not _same(f.get(c), r[c])]
        print(f"rows {name}: {len(fresh)} flown, {len(bad)} differing values", flush=True)
        if bad:
            problems.append(f"{name}: {len(bad)} values differ, first scenario {bad[0][0]} "
                            f"column {bad[0][1]}")
    return problems


def exports(work: Path) -> dict[str, str]:
    """sha256 of every export of the sample scenarios and of a fuzz counterexample."""
    out: dict[str, str] = {}
    ex = work / "exports"
    ex.mkdir(parents=True, exist_ok=True)
    for name, sid in EXPORTS.items():
        for fmt in FORMATS:
            if fmt == "daa" and name in CELL_SETS:
                continue
            path = ex / f"{name}-{sid}.{fmt}"
            done = _cli("export", "--set", name, "--scenario", str(sid), "--format", fmt,
                        "--out", str(path))
            out[path.name] = _sha(path) if done.returncode == 0 else f"exit {done.returncode}"
    fz = work / "fuzz"
    done = _cli(*FUZZ, "--out", str(fz))
    out["fuzz exit"] = str(done.returncode)
    out.update(_fuzz_digests(fz))
    cases = sorted(fz.glob("*.json"))
    if cases:
        for fmt in FORMATS:
            path = ex / f"fuzz-case.{fmt}"
            done = _cli("export", "--case", str(cases[0]), "--format", fmt, "--out", str(path))
            out[path.name] = _sha(path) if done.returncode == 0 else f"exit {done.returncode}"
    return out


def _fuzz_digests(fz: Path) -> dict[str, str]:
    """The fuzz run's files; its Hypothesis database as the examples it holds (a key's folder
    name is a digest of the search's test function, which names its own source)."""
    out = {}
    values = []
    keys = {d.name for d in fz.glob("database/*/*") if d.is_dir()}
    for f in sorted(fz.rglob("*")):
        if not f.is_file():
            continue
        rel = f.relative_to(fz)
        if rel.parts[0] != "database":
            out[f"fuzz/{rel}"] = _sha(f)
        elif f.name not in keys:  # an example, not the name of another key
            values.append(f"{f.name}:{_sha(f)}")
    out["fuzz/database (examples)"] = hashlib.sha256("\n".join(sorted(values)).encode()
                                                      ).hexdigest()
    return out


def _digests_of(folder: Path) -> dict[str, str]:
    """The digests of the files a ``record`` run left (so a new normalisation applies to both)."""
    out = {}
    for f in sorted((folder / "exports").glob("*")):
        out[f.name] = _sha(f)
    out.update(_fuzz_digests(folder / "fuzz"))
    recorded = json.loads((folder.parent / "exports.json").read_text())
    out["fuzz exit"] = recorded["fuzz exit"]
    return out


def main() -> int:
    if len(sys.argv) != 3 or sys.argv[1] not in ("record", "compare"):
        print("usage: python tools/identity.py record|compare DIR", file=sys.stderr)
        return 2
    mode, work = sys.argv[1], Path(sys.argv[2])
    work.mkdir(parents=True, exist_ok=True)
    digests = exports(work / mode)
    if mode == "record":
        (work / "exports.json").write_text(json.dumps(digests, indent=1, sort_keys=True))
        print(f"recorded {len(digests)} export digests in {work / 'exports.json'}")
        problems = rows(work / mode)
    else:
        before = _digests_of(work / "record")
        problems = [f"export {k}: {before.get(k)} before, {digests.get(k)} now"
                    for k in sorted(set(before) | set(digests)) if before.get(k) != digests.get(k)]
        print(f"exports: {len(digests)} compared, {len(problems)} differ")
        problems += rows(work / mode)
    for p in problems:
        print("DIFFERS:", p)
    print("identical" if not problems else f"{len(problems)} differences")
    return 1 if problems else 0


if __name__ == "__main__":
    sys.exit(main())
