"""Fingerprints of the explicit engine's results on every protocol file, to check that a change
of the kernel changes no result.

    python benchmarks/explicit_kernel_hash.py record [--out hashes.json]
    python benchmarks/explicit_kernel_hash.py compare [--out hashes.json]

For each file of ``models/`` (but ``paper.toml``) and ``models/mutants/**``: collab_u ids
``arange(1500) * 37 % 122415`` and collab_rec ids ``arange(1500) * 211 % 373680``; sha256 of
``explore``'s statuses, extra and worst cells, and of every play's event log (``engine.play``).
"""

from __future__ import annotations

import argparse
import hashlib
import json
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import numpy as np  # noqa: E402

from aamverify.collaborative import configs  # noqa: E402
from aamverify.collaborative.configs import Play  # noqa: E402
from aamverify.collaborative.explicit import engine as xe  # noqa: E402
from aamverify.collaborative.explicit.instance import instance_of  # noqa: E402
from aamverify.collaborative.protocol import load_protocol  # noqa: E402

SAMPLES = {"collab_u": np.arange(1500) * 37 % 122415,
           "collab_rec": np.arange(1500) * 211 % 373680}


def files() -> list[Path]:
    top = sorted(p for p in (ROOT / "models").glob("*.toml") if p.name != "paper.toml")
    return top + sorted((ROOT / "models" / "mutants").rglob("*.toml"))


def fingerprint(protocol, cfg) -> dict[str, str]:
    ex = xe.explore(protocol, cfg.missions, cfg.attempts, cfg.is_intruder, cfg.ranks, cfg.plans)
    out = {k: hashlib.sha256(np.ascontiguousarray(getattr(ex, k)).tobytes()).hexdigest()
           for k in ("status", "extra_cells", "worst_cells")}
    h = hashlib.sha256()
    for s in range(cfg.count):
        for w in range(cfg.attempts.shape[0]):
            for r in range(cfg.ranks.shape[0]):
                st, rows = xe.play(protocol, instance_of(protocol, cfg, Play(s, w, r)))
                h.update(np.array([st, len(rows)], dtype=np.int64).tobytes())
                h.update(rows.tobytes())
    out["logs"] = h.hexdigest()
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("mode", choices=("record", "compare"))
    ap.add_argument("--out", default="explicit_kernel_hashes.json")
    ap.add_argument("--sets", default="collab_u,collab_rec")
    args = ap.parse_args()
    got = {}
    for path in files():
        protocol = load_protocol(path)
        for set_name in args.sets.split(","):
            cfg = configs.build(protocol, set_name, ids=SAMPLES[set_name])
            key = f"{path.relative_to(ROOT)}:{set_name}"
            got[key] = fingerprint(protocol, cfg)
            print(key, got[key]["status"][:12], got[key]["logs"][:12], flush=True)
    if args.mode == "record":
        Path(args.out).write_text(json.dumps(got, indent=1) + "\n")
        print(f"recorded {len(got)} fingerprints in {args.out}")
        return
    want = json.loads(Path(args.out).read_text())
    bad = [k for k in want if want[k] != got.get(k)]
    for k in want:
        print(("SAME " if k not in bad else "DIFF ") + k)
    print(f"{len(want) - len(bad)}/{len(want)} identical")
    sys.exit(1 if bad else 0)


if __name__ == "__main__":
    main()
