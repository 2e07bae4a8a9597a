"""The plan store: the Strategic plan of every orbit representative of the paper's uniform
families, planned once and shipped with the package.

A Strategic flight flies its orbit representative's plan, mapped through the symmetry
(:func:`aamverify.flight.schedules.strategic_plan`). Planning a representative is a CP-SAT solve
for 60 % of them, 20–30 ms each: 10,310 orbits cost about 110 s on 2 cores, which every
process that flies or proves a whole Strategic set paid again. The store holds the plans
:func:`~aamverify.strategic.prove.candidate_plan` gives (the planner's own answer:
``python tools/plan_store.py build``), so the flights and ``prove separation`` read them
instead.

It is a cache of the planner, not a second planner: ``prove strategic`` checks every stored plan
it meets against the plan it proves (equal, or accepted by the checker and Z3 with the proved
optimum), the slow test plans every representative again and compares, and a family or
representative the store does not hold is planned as before.
"""

from __future__ import annotations

import functools
import json
from pathlib import Path

import numpy as np

from aamverify.scenarios import UniformFamily
from aamverify.strategic.plan import Plan

__all__ = ["STORE_DIR", "family_key", "representatives", "store_path", "stored_plan",
           "stored_plans", "write"]

STORE_DIR = Path(__file__).resolve().parent / "plans"

FamilyKey = tuple[int, int, int]


def family_key(family: UniformFamily) -> FamilyKey:
    """What fixes a uniform family's plans: lattice radius, aircraft, least O–D distance."""
    return (int(family.lattice.radius), int(family.n_aircraft), int(family.min_distance))


def store_path(key: FamilyKey, root: Path = STORE_DIR) -> Path:
    """The store file of a family."""
    radius, n, dmin = key
    return root / f"r{radius}-n{n}-d{dmin}.npz"


@functools.cache
def _load(path: Path) -> dict[int, Plan]:
    if not path.exists():
        return {}
    with np.load(path) as z:
        reps, paths = z["reps"], z["paths"]
    return {int(r): Plan(tuple(tuple(int(c) for c in p if c >= 0) for p in row))
            for r, row in zip(reps.tolist(), paths, strict=True)}


def stored_plans(family: UniformFamily, root: Path = STORE_DIR) -> dict[int, Plan]:
    """Every stored representative's plan of ``family`` (empty when none is stored)."""
    return _load(store_path(family_key(family), root))


def stored_plan(family: UniformFamily, rep: int, root: Path = STORE_DIR) -> Plan | None:
    """The stored plan of orbit representative ``rep``, or None."""
    return stored_plans(family, root).get(int(rep))


def representatives(family: UniformFamily) -> list[int]:
    """Every orbit representative of a family, in increasing order."""
    rep, _ = family.orbit_table(family.lattice.symmetry_table)
    return sorted(set(rep.tolist()))


def write(family: UniformFamily, plans: dict[int, Plan], root: Path = STORE_DIR) -> Path:
    """Write the store file of ``family`` from every representative's plan (as
    :func:`aamverify.strategic.prove.plan_representatives` gives them)."""
    reps = sorted(plans)
    missing = set(representatives(family)) - set(reps)
    if missing:
        raise ValueError(f"{len(missing)} representatives without a plan, e.g. {min(missing)}")
    length = max(len(p) for r in reps for p in plans[r].paths)
    paths = np.full((len(reps), family.n_aircraft, length), -1, dtype=np.int16)
    for k, r in enumerate(reps):
        for i, p in enumerate(plans[r].paths):
            paths[k, i, :len(p)] = p
    path = store_path(family_key(family), root)
    path.parent.mkdir(parents=True, exist_ok=True)
    radius, n, dmin = family_key(family)
    meta = {"radius": radius, "n_aircraft": n, "min_distance": dmin,
            "representatives": len(reps),
            "planner": "aamverify.strategic.prove.candidate_plan"}
    np.savez_compressed(path, reps=np.array(reps, dtype=np.int64), paths=paths,
                        meta=np.array(json.dumps(meta)))
    _load.cache_clear()
    return path
