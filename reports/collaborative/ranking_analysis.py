"""Does the leader's ranking function decrease on every play? The explicit engine's count.

    python reports/collaborative/ranking_analysis.py --model FILE [--set collab_u]
        [--limit N] [--threads 1]
    python reports/collaborative/ranking_analysis.py --model FILE --symbolic [--limit N]
        [--time-limit 1800]

Plays every (configuration, timing, priority order) of the set with the kernel (``--limit N``:
only the configurations 0, 7, 14, ... below 7N, a sample spread over the set) and prints, as
one JSON line, the kernel's outcomes and :meth:`RankingCounts.summary`: how many plays have a
decision of the leader (the highest-priority aircraft in flight) that does not bring it closer
to its destination, how many such decisions there are, the most in one leader tenure, the
longest flight, and the CPU time. See "Termination by a ranking function" in
``docs/protocols/collaborative.md``.

``--symbolic``: the ranking query of each symbolic engine (Z3, CP-SAT) over every W-stuck state
with the set's mission cells (``ranking_step``), then the query pinned to the states before the
leader's own decisions in the kernel's plays of the ``--limit`` sample
(:func:`~aamverify.collaborative.ranking.ranking_crosscheck`), one JSON line each.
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
    ap.add_argument("--symbolic", action="store_true")
    ap.add_argument("--time-limit", type=float, default=1800.0)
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
    if args.symbolic:
        symbolic(p, c, args)
        return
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


def symbolic(p, c, args) -> None:
    from aamverify.collaborative.induction import cpsat_step, z3_step
    from aamverify.collaborative.ranking import ranking_crosscheck

    cells = c.missions
    origins = tuple(sorted(set(cells[:, :, 0].ravel().tolist())))
    dests = tuple(sorted(set(cells[:, :, 1].ravel().tolist())))
    verdicts = {}
    if (cells[:, :, 0] == cells[:, :, 1]).any():
        raise SystemExit("W-rank assumes origin != destination; the set has such a mission")
    for mod in (z3_step, cpsat_step):
        for part in ("blocked", "all"):
            r = mod.ranking_step(p, cells.shape[1], args.time_limit, origins=origins,
                                 dests=dests, part=part)
            print(json.dumps({"model": args.model, "engine": r.engine, "query": part,
                              "verdict": r.verdict.value, "wall_s": round(r.wall_s, 1),
                              "detail": r.detail, "state": r.cti,
                              "load_average": [round(x, 2) for x in os.getloadavg()]}),
                  flush=True)
        verdicts[r.engine] = r.verdict.value
    start = time.perf_counter()
    q = ranking_crosscheck(p, c)
    # A failing decision of a kernel play that the engine's pinned query admits is a reachable
    # counterexample of the ranking (the witness's play is replayable); one the query rules out
    # contradicts the engine or the kernel. Otherwise the unpinned query's verdict stands.
    for e in verdicts:
        if q.missed[e]:
            verdicts[e] = "CONTRADICTION"
        elif q.query_failing[e]:
            verdicts[e] = "COUNTEREXAMPLE"
    print(json.dumps({"model": args.model, "set": args.set, "ranking_verdicts": verdicts,
                      "configurations": int(c.missions.shape[0]), "crosscheck": q.__dict__,
                      "wall_s": round(time.perf_counter() - start, 1),
                      "load_average": [round(x, 2) for x in os.getloadavg()]}), flush=True)


if __name__ == "__main__":
    main()
