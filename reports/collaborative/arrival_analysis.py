"""Why arrival within H resists a symbolic proof: three measurements on kernel plays.

    python reports/collaborative/arrival_analysis.py [--configs N] [--seed S]

Plays the safe protocol on N random collab_u configurations under all 75 timing rows and prints:

1. the change of an aircraft's hex distance to its destination per move (a move away is +1), and
   the longest run of moves without progress per aircraft: no per-aircraft progress lemma of the
   form "closer at least every k moves" holds for small k;
2. the change of the summed distance of all aircraft over each global cell time: the obvious
   ranking function (sum of distances) does not decrease every cell time;
3. the distinct states between two events (the induction encodings' state, times relative to the
   event, elapsed time since departure included) against the plays that reach them, at doubling
   sample sizes: if they grow linearly, the reachable set is too large to hand to a solver as an
   inductive certificate.

See "Arrival within H" in docs/protocols/collaborative.md.
"""

from __future__ import annotations

import argparse
import random
import sys
from collections import Counter
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT))

from aamverify.collaborative import configs  # noqa: E402
from aamverify.collaborative import explicit as ex  # noqa: E402
from aamverify.collaborative import semantics as sem  # noqa: E402
from aamverify.collaborative.protocol import load_protocol  # noqa: E402


def _states(log: np.ndarray, origin, dest, dep, q: int):
    """The state before each event of one play (a hashable tuple), and each move's distance
    change, rebuilt from the kernel's log."""
    n = len(origin)
    ph, cur, prev, pend, t = [0] * n, [-1] * n, [-1] * n, [-1] * n, [0] * n
    rows = log.tolist()
    k = 0
    while k < len(rows):
        tau, actor = rows[k][0], rows[k][1]
        key = []
        for i in range(n):
            if ph[i] == 0:
                key.append((0, origin[i], dest[i], dep[i] - tau))
            elif ph[i] == 1:
                key.append((1, cur[i], prev[i] if prev[i] >= 0 else -100 - origin[i], pend[i],
                            dest[i], t[i] - tau, tau - dep[i]))
            else:
                key.append((2,) if tau >= t[i] + q else (3, cur[i], t[i] - tau))
        yield tuple(key), None
        while k < len(rows) and rows[k][0] == tau and (
                rows[k][1] == actor or rows[k][2] in (sem.RESERVE, sem.PREEMPTED)):
            _, a, kind, cell, _ = rows[k]
            if kind == sem.APPEAR:
                ph[a] = 1
            elif kind == sem.ENTER:
                if cur[a] >= 0:
                    yield None, (a, tau, cur[a], cell)
                prev[a], cur[a], t[a], pend[a] = cur[a], cell, tau, -1
            elif kind == sem.ARRIVE:
                ph[a] = 2
            elif kind == sem.RESERVE:
                pend[a] = cell
            elif kind == sem.PREEMPTED:
                pend[a] = -1
            k += 1


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--configs", type=int, default=2400)
    ap.add_argument("--seed", type=int, default=3)
    args = ap.parse_args()
    p = load_protocol(ROOT / "models" / "collaborative-safe.toml")
    c = configs.build(p, "collab_u")
    tb = ex.tables_of(p)
    bearing = ex.bearing_table(tb)
    par = ex.params(p)
    q = p.timing.ticks_per_cell
    no_plan = np.full((c.missions.shape[1], 1), -1, dtype=np.int64)
    log = np.zeros((ex.MAX_EVENTS, 5), dtype=np.int64)
    deltas, runs, windows = Counter(), Counter(), Counter()
    seen: set = set()
    plays = visits = 0
    marks = {args.configs // 8, args.configs // 4, args.configs // 2, args.configs}
    picked = random.Random(args.seed).sample(range(c.count), args.configs)
    for done, s in enumerate(picked, 1):
        origin, dest = c.missions[s, :, 0].copy(), c.missions[s, :, 1].copy()
        head0 = np.array([bearing[o, d] for o, d in zip(origin, dest, strict=True)])
        for w in range(c.attempts.shape[0]):
            _, m = sem.run(tb.candidates, tb.headings, tb.distance, tb.inside, origin, dest,
                           head0, c.ranks[0], c.attempts[w], c.is_intruder, no_plan, par, log)
            plays += 1
            dep = [int(x) for x in c.attempts[w, :, 0]]
            run = [0] * len(origin)
            longest = [0] * len(origin)
            window: Counter = Counter()
            for key, move in _states(log[:m], origin.tolist(), dest.tolist(), dep, q):
                if key is not None:
                    seen.add(key)
                    visits += 1
                    continue
                a, tau, frm, to = move
                dd = int(tb.distance[to, dest[a]] - tb.distance[frm, dest[a]])
                deltas[dd] += 1
                run[a] = 0 if dd < 0 else run[a] + 1
                longest[a] = max(longest[a], run[a])
                window[tau // q] += dd
            runs.update(longest)
            windows.update(v for k, v in window.items() if k >= 1)
        if done in marks:
            print(f"{done:6,} configurations, {plays:9,} plays: {visits:11,} states visited, "
                  f"{len(seen):11,} distinct", flush=True)
    print("distance change per move:", dict(sorted(deltas.items())))
    print("longest run of moves without progress, per aircraft and play:",
          dict(sorted(runs.items())))
    print("summed distance change per global cell time (after the first):",
          dict(sorted(windows.items())))


if __name__ == "__main__":
    main()
