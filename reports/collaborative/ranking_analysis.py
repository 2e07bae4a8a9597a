"""Does the leader's ranking function decrease on every play? The explicit engine's count.

    python reports/collaborative/ranking_analysis.py --model FILE [--set collab_u]
        [--limit N] [--threads 1]

Plays every (configuration, timing, priority order) of the set with the kernel (``--limit N``:
only the configurations 0, 7, 14, ... below 7N, a sample spread over the set) and prints, as
one JSON line, the kernel's outcomes and :meth:`RankingCounts.summary`: how many plays have a
decision of the leader (the highest-priority aircraft in flight) that does not bring it closer
to its destination, how many such decisions there are, the most in one leader tenure, the
longest flight, and the CPU time. See "Termination by a ranking function" in
``docs/protocols/collaborative.md``.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT))


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--model", required=True)
    ap.add_argument("--set", default="collab_u")
    ap.add_argument("--limit", type=int, default=0)
    ap.add_argument("--threads", type=int, default=1)
    args = ap.parse_args()
    os.environ.setdefault("NUMBA_NUM_THREADS", str(args.threads))
    import numba

    from aamverify.collaborative import configs
    from aamverify.collaborative.explicit import semantics as sem
    from aamverify.collaborative.protocol import load_protocol
    from aamverify.collaborative.ranking import explore_ranking

    numba.set_num_threads(args.threads)
    p = load_protocol(args.model)
    c = configs.build(p, args.set, ids=np.arange(args.limit) * 7 if args.limit else None)
    cpu = time.process_time()
    rc = explore_ranking(p, c)
    out = {"model": args.model, "set": args.set,
           "configurations": int(c.missions.shape[0]), **rc.summary()}
    kinds, counts = np.unique(rc.status, return_counts=True)
    out["outcomes"] = {("ok" if k == sem.OK else sem.EVENT_NAMES[int(k)]): int(v)
                       for k, v in zip(kinds, counts, strict=True)}
    out["cpu_s"] = round(time.process_time() - cpu, 1)
    out["load_average"] = [round(x, 2) for x in os.getloadavg()]
    print(json.dumps(out), flush=True)


if __name__ == "__main__":
    main()
