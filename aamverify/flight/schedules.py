"""Cell schedules of the cell methods, ready to fly with :mod:`aamverify.flight.cells`.

- **Strategic** (``strategic_u``): the proved optimal plan of each scenario, obtained as
  ``aamverify prove strategic`` obtains it — the plan of the scenario's orbit representative
  (lower-bound plan, or CP-SAT optimum cross-checked by Z3), mapped through the symmetry and
  re-checked by the plain-Python checker. Aircraft ``i`` passes the centroid of ``path[k]`` at
  ``k·T``. A representative's plan is read from the plan store (:mod:`aamverify.strategic.store`:
  the paper's families, planned once) or planned, and kept for the process (10,310 orbits for
  the full set).
- **Collaborative** (``collab_u``, ``collab_rec``): one play of the protocol file's kernel
  (:func:`aamverify.collaborative.explicit.engine.play`) — the paper's timing: every aircraft
  departs at t = 0 (``collab_u``), the regulars at t = 0 on their proved strategic plans and the
  intruder appearing at 30 s and retrying every 40 s (``collab_rec``, the *interleaved* phase);
  priorities by the file. An aircraft's ``enter`` event at tick ``t`` puts it at that cell's
  centroid at ``t·T/Q`` (regulars); the intruder's times count from its real appearance time
  (the attempt whose tick the kernel played). A play that ends in a violation (the faithful
  file's *stuck* plays) is flown up to it and reported with its status.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from aamverify.collaborative.explicit import semantics as sem
from aamverify.collaborative.explicit.engine import play
from aamverify.collaborative.explicit.instance import Instance, instance
from aamverify.collaborative.protocol import Protocol
from aamverify.collaborative.timing import attempt_tick
from aamverify.errors import InputError
from aamverify.flight.cells import CellSchedule
from aamverify.scenarios import Mission, RecoveryFamily, Scenario, UniformFamily
from aamverify.strategic.plan import Plan, check_plan
from aamverify.strategic.prove import candidate_plan, map_plan
from aamverify.strategic.store import stored_plan

__all__ = [
    "CellPlay",
    "collaborative_play",
    "recovery_schedules",
    "strategic_plan",
    "strategic_schedules",
]

_REP_PLANS: dict = {}
_INVERSE: dict = {}
_IMAGES: dict = {}
_LAST_TRIPLE: list = [None]  # (regular family, triple, its paths): the last one asked for


def strategic_plan(family: UniformFamily, scenario_id: int) -> Plan:
    """The optimal plan of one scenario (its orbit representative's, mapped): the plan
    ``prove strategic`` proves optimal, without redoing Z3's optimality proof here (that is
    the proof's work, over the whole set; it cost three quarters of a strategic flight)."""
    lattice = family.lattice
    rep, g = _orbit(family, scenario_id)
    key = (lattice.radius, family.n_aircraft, family.min_distance, rep)
    if key not in _REP_PLANS:
        _REP_PLANS[key] = stored_plan(family, rep) or _planned(family, rep, scenario_id)
    inv = _INVERSE.get(lattice.radius)
    if inv is None:
        inv = _INVERSE[lattice.radius] = np.argsort(lattice.symmetry_table, axis=1)
    plan = map_plan(_REP_PLANS[key], inv[g])
    scenario = family.unrank(scenario_id)
    bad = check_plan(lattice, scenario, plan)
    if bad:
        raise InputError(f"scenario {scenario_id}: mapped plan fails the checker: "
                         f"{bad[0].detail}")
    return plan


def _planned(family: UniformFamily, rep: int, scenario_id: int) -> Plan:
    """The planner's plan of a representative the plan store does not hold."""
    c = candidate_plan(family.lattice, family.unrank(rep))
    if c.status not in ("SHORTEST", "OPTIMAL") or c.plan is None:
        raise InputError(f"scenario {scenario_id}: no optimal strategic plan (CP-SAT "
                         f"{c.status})")
    return c.plan


def _orbit(family: UniformFamily, scenario_id: int) -> tuple[int, int]:
    """``(representative, symmetry)`` of a scenario, as :meth:`UniformFamily.orbit_table`
    computes them, with the mission images under the symmetries computed once per family."""
    key = (family.lattice.radius, family.n_aircraft, family.min_distance)
    images = _IMAGES.get(key)
    if images is None:
        index = {m: k for k, m in enumerate(family.missions)}
        images = _IMAGES[key] = np.array(
            [[index[Mission(int(cmap[m.origin]), int(cmap[m.destination]))]
              for m in family.missions] for cmap in family.lattice.symmetry_table],
            dtype=np.int64)
    sel = family.mission_array(np.array([scenario_id]))
    ranks = family.rank_array(np.sort(images[:, sel], axis=2))
    g = int(np.argmin(ranks[:, 0]))
    return int(ranks[g, 0]), g


def strategic_schedules(plan: Plan, cell_time_s: float) -> tuple[CellSchedule, ...]:
    """Aircraft ``i`` at the centroid of ``path[k]`` at ``k·T``."""
    return tuple(CellSchedule(tuple(p), tuple(k * cell_time_s for k in range(len(p))))
                 for p in plan.paths)


@dataclass(frozen=True)
class CellPlay:
    """One Collaborative play: its status (``"ok"`` or the violation's event name), the
    instance, the kernel's event rows and the schedules to fly."""
    status: str
    instance: Instance
    events: np.ndarray
    schedules: tuple[CellSchedule, ...]


def collaborative_play(protocol: Protocol, family: UniformFamily | RecoveryFamily,
                       scenario_id: int, appear_s: float | None = None) -> CellPlay:
    """Play one configuration at the paper's timing and turn its events into schedules.

    ``appear_s`` (``collab_rec``): the intruder appears at that real time instead of the
    protocol's model's (its retries as the file says); each attempt is played in its own class
    (:func:`~aamverify.collaborative.timing.attempt_tick`: on a cell boundary, as t = 0 is, it is
    aligned with the regulars' moves, else between them). ``None``: the file's own time, in the
    interleaved phase, as the campaign plays it."""
    scenario = family.unrank(scenario_id)
    plans = None
    if isinstance(family, RecoveryFamily):
        plans = _regular_plans(family, scenario_id, scenario)
    phase = "interleaved"
    if appear_s is not None:
        if not isinstance(family, RecoveryFamily):
            raise InputError("an appearance time needs a set with an intruder (collab_rec)")
        m = protocol.model
        protocol = replace(protocol, model=replace(
            m, intruder=replace(m.intruder, appear_time_s=float(appear_s))))
        phase = "as-timed"
    inst = instance(protocol, scenario, None, None, plans, phase)
    status, events = play(protocol, inst)
    model = protocol.model
    scheds = schedules_of_play(events, inst, scenario, model.cell_time_s,
                               protocol.ticks.q, model.intruder.appear_time_s,
                               model.intruder.retry_wait_s, status != sem.OK, phase)
    name = "ok" if status == sem.OK else sem.EVENT_NAMES[status]
    return CellPlay(name, inst, events, scheds)


def recovery_schedules(family: RecoveryFamily, scenario_id: int,
                       cell_time_s: float) -> tuple[CellSchedule, ...]:
    """The regulars' schedules of a recovery scenario (``daa_rec*``): the proved optimal plan
    of its regular triple (the same plans as ``collab_rec``'s regulars), from t = 0."""
    plans = _regular_plans(family, scenario_id, family.unrank(scenario_id))
    return tuple(CellSchedule(tuple(p), tuple(k * cell_time_s for k in range(len(p))))
                 for p in plans)


def _regular_plans(family: RecoveryFamily, scenario_id: int,
                   scenario: Scenario) -> tuple[tuple[int, ...], ...]:
    if family.rule != "opposite":
        raise InputError("the recovery sets support the 'opposite' recovery rule only")
    per = family.count // family.regular.count
    triple = scenario_id // per
    last = _LAST_TRIPLE[0]
    if last is not None and last[0] is family.regular and last[1] == triple:
        paths = last[2]  # a triple's scenarios come in a row: its plan mapped and checked once
    else:
        paths = strategic_plan(family.regular, triple).paths
        _LAST_TRIPLE[0] = (family.regular, triple, paths)
    if paths[0][0] != scenario.missions[0].origin:  # the triple's id order is the plan's
        raise InputError(f"scenario {scenario_id}: regular plan does not match its triple")
    return paths


def schedules_of_play(events: np.ndarray, inst: Instance, scenario: Scenario,
                      cell_time_s: float, ticks_per_cell: int, appear_s: float, wait_s: float,
                      failed: bool, phase: str = "interleaved"
                      ) -> tuple[CellSchedule, ...]:
    """Each aircraft's entered cells and centroid times from a play's ``enter`` events (the
    intruder's from the real attempt time the kernel played, in ``phase``)."""
    n = scenario.n_aircraft
    tick_s = cell_time_s / ticks_per_cell
    cells: list[list[int]] = [[] for _ in range(n)]
    ticks: list[list[int]] = [[] for _ in range(n)]
    for tick, who, kind, cell, *_ in events.tolist():
        if kind == sem.ENTER:
            cells[who].append(cell)
            ticks[who].append(tick)
    out = []
    for i in range(n):
        if not cells[i]:  # never entered (a play stopped before the intruder appeared)
            out.append(CellSchedule((scenario.missions[i].origin,), (math.inf,), True,
                                    scenario.missions[i].destination))
            continue
        t0 = ticks[i][0] * tick_s
        if inst.is_intruder[i]:
            t0 = _real_attempt_time(ticks[i][0], cell_time_s, ticks_per_cell, appear_s, wait_s,
                                    int(inst.attempts[i][inst.attempts[i] >= 0].max()),
                                    phase)
        times = tuple(t0 + (t - ticks[i][0]) * tick_s for t in ticks[i])
        done = cells[i][-1] == scenario.missions[i].destination
        out.append(CellSchedule(tuple(cells[i]), times, failed and not done,
                                scenario.missions[i].destination))
    return tuple(out)


def _real_attempt_time(tick: int, cell_time_s: float, q: int, appear_s: float, wait_s: float,
                       last_tick: int, phase: str = "interleaved") -> float:
    """The first real attempt time the kernel plays at ``tick`` (in ``phase``)."""
    s = appear_s
    while True:
        if attempt_tick(s, cell_time_s, q, phase) == tick:
            return s
        if wait_s <= 0 or q * math.floor(s / cell_time_s) > last_tick:
            raise ValueError(f"no attempt time at tick {tick}")
        s += wait_s
