"""The configurations a Collaborative proof covers: missions, timings, priorities, plans.

``collab_u``: the 4-aircraft uniform family (122,415) × the offset family of the protocol file.
``collab_rec``: the recovery family (373,680 under the ``opposite`` rule): three regular aircraft
keep to their optimal strategic plans (``prove strategic --aircraft 3``, each plan checked) from
t = 0, and the intruder (lowest priority, last) tries to enter on the retry schedule.
"""

from __future__ import annotations

import itertools
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from aamverify.collaborative.explicit import Instance, mission_cells, offsets_table
from aamverify.collaborative.protocol import Protocol
from aamverify.collaborative.timing import (
    describe_intruder,
    describe_uniform,
    intruder_attempts,
)
from aamverify.errors import InputError
from aamverify.scenarios import RecoveryFamily, Scenario, UniformFamily, family_of
from aamverify.verdict import Verdict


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
    intr, q = model.intruder, protocol.timing.ticks_per_cell
    schedules = [intruder_attempts(intr.appear_time_s, intr.retry_wait_s, model.cell_time_s, q,
                                   ph, protocol.rules.horizon_cells)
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
    import os

    from aamverify.strategic.prove import prove_set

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


def one_configuration(protocol: Protocol, set_name: str, scenario_id: int,
                      offsets_s: Sequence[float] | None = None,
                      order: Sequence[int] | None = None,
                      phase: str = "interleaved") -> tuple[Scenario, Instance]:
    """The scenario and kernel instance of one configuration of a Collaborative set.

    ``offsets_s``: each regular aircraft's departure offset in seconds, in ``[0, T)`` (default:
    all 0); only their weak order matters (``timing.py``), so that is what is played.
    ``order``: the priority order, highest first, a permutation of the aircraft ids (default:
    the protocol file's). In ``collab_rec`` the regulars fly their proved strategic plans.
    """
    from aamverify.collaborative.explicit import instance
    from aamverify.collaborative.timing import weak_orders
    from aamverify.strategic.prove import plan_scenario

    model = protocol.model
    spec = model.set(set_name)
    if spec.method != "collaborative":
        allowed = [n for n, s in model.sets.items() if s.method == "collaborative"]
        raise InputError(f"set {set_name}: a {spec.method} set: allowed {', '.join(allowed)}")
    family = family_of(model, set_name)
    scenario = family.unrank(family.check_id(scenario_id))
    n = scenario.n_aircraft
    regular = n - (1 if scenario.intruder else 0)
    offsets = None
    if offsets_s is not None:
        cell = model.cell_time_s
        if len(offsets_s) != regular or not all(0 <= s < cell for s in offsets_s):
            shown = ",".join(f"{s:g}" for s in offsets_s)
            raise InputError(f"offsets {shown}: allowed {regular} offsets in seconds, each in "
                             f"[0, {cell:.3f}) (one cell time)")
        distinct = sorted(set(offsets_s))
        offsets = tuple(distinct.index(s) for s in offsets_s)
        assert offsets in weak_orders(regular)
    ranks = None
    if order is not None:
        if sorted(order) != list(range(n)):
            shown = ",".join(str(a) for a in order)
            raise InputError(f"priority {shown}: allowed a permutation of 0..{n - 1}")
        ranks = [0] * n
        for rank, a in enumerate(order):
            ranks[a] = rank
    plans = None
    if scenario.intruder:
        outcome = plan_scenario(family.lattice, Scenario(scenario.missions[:-1]))
        if outcome.verdict != Verdict.PROVED or outcome.plan is None:
            raise InputError(f"no proved strategic plan for the regular aircraft: "
                             f"{outcome.verdict}")
        plans = outcome.plan.paths
    return scenario, instance(protocol, scenario, offsets, ranks, plans, phase)
