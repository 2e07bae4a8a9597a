"""The configurations a Collaborative proof covers: missions, timings, priorities, plans.

``collab_u``: the 4-aircraft uniform family (122,415) × the offset family of the protocol file.
``collab_rec``: the recovery family (373,680 under the ``opposite`` rule): three regular aircraft
keep to their optimal strategic plans (``prove strategic --aircraft 3``, each plan checked) from
t = 0, and the intruder (lowest priority, last) tries to enter on the retry schedule.
"""

from __future__ import annotations

import itertools
import os
from dataclasses import dataclass

import numpy as np

from aamverify.collaborative.protocol import Protocol
from aamverify.collaborative.timing import (
    describe_intruder,
    describe_uniform,
    intruder_attempts,
    uniform_offsets,
)
from aamverify.errors import InputError
from aamverify.scenarios import RecoveryFamily, UniformFamily, family_of
from aamverify.strategic.prove import prove_set
from aamverify.verdict import Verdict

__all__ = ["Configs", "Play", "build", "mission_cells", "offsets_table", "priority_table",
           "strategic_plans"]


@dataclass(frozen=True)
class Configs:
    """Kernel arrays for a whole set: configuration s, timing w, priority order r."""
    set_name: str
    family: UniformFamily | RecoveryFamily
    missions: np.ndarray  # (S, n, 2)
    plans: np.ndarray | None  # (S, n, L) or None
    attempts: np.ndarray  # (W, n, A)
    timing_names: tuple[str, ...]
    is_intruder: np.ndarray  # (n,)
    ranks: np.ndarray  # (P, n)
    timing: str
    priorities: str

    @property
    def count(self) -> int:
        return self.missions.shape[0]

    def coverage(self) -> dict:
        return {"set": self.set_name, "configurations": int(self.count),
                "timings": int(self.attempts.shape[0]), "timing_family": self.timing,
                "priority_orders": int(self.ranks.shape[0]), "priorities": self.priorities,
                "plays": int(self.count * self.attempts.shape[0] * self.ranks.shape[0])}


@dataclass(frozen=True)
class Play:
    """One (configuration, timing row, priority row) of a set."""
    config: int
    timing: int
    priority: int


def mission_cells(family, ids: np.ndarray | None = None) -> np.ndarray:
    """(S, n, 2) origin and destination cells of a uniform family's scenarios."""
    table = np.array([(m.origin, m.destination) for m in family.missions], dtype=np.int64)
    return table[family.mission_array(ids)]


def offsets_table(protocol: Protocol, n: int) -> np.ndarray:
    """(W, n) departure ticks of the uniform family's timing rows."""
    return np.array(uniform_offsets(protocol.timing.uniform_offsets, n), dtype=np.int64)


def priority_table(protocol: Protocol, n: int, which: str) -> np.ndarray:
    """Priority ranks: the file's rule, or every permutation of the aircraft (``all``; in
    ``collab_rec`` the intruder is permuted too, so it may outrank regulars)."""
    if which == "file":
        return protocol.priority_ranks(n)[None, :]
    rows = []
    for perm in itertools.permutations(range(n)):
        ranks = np.empty(n, dtype=np.int64)
        ranks[list(perm)] = np.arange(n)
        rows.append(ranks)
    return np.array(rows, dtype=np.int64)


def build(protocol: Protocol, set_name: str, priorities: str = "file",
          ids: np.ndarray | None = None, plans_of=None) -> Configs:
    """The configurations of ``set_name`` (optionally only scenario ``ids``).

    ``plans_of(regular_family, triple_ids)`` returns the regulars' strategic plans of a recovery
    set as (T, 3, L) cell arrays; the default plans and checks them with ``prove strategic``.
    """
    model = protocol.model
    spec = model.set(set_name)
    if spec.method != "collaborative":
        allowed = [n for n, s in model.sets.items() if s.method == "collaborative"]
        raise InputError(f"set {set_name!r} is a {spec.method} set: allowed collaborative sets "
                         f"({', '.join(allowed)})")
    family = family_of(model, set_name)
    n = family.n_aircraft
    if isinstance(family, UniformFamily):
        missions = mission_cells(family, ids)
        offs = offsets_table(protocol, n)
        attempts = offs[:, :, None]
        names = tuple("offsets " + ",".join(map(str, o)) for o in offs)
        ranks = priority_table(protocol, n, priorities)
        return Configs(set_name, family, missions, None, attempts, names,
                       np.zeros(n, dtype=np.int64), ranks,
                       describe_uniform(protocol.timing.uniform_offsets, n), priorities)
    sel = np.arange(family.count) if ids is None else np.asarray(ids, dtype=np.int64)
    per = family.count // family.regular.count
    triples, _ = np.divmod(sel, per) if family.rule == "opposite" else (sel, None)
    if family.rule != "opposite":
        raise InputError("collab_rec supports the 'opposite' recovery rule only")
    scen = [family.unrank(int(s)) for s in sel]
    missions = np.array([[(m.origin, m.destination) for m in sc.missions] for sc in scen],
                        dtype=np.int64)
    uniq, inverse = np.unique(triples, return_inverse=True)
    triple_plans = (plans_of or strategic_plans)(family.regular, uniq)
    length = triple_plans.shape[2]
    plans = np.full((len(sel), n, length), -1, dtype=np.int64)
    plans[:, :n - 1, :] = triple_plans[inverse]
    intr, t = model.intruder, protocol.ticks
    schedules = [intruder_attempts(intr.appear_time_s, intr.retry_wait_s, model.cell_time_s, t.q,
                                   ph, t.horizon_cells)
                 for ph in protocol.timing.intruder_phases]
    width = max(len(s) for s in schedules)
    attempts = np.full((len(schedules), n, width), -1, dtype=np.int64)
    for w, sch in enumerate(schedules):
        attempts[w, :n - 1, 0] = 0
        attempts[w, n - 1, :len(sch)] = sch
    is_intruder = np.zeros(n, dtype=np.int64)
    is_intruder[n - 1] = 1
    ranks = priority_table(protocol, n, priorities)
    return Configs(set_name, family, missions, plans, attempts,
                   tuple(f"intruder {p}" for p in protocol.timing.intruder_phases),
                   is_intruder, ranks,
                   describe_intruder(protocol.timing.intruder_phases, intr.appear_time_s,
                                     intr.retry_wait_s), priorities)


_PLANS: dict = {}


def strategic_plans(regular: UniformFamily, triple_ids: np.ndarray) -> np.ndarray:
    """Optimal strategic plans of the regular triples, each PROVED (checker + Z3); kept for the
    process so that several proofs over one set plan once."""
    key = (regular.lattice.radius, regular.n_aircraft, triple_ids.tobytes())
    if key not in _PLANS:
        _PLANS[key] = _plan_triples(regular, triple_ids)
    return _PLANS[key]


def _plan_triples(regular: UniformFamily, triple_ids: np.ndarray) -> np.ndarray:

    report = prove_set(regular, triple_ids.tolist(), workers=os.cpu_count() or 1)
    if report.verdict != Verdict.PROVED:
        raise InputError(f"strategic plans of the regular aircraft: {report.verdict}")
    by_id = {r.scenario_id: r.paths for r in report.records}
    length = max(len(p) for r in report.records for p in r.paths)
    out = np.full((len(triple_ids), regular.n_aircraft, length), -1, dtype=np.int64)
    for row, tid in enumerate(triple_ids.tolist()):
        for i, path in enumerate(by_id[tid]):
            out[row, i, :len(path)] = path
    return out
