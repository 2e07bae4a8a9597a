"""The induction proofs of exclusivity and legality: they prove the real files, fail on the
seeded faults, and hold to the kernel (every replayed kernel state is in W, every kernel event
is a step of the encoding)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from aamverify.collaborative.configs import Play, build
from aamverify.collaborative.explicit import semantics as sem
from aamverify.collaborative.explicit.engine import play
from aamverify.collaborative.explicit.instance import instance_of
from aamverify.collaborative.induction import z3_step as induction_z3
from aamverify.collaborative.induction.invariant import InductionResult, init_violations
from aamverify.collaborative.protocol import load_protocol
from aamverify.collaborative.prove import termination_parts
from aamverify.errors import InputError
from aamverify.model import default_models_dir
from aamverify.verdict import Verdict

MODELS = default_models_dir()
BROKEN = {"edge-off": "exclusivity", "early-release": "exclusivity",
          "silent-rescue": "exclusivity", "intruder-no-wait": "exclusivity",
          "non-neighbour": "legality", "leave-lattice": "legality", "hover": "legality"}


@pytest.mark.parametrize("name", [pytest.param("collaborative.toml", marks=pytest.mark.slow),
                                  "collaborative-safe.toml"])
@pytest.mark.parametrize("prop", ["exclusivity", pytest.param("legality", marks=pytest.mark.slow)])
def test_z3_step_is_inductive_for_the_real_files(name, prop):
    res = induction_z3.prove_step(load_protocol(MODELS / name), prop)
    assert res.verdict == Verdict.PROVED, res.cti
    assert res.queries == 8  # every actor of four, waiting and flying


OUTER = tuple(range(7, 19))  # the sets' origins and destinations: the outer ring


@pytest.mark.slow
@pytest.mark.parametrize("split", [True, False], ids=["split", "whole"])
def test_no_stuck_is_inductive_for_the_safe_file_and_not_for_the_faithful(split):
    # three aircraft here (30 s); the four-aircraft proof (about 3 minutes) runs in
    # `prove collaborative --engine z3` and benchmarks/prove_collaborative_induction.py.
    # Split (the default for a file with R11's pushes) and whole queries ask the same question.
    # (split, the safe file's step is asked for two aircraft: 3 minutes for three)
    n = 2 if split else 3
    safe = induction_z3.prove_step(load_protocol(MODELS / "collaborative-safe.toml"),
                                   "no-stuck", n, origins=OUTER, dests=OUTER, split=split)
    assert safe.verdict == Verdict.PROVED, safe.cti
    assert (safe.queries > 2 * n) == split  # n actors x 2 event kinds, one query each whole
    faithful = induction_z3.prove_step(load_protocol(MODELS / "collaborative.toml"),
                                       "no-stuck", 3, origins=OUTER, dests=OUTER, split=split)
    assert faithful.verdict == Verdict.UNKNOWN and "stuck" in faithful.cti["violations"]


def test_no_stuck_needs_the_mission_cells():
    # with any airspace cell as an origin, a regular departing from a corner can find its three
    # neighbours filed as the others' origins: the induction must not go through
    res = induction_z3.prove_step(load_protocol(MODELS / "collaborative-safe.toml"),
                                  "no-stuck", 4)
    assert res.verdict == Verdict.UNKNOWN and "stuck" in res.cti["violations"]


@pytest.mark.parametrize("mutant,prop", sorted(BROKEN.items()))
def test_z3_step_is_not_inductive_for_the_seeded_faults(mutant, prop):
    res = induction_z3.prove_step(load_protocol(MODELS / "mutants" / f"{mutant}.toml"), prop)
    assert res.verdict == Verdict.UNKNOWN  # a CTI is never reported as a counterexample
    assert res.cti is not None and res.cti["pre"]


def test_bad_property_name():
    with pytest.raises(InputError, match="exclusivity, legality, no-stuck"):
        induction_z3.prove_step(load_protocol(MODELS / "collaborative-safe.toml"), "liveness")


def test_init_implies_w_on_both_sets():
    proto = load_protocol(MODELS / "collaborative-safe.toml")
    radius = proto.model.airspace.radius
    for name in ("collab_u", "collab_rec"):
        ids = np.arange(0, 3000, 7)
        assert init_violations(build(proto, name, ids=ids,
                                     plans_of=_no_plans), radius) == []
    cfg = build(proto, "collab_u", ids=np.arange(5))
    bad = cfg.missions.copy()
    bad[0, 1, 0] = bad[0, 0, 0]
    assert "two regular aircraft share an origin" in init_violations(
        dataclasses.replace(cfg, missions=bad), radius)


def _no_plans(regular, triples):
    return np.full((len(triples), regular.n_aircraft, 1), -1, dtype=np.int64)


# -- replaying kernel plays through the encoding ------------------------------------------------


def _rounds(inst, log, q):
    """(tick, actor, kind, pre, post) of every complete round of a kernel play, states as
    :data:`induction_z3.FIELDS` dicts with times in kernel ticks."""
    n = len(inst.origin)
    st = [{"rank": int(inst.rank[i]), "intr": int(inst.is_intruder[i]),
           "origin": int(inst.origin[i]), "dest": int(inst.dest[i]), "ph": induction_z3.WAIT,
           "cur": -1, "prev": -1, "pend": -1, "t": 0, "nx": int(inst.attempts[i, 0]), "dep": 0}
          for i in range(n)]
    attempt = [0] * n
    out, cur_round = [], None

    def close():
        if cur_round is not None:
            out.append((*cur_round, [dict(s) for s in st]))

    after_appear = False
    for tick, i, kind, cell, _other in log.tolist():
        starts = kind in (sem.APPEAR, sem.WAIT) or (kind == sem.ENTER and not after_appear)
        if starts:
            close()
            cur_round = (tick, i, "waiting" if kind in (sem.APPEAR, sem.WAIT) else "flying",
                         [dict(s) for s in st])
        after_appear = kind == sem.APPEAR
        s = st[i]
        if kind == sem.APPEAR:
            s.update(ph=induction_z3.FLY, cur=cell, prev=-1, t=tick, dep=tick)
        elif kind == sem.ENTER and s["cur"] >= 0 and s["t"] != tick:
            s.update(prev=s["cur"], cur=cell, t=tick, pend=-1)
        elif kind == sem.ARRIVE:
            s.update(ph=induction_z3.ARR, pend=-1)
        elif kind == sem.RESERVE:
            s["pend"] = cell
        elif kind == sem.PREEMPTED:
            s["pend"] = -1
        elif kind == sem.WAIT:
            attempt[i] += 1
            if attempt[i] < inst.attempts.shape[1] and inst.attempts[i, attempt[i]] >= 0:
                s["nx"] = int(inst.attempts[i, attempt[i]])
        elif kind in (sem.STUCK, sem.LATE, sem.CELL_CLASH, sem.EDGE_CLASH, sem.ILLEGAL_MOVE,
                      sem.LEFT_LATTICE):
            return out  # the play stopped inside this round
    close()
    return out


def _shift(states, tick, q):
    scale = 4 / q
    return [{**s, "t": (s["t"] - tick) * scale, "nx": (s["nx"] - tick) * scale,
             "dep": (s["dep"] - tick) * scale} for s in states]


def _interesting_plays(proto, cfg, want, kinds=(sem.PREEMPTED,)):
    """Plays with events of ``kinds`` first (re-negotiations, waits: the delicate parts), then
    others."""
    picked, plain = [], []
    for s in range(cfg.count):
        for w in range(cfg.attempts.shape[0]):
            inst = instance_of(proto, cfg, Play(s, w, 0))
            _, log = play(proto, inst)
            (picked if np.isin(log[:, 2], kinds).any() else plain).append((inst, log))
            if len(picked) >= want:
                return picked
    return picked + plain[:want - len(picked)]


@pytest.mark.slow
@pytest.mark.parametrize("name", ["collaborative.toml", "collaborative-safe.toml"])
def test_kernel_plays_are_steps_of_the_encoding(name):
    proto = load_protocol(MODELS / name)
    q = proto.timing.ticks_per_cell
    rounds = []
    for set_name, ids, want, kinds in (
            ("collab_u", np.arange(0, 122415, 397), 20, (sem.PREEMPTED,)),
            ("collab_rec", np.arange(0, 373680, 97)[:700], 5, (sem.WAIT,))):
        cfg = build(proto, set_name, ids=ids)
        for inst, log in _interesting_plays(proto, cfg, want, kinds):
            rounds += _rounds(inst, log, q)
    kinds = {(r[2], r[3][r[1]]["ph"]) for r in rounds}
    assert len(rounds) > 250 and len(kinds) == 2
    waits = [r for r in rounds if r[2] == "waiting" and r[4][r[1]]["ph"] == induction_z3.WAIT]
    assert waits  # the intruder waited in some replayed play
    rep = induction_z3.Replayer(proto, origins=OUTER, dests=OUTER)
    for k, (tick, actor, kind, pre, post) in enumerate(rounds):
        pre_s, post_s = _shift(pre, tick, q), _shift(post, tick, q)
        for prop in induction_z3.PROPS:
            assert rep.in_w(pre_s, prop), (prop, tick, actor, pre)
        # the steps cost 30 ms (the exact-mode one, the no-stuck proof's, 250 ms): every
        # re-negotiation and wait, and a sample of the rest
        busy = any(a["pend"] != b["pend"] for i, (a, b) in enumerate(zip(pre, post, strict=True))
                   if i != actor) or pre[actor]["nx"] != post[actor]["nx"]
        if busy or k % 3 == 0:
            assert rep.is_step(pre_s, post_s, actor, kind), (tick, actor, kind, pre, post)
        if busy or k % 16 == 0:
            assert rep.is_step(pre_s, post_s, actor, kind, exact=True), (tick, actor, pre, post)
    # a tampered successor is rejected: the actor ends somewhere it had not reserved
    tick, actor, kind, pre, post = next(r for r in rounds if r[2] == "flying")
    bad = [dict(s) for s in post]
    bad[actor]["cur"] = next(c for c in range(19) if c != post[actor]["cur"])
    assert not rep.is_step(_shift(pre, tick, q), _shift(bad, tick, q), actor, kind)


def test_termination_is_split_into_no_stuck_and_arrival_only_once_no_stuck_is_proved():
    """The bounded search's termination verdict is reported as arrival within H only when the
    induction has ruled out stuck states (else a bounded 'termination' verdict may be a stuck
    play, not a late one)."""
    def ind(v):
        return {"no-stuck": InductionResult("z3", "no-stuck", v, 1.0, 8, "")}

    assert termination_parts({}, Verdict.UNKNOWN) == {}
    assert termination_parts(ind(Verdict.UNKNOWN), Verdict.UNKNOWN) == {
        "no-stuck": Verdict.UNKNOWN}
    for bounded in (Verdict.PROVED, Verdict.UNKNOWN, Verdict.COUNTEREXAMPLE):
        assert termination_parts(ind(Verdict.PROVED), bounded) == {
            "no-stuck": Verdict.PROVED, "arrival": bounded}
