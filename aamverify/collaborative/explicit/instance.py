"""The kernel's input for one play: missions, timing, priorities and plans as kernel arrays.

Built from a scenario (``simulate collaborative``, the cell-method flights), from one play of a
set's :class:`~aamverify.collaborative.configs.Configs` (counterexample traces, the
comparison with the reference interpreter), or from a trace file (:mod:`.trace`).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from aamverify.collaborative.configs import Configs, Play
from aamverify.collaborative.lattice import Tables, bearing, tables
from aamverify.collaborative.protocol import Protocol
from aamverify.collaborative.timing import intruder_attempts, weak_orders
from aamverify.errors import InputError
from aamverify.scenarios import Scenario, family_of
from aamverify.strategic.prove import plan_scenario
from aamverify.verdict import Verdict

__all__ = ["Instance", "initial_headings", "instance", "instance_of", "one_configuration",
           "tables_of"]


@dataclass(frozen=True)
class Instance:
    """Everything one play needs: missions, timing, priorities, plans, as kernel arrays."""
    origin: np.ndarray
    dest: np.ndarray
    head0: np.ndarray
    rank: np.ndarray
    attempts: np.ndarray
    is_intruder: np.ndarray
    plan: np.ndarray

    def to_json(self) -> dict:
        return {"offsets_ticks": [int(a[0]) for a in self.attempts],
                "intruder_attempts_ticks": [int(x) for x in self.attempts[-1] if x >= 0]
                if self.is_intruder[-1] else None,
                "priority_rank": [int(x) for x in self.rank],
                "plans": [[int(c) for c in row if c >= 0] for row in self.plan]
                if (self.plan >= 0).any() else None}


def initial_headings(tb: Tables, origin: np.ndarray, dest: np.ndarray) -> np.ndarray:
    """Each aircraft starts heading for its destination (R4's tie-break reference)."""
    return np.array([bearing(tb.centroids[o], tb.centroids[d])
                     for o, d in zip(origin, dest, strict=True)], dtype=np.float64)


def instance(protocol: Protocol, scenario: Scenario, offsets: tuple[int, ...] | None = None,
             ranks: np.ndarray | Sequence[int] | None = None,
             plans: tuple[tuple[int, ...], ...] | None = None,
             phase: str = "interleaved") -> Instance:
    """The kernel arrays for one configuration of ``scenario``."""
    tb = tables_of(protocol)
    n = scenario.n_aircraft
    origin = np.array(scenario.origins, dtype=np.int64)
    dest = np.array(scenario.destinations, dtype=np.int64)
    rank = protocol.priority_ranks(n) if ranks is None else np.asarray(ranks, dtype=np.int64)
    regular = n - 1 if scenario.intruder else n
    offs = (0,) * regular if offsets is None else tuple(offsets)
    schedule = None
    if scenario.intruder:
        m, intr, t = protocol.model, protocol.model.intruder, protocol.ticks
        schedule = intruder_attempts(intr.appear_time_s, intr.retry_wait_s, m.cell_time_s,
                                     t.q, phase, t.horizon_cells)
    width = 1 if schedule is None else len(schedule)
    attempts = np.full((n, width), -1, dtype=np.int64)
    for i in range(regular):
        attempts[i, 0] = offs[i]
    if schedule is not None:
        attempts[n - 1, :] = schedule
    is_intruder = np.zeros(n, dtype=np.int64)
    if scenario.intruder:
        is_intruder[n - 1] = 1
    length = 1 + max((len(p) for p in plans), default=0) if plans else 1
    plan = np.full((n, length), -1, dtype=np.int64)
    for i, path in enumerate(plans or ()):
        plan[i, :len(path)] = path
    return Instance(origin, dest, initial_headings(tb, origin, dest), rank, attempts,
                    is_intruder, plan)


def instance_of(protocol: Protocol, configs: Configs, play: Play) -> Instance:
    """The kernel instance of one play of a set."""
    origin = configs.missions[play.config, :, 0].copy()
    dest = configs.missions[play.config, :, 1].copy()
    plan = (configs.plans[play.config].copy() if configs.plans is not None
            else np.full((len(origin), 1), -1, dtype=np.int64))
    return Instance(origin, dest, initial_headings(tables_of(protocol), origin, dest),
                    configs.ranks[play.priority].copy(), configs.attempts[play.timing].copy(),
                    configs.is_intruder.copy(), plan)


def tables_of(protocol: Protocol) -> Tables:
    """The lattice tables of a protocol file (its radius and candidate rule)."""
    return tables(protocol.model.airspace.radius, protocol.rules.candidates)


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
