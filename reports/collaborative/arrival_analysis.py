"""Why arrival within H resists a symbolic proof: three measurements on kernel plays.

    python reports/collaborative/arrival_analysis.py [--configs N] [--seed S]

Plays the safe protocol on N random collab_u configurations under all 75 timing rows and prints:

1. the change of an aircraft's hex distance to its destination per move (a move away is +1), and
   the longest run of moves without progress per aircraft: no per-aircraft progress lemma of the
   form "closer at least every k moves" holds for small k;
   the same for the *leader* (the highest-priority aircraft not yet arrived) alone: no
   lexicographic ranking by priority, whose first component would be the leader's distance;
2. the change of the summed distance of all aircraft over each global cell time: the obvious
   ranking function (sum of distances) does not decrease every cell time;
3. the distinct states between two events (the induction encodings' state as
   :func:`~aamverify.collaborative.induction.cpsat_harness.kernel_states` rebuilds it from a
   kernel log: times relative to the event, departure time included) against their visits, at
   doubling sample sizes: if they grow linearly, the reachable set is too large to hand to a
   solver as an inductive certificate.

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
from aamverify.collaborative.explicit import semantics as sem  # noqa: E402
from aamverify.collaborative.explicit.engine import play  # noqa: E402
from aamverify.collaborative.explicit.instance import Instance, tables_of  # noqa: E402
from aamverify.collaborative.induction.cpsat_harness import kernel_states  # noqa: E402
from aamverify.collaborative.lattice import bearing_table  # noqa: E402
from aamverify.collaborative.protocol import load_protocol  # noqa: E402


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--configs", type=int, default=2400)
    ap.add_argument("--seed", type=int, default=3)
    args = ap.parse_args()
    p = load_protocol(ROOT / "models" / "collaborative-safe.toml")
    c = configs.build(p, "collab_u")
    tb = tables_of(p)
    bearing = bearing_table(tb)
    q = p.ticks.q
    no_plan = np.full((c.missions.shape[1], 1), -1, dtype=np.int64)
    deltas, runs, windows = Counter(), Counter(), Counter()
    lead_deltas, lead_runs = Counter(), Counter()
    seen: set = set()
    plays = visits = 0
    marks = {args.configs // 8, args.configs // 4, args.configs // 2, args.configs}
    picked = random.Random(args.seed).sample(range(c.count), args.configs)
    for done, s in enumerate(picked, 1):
        origin, dest = c.missions[s, :, 0].copy(), c.missions[s, :, 1].copy()
        head0 = np.array([bearing[o, d] for o, d in zip(origin, dest, strict=True)])
        for w in range(c.attempts.shape[0]):
            inst = Instance(origin, dest, head0, c.ranks[0], c.attempts[w], c.is_intruder,
                               no_plan)
            _, log = play(p, inst)
            plays += 1
            for event in kernel_states(inst, log, q, q):
                seen.add(event.pre)
                visits += 1
            run = [0] * len(origin)
            longest = [0] * len(origin)
            window: Counter = Counter()
            flying = set(range(len(origin)))
            lead_run = lead_longest = 0
            for tick, a, kind, cell, frm in log.tolist():
                if kind != sem.ENTER:
                    continue
                if frm >= 0:
                    dd = int(tb.distance[cell, dest[a]] - tb.distance[frm, dest[a]])
                    deltas[dd] += 1
                    run[a] = 0 if dd < 0 else run[a] + 1
                    longest[a] = max(longest[a], run[a])
                    window[tick // q] += dd
                    if a == min(flying, key=lambda i: c.ranks[0][i]):
                        lead_deltas[dd] += 1
                        lead_run = 0 if dd < 0 else lead_run + 1
                        lead_longest = max(lead_longest, lead_run)
                if cell == dest[a]:
                    flying.discard(a)
                    lead_run = 0
            runs.update(longest)
            lead_runs[lead_longest] += 1
            windows.update(v for k, v in window.items() if k >= 1)
        if done in marks:
            print(f"{done:6,} configurations, {plays:9,} plays: {visits:11,} states visited, "
                  f"{len(seen):11,} distinct", flush=True)
    print("distance change per move:", dict(sorted(deltas.items())))
    print("longest run of moves without progress, per aircraft and play:",
          dict(sorted(runs.items())))
    print("the leader's distance change per move:", dict(sorted(lead_deltas.items())))
    print("the leader's longest run of moves without progress, per play:",
          dict(sorted(lead_runs.items())))
    print("summed distance change per global cell time (after the first):",
          dict(sorted(windows.items())))


if __name__ == "__main__":
    main()
