"""Build or check the plan store (``aamverify/strategic/plans/``): the Strategic plan of every
orbit representative of the paper's uniform families (``strategic_u``'s four aircraft and the
recovery sets' regular triples), as the planner gives it.

``python tools/plan_store.py build [--workers N]`` plans every representative and writes the
files; ``check`` plans them again and exits 1 naming each representative whose stored plan
differs (run it after a change to the planner, then ``build``).
"""

from __future__ import annotations

import argparse
import sys
import time

from tqdm import tqdm

from aamverify.flight.kinds import setup_of
from aamverify.model import load_model
from aamverify.scenarios import UniformFamily
from aamverify.strategic import store
from aamverify.strategic.prove import plan_representatives


def families() -> list[UniformFamily]:
    """The uniform families the paper's sets plan: strategic_u's and collab_rec's regulars."""
    m = load_model(None)
    strategic = setup_of(m, "strategic_u").family
    regular = setup_of(m, "collab_rec").family.regular  # type: ignore[attr-defined]
    assert isinstance(strategic, UniformFamily) and isinstance(regular, UniformFamily)
    return [strategic, regular]


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("action", choices=("build", "check"))
    ap.add_argument("--workers", type=int, default=2)
    a = ap.parse_args()
    bad = 0
    for fam in families():
        reps = store.representatives(fam)
        t0 = time.perf_counter()
        with tqdm(total=len(reps), desc=str(store.family_key(fam)), unit="orbit") as bar:
            planned = plan_representatives(fam, reps, a.workers, progress=bar.update)
        if a.action == "build":
            failed = [r for r, c in planned.items() if c.plan is None
                      or c.status not in ("SHORTEST", "OPTIMAL")]
            if failed:
                print(f"representative {failed[0]}: planner {planned[failed[0]].status}")
                return 1
            path = store.write(fam, {r: c.plan for r, c in planned.items()
                                     if c.plan is not None})
            print(f"{path}: {len(reps)} representatives, {time.perf_counter() - t0:.1f} s")
            continue
        held = store.stored_plans(fam)
        diff = [r for r in reps if held.get(r) != planned[r].plan]
        bad += len(diff)
        print(f"{store.family_key(fam)}: {len(reps)} representatives, {len(diff)} differ "
              f"{diff[:10]}, {time.perf_counter() - t0:.1f} s")
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
