"""Induction with CP-SAT: the safe and faithful steps are inductive; each mutant's broken
property is not, with a counterexample to induction of the right kind; no-stuck is proved for
the safe file (marked ``slow``: CI runs it) and not for the faithful one, whose CTI is a stuck
decision; and the encoding is held to the kernel on states rebuilt from kernel plays (each in W
and W-stuck, each kernel event a step of the model and of the no-stuck model's step exact on
modes, tampered states and steps rejected, the monitor and stuck decisions agreeing)."""

from __future__ import annotations

import dataclasses
import os
import re
from functools import cache
from pathlib import Path

import numpy as np
import pytest

from aamverify.collaborative.configs import Play, build
from aamverify.collaborative.explicit import engine as xe
from aamverify.collaborative.explicit import instance as xi
from aamverify.collaborative.explicit import semantics as sem
from aamverify.collaborative.explicit.instance import instance_of
from aamverify.collaborative.induction import cpsat_harness as ich
from aamverify.collaborative.induction import cpsat_step as ic
from aamverify.collaborative.protocol import load_protocol
from aamverify.collaborative.vocabulary import TimingView
from aamverify.errors import InputError
from aamverify.scenarios import Mission, Scenario
from aamverify.verdict import Verdict

MODELS = Path(__file__).resolve().parents[1] / "models"
SAFE = load_protocol(MODELS / "collaborative-safe.toml")
FAITHFUL = load_protocol(MODELS / "collaborative.toml")
MUTANTS = {p.stem: load_protocol(p) for p in sorted((MODELS / "mutants").glob("*.toml"))}
BROKEN = {"edge-off": "exclusivity", "early-release": "exclusivity",
          "silent-rescue": "exclusivity", "intruder-no-wait": "exclusivity",
          "non-neighbour": "legality", "leave-lattice": "legality", "hover": "legality"}
#: Configurations per protocol for the differential test (scale up with the variable).
SCALE = int(os.environ.get("AAMVERIFY_INDUCTION_CONFIGS", "1"))
N = 4
#: The sets' mission cells (both sets: the outer ring), W-mission's cells.
RING = tuple(range(7, 19))
#: Proofs that take minutes: the ``slow`` marker (run by CI, deselected by ``-m "not slow"``;
#: each bounded by its time limit).
slow = pytest.mark.slow


# --- the proofs -------------------------------------------------------------------------------

@cache
def _prove(protocol, prop: str) -> ic.InductionResult:
    return ic.prove_step(protocol, prop, N, time_limit_s=60.0)


@pytest.mark.parametrize("protocol", [SAFE, FAITHFUL], ids=["safe", "faithful"])
@pytest.mark.parametrize("prop", ["exclusivity", "legality"])
def test_safe_and_faithful_steps_are_inductive(protocol, prop):
    res = _prove(protocol, prop)
    assert res.verdict is Verdict.PROVED, (res.detail, res.cti)
    assert res.cti is None and res.prop == prop


def test_the_faithful_protocol_gets_stuck():
    """Pre-emption without rescue: the no-stuck step has a CTI with a stuck decision (the
    explicit engine finds real stuck plays, so no invariant can prove it)."""
    res = ic.prove_step(FAITHFUL, "no-stuck", N, 60.0, origins=RING, dests=RING)
    assert res.verdict is Verdict.UNKNOWN and res.cti is not None, res.detail
    cti = res.cti
    assert cti["violation"].startswith("stuck: ") and not cti["monitor"], cti["violation"]
    last = cti["decisions"][-1]
    assert last["stuck"] and cti["post"] is None
    stuck = cti["pre"][int(last["decider"][1:])]
    assert all(a["origin"] in RING and a["dest"] in RING for a in cti["pre"])
    assert stuck["phase"] in ("waiting", "flying")


def test_no_stuck_needs_w_mission_and_the_exact_pick():
    """The safe file's no-stuck step is not inductive without either refinement: with every
    cell an origin, an aircraft departs a corner whose three neighbours are other regulars'
    filed origins; with the coarse pick, a rescue taken while a free cell exists leaves its
    owner stuck."""
    tb = xi.tables_of(SAFE)
    res = ic.prove_step(SAFE, "no-stuck", N, 60.0)
    assert res.verdict is Verdict.UNKNOWN and res.cti["violation"].startswith("stuck"), res.detail
    who = res.cti["pre"][int(res.cti["decisions"][-1]["decider"][1:])]
    cell = res.cti["decisions"][-1]["cell"]
    inside = {int(x) for x in tb.candidates[cell] if x >= 0 and tb.inside[x]}
    filed = {a["origin"] for a in res.cti["pre"] if a["phase"] == "waiting" and a is not who
             and not a["intruder"]}
    assert who["phase"] == "waiting" and who["origin"] == cell, res.cti
    assert len(inside) == 3 and inside <= filed, (inside, filed)
    coarse = ic.prove_step(SAFE, "no-stuck", N, 60.0, origins=RING, dests=RING,
                           exact_modes=False)
    assert coarse.verdict is Verdict.UNKNOWN and coarse.cti["violation"].startswith("stuck")
    assert "the coarse pick" in coarse.detail


@slow
def test_the_safe_protocol_never_gets_stuck():
    """About five minutes on two workers (bounded: 900 s, then UNKNOWN fails the test)."""
    res = ic.prove_step(SAFE, "no-stuck", N, 900.0, origins=RING, dests=RING, workers=2)
    assert res.verdict is Verdict.PROVED, (res.detail, res.cti)


def _post(cti: dict, name: str) -> dict:
    return cti["post"][int(name[1:])]


@pytest.mark.parametrize("name", sorted(BROKEN))
def test_each_mutant_breaks_the_induction_of_its_property(name):
    prop = BROKEN[name]
    assert MUTANTS[name].rules.__dict__ != SAFE.rules.__dict__
    res = _prove(MUTANTS[name], prop)
    assert res.verdict is Verdict.UNKNOWN and res.cti is not None, res.detail
    cti = res.cti
    assert cti["property"] == prop
    text = cti["violation"]
    tb = xi.tables_of(MUTANTS[name])
    if prop == "legality":
        # W-leg holds before the step, so the step itself moves legally; what breaks is the
        # pend just reserved, and in the way the mutant allows.
        assert not cti["monitor"]
        who = re.search(r"W-leg: (V\d)'s pend is not a neighbour inside", text)
        assert who, text
        a = _post(cti, who.group(1))
        if name == "non-neighbour":
            assert tb.distance[a["cur"], a["pend"]] == 2
        elif name == "hover":
            assert a["pend"] == a["cur"]
        else:
            assert tb.distance[a["cur"], a["pend"]] == 1 and not tb.inside[a["pend"]]
        return
    actor = cti["pre"][int(cti["actor"][1:])]
    if name == "intruder-no-wait":
        # an intruder enters a cell that is taken
        assert actor["intruder"] and actor["phase"] == "waiting" and not cti["actor_waits"]
        assert cti["monitor"] == ["cell-clash"] or "W-res" in text, text
    elif name == "edge-off":
        assert cti["monitor"] == ["edge-clash"] or "W-edge" in text, text
    elif name == "early-release":
        assert "W-res" in text or "cell-clash" in cti["monitor"], text
    else:  # silent-rescue: the rescued-from aircraft keeps the reservation taken from it
        assert re.search(r"W-res: V\d pend and V\d pend overlap|W-edge: V\d and V\d about to "
                         "swap", text), text
        assert any(d["displaced"] for d in cti["decisions"]), cti


def test_the_cti_of_a_mutant_is_readable():
    cti = _prove(MUTANTS["hover"], "legality").cti
    assert cti is not None
    assert {"property", "violation", "actor", "pre", "decisions", "post", "rules"} <= set(cti)
    assert len(cti["pre"]) == N and sorted(a["rank"] for a in cti["pre"]) == list(range(N))
    assert cti["rules"]["may_hover"] is True


def test_unknown_property_is_one_clear_error():
    with pytest.raises(InputError, match="allowed exclusivity, legality"):
        ic.prove_step(SAFE, "termination")
    with pytest.raises(ValueError, match="induction property 'bogus'"):
        ich.Checker(SAFE, "bogus", N)


def test_time_scale_is_the_documented_one():
    sc = ic.time_scale(4, TimingView(4, 12, early_release=True))
    assert sc.n_times == 9 and sc.q == 4 * (2 * 9 + 1) and sc.e == sc.q // 2
    late = ic.time_scale(4, TimingView(4, 12, early_release=False))
    assert sc.bound == 2 * sc.q * 10 and late.e == 0


# --- the encoding held to the kernel ----------------------------------------------------------

@cache
def _checker(protocol, prop: str, doc_intruder: bool = False, mission=None) -> ich.Checker:
    return ich.Checker(protocol, prop, N, doc_intruder=doc_intruder, origins=mission,
                      dests=mission)


def _plays(protocol, set_name: str, k: int, seed: int, keep=None, limit: int | None = None
           ) -> list[list[ich.KernelEvent]]:
    """``k`` random configurations of ``set_name`` (collab_rec: all 27 of ``k // 27`` regular
    triples, so that few strategic plans are needed), each under a random timing row
    and a random priority order, played by the kernel and rebuilt from their logs (those
    whose ``(status, log)`` ``keep`` accepts, at most ``limit``)."""
    rng = np.random.default_rng(seed)
    if set_name == "collab_u":
        ids = rng.choice(122_415, k, replace=False)
    else:
        per = 27  # configurations per regular triple (373,680 = 13,840 triples x 27)
        triples = rng.choice(13_840, max(1, k // per), replace=False)
        ids = (triples[:, None] * per + np.arange(per)[None, :]).ravel()
    cf = build(protocol, set_name, "all", ids=np.sort(ids))
    out = []
    for s in range(cf.count):
        play = Play(s, int(rng.integers(cf.attempts.shape[0])),
                    int(rng.integers(cf.ranks.shape[0])))
        inst = instance_of(protocol, cf, play)
        status, log = xe.play(protocol, inst)
        if keep is not None and not keep(status, log):
            continue
        if limit is not None and len(out) >= limit:
            break
        out.append(ich.kernel_states(inst, log, protocol.ticks.q,
                                    _checker(protocol, "exclusivity").scale.q))
    return out


def _rare(protocol, kind: int, cap: int, sets=(("collab_u", 6_000), ("collab_rec", 300))
          ) -> list[ich.KernelEvent]:
    """Up to ``cap`` events logging ``kind`` (complete ones, unless ``kind`` ends a play), from
    up to ``k`` plays of each ``(set, k)``."""
    out: list[ich.KernelEvent] = []
    for seed, (set_name, k) in enumerate(sets, 17):
        for events in _plays(protocol, set_name, k, seed,
                             lambda status, log: bool((log[:, 2] == kind).any()), cap):
            # one per play, for variety; a complete one unless the kind ends the play
            out += [e for e in events if kind in e.kinds
                    and (e.complete or kind in sem.PROPERTY_OF)][:1]
            if len(out) >= cap:
                return out
    return out


def _sample(events: list[ich.KernelEvent], rng, k: int = 3) -> list[ich.KernelEvent]:
    """Every complete event with a re-negotiation or a wait, and ``k`` others."""
    done = [e for e in events if e.complete]
    rare = [e for e in done if sem.PREEMPTED in e.kinds or sem.WAIT in e.kinds]
    rest = [e for e in done if e not in rare]
    picked = rng.choice(len(rest), min(k, len(rest)), replace=False) if rest else []
    return rare + [rest[int(i)] for i in picked]


def _shift(a: ich.Aircraft, **kw) -> ich.Aircraft:
    return dataclasses.replace(a, **kw)


@slow  # 35-85 s each on the shared 2-core machine
@pytest.mark.parametrize("protocol", [SAFE, FAITHFUL], ids=["safe", "faithful"])
def test_kernel_states_satisfy_w_and_kernel_events_are_steps(protocol):
    rng = np.random.default_rng(7)
    plays = (_plays(protocol, "collab_u", 25 * SCALE, 11)
             + _plays(protocol, "collab_rec", 27 * SCALE, 13))
    # Re-negotiations (rescues, in the safe file), waits and stuck decisions are rare: look
    # for them in many more plays (the kernel is cheap, the checks are not).
    cascades = _rare(protocol, sem.PREEMPTED, 12 * SCALE)
    waits = _rare(protocol, sem.WAIT, 12 * SCALE, (("collab_rec", 1_500),))
    stuck = _rare(protocol, sem.STUCK, 10 * SCALE) if protocol is FAITHFUL else []
    rare = cascades + waits
    states = [e.pre for events in plays for e in events] + [e.pre for e in rare + stuck]
    states += [events[-1].post for events in plays if events[-1].complete]
    states += [e.post for e in rare]
    steps = [e for events in plays for e in _sample(events, rng)] + rare
    chk = _checker(protocol, "exclusivity")
    nostuck = _checker(protocol, "no-stuck", mission=RING)
    # W-stuck is W of both other properties (the same patterns) and W-depart, W-mission.
    own = [e.pre for e in nostuck.rescale([ich.KernelEvent(s, s, (), ()) for s in states],
                                          chk.scale.q)]
    if not nostuck.satisfies(own):  # name the first state outside W-stuck
        bad = next(s for s in own if not nostuck.satisfies([s]))
        pytest.fail(f"kernel state outside W-stuck: {bad}")
    assert chk.are_steps([(e.pre, e.post, e.picks) for e in steps])
    # ... and of the no-stuck step, whose decision is exact on modes: the kernel's pick is
    # admissible in mode 0 whenever some candidate is.
    exact = nostuck.rescale(steps + stuck, chk.scale.q)
    assert nostuck.are_steps([(e.pre, e.post, e.picks) for e in exact[:len(steps)]])
    for e in exact[len(steps):]:  # a stuck kernel decision is a stuck decision of the model
        assert nostuck.can_be_stuck(e.pre, e.picks)
    assert len(states) > 1000 and len(cascades) >= 10 and len(waits) >= 4, (
        len(states), len(cascades), len(waits))
    # A stuck kernel decision is stuck in the model too (the hard blocks are exact).
    assert stuck or protocol is SAFE
    for e in stuck:
        assert not chk.can_complete(e.pre, e.picks)
    # The check can fail: tampered steps and states are rejected.
    moved = [e for e in steps if sem.ENTER in e.kinds][:6]
    for e in moved:
        actor = next(i for i, (a, b) in enumerate(zip(e.pre, e.post, strict=True)) if a != b)
        late = list(e.post)
        late[actor] = _shift(late[actor], time=late[actor].time + 1)
        assert not chk.are_steps([(e.pre, tuple(late))])
        others = [i for i, a in enumerate(e.post) if i != actor and a.phase == "flying"]
        for i in others[:1]:
            hover = list(e.post)
            hover[i] = _shift(hover[i], pend=hover[i].cur)
            assert not chk.are_steps([(e.pre, tuple(hover))])
    two = [s for s in states if sum(a.phase == "flying" for a in s) >= 2][:6]
    assert two
    tb = xi.tables_of(protocol)
    for s in two:
        i, j = [k for k, a in enumerate(s) if a.phase == "flying"][:2]
        clash = list(s)
        clash[i] = _shift(s[i], cur=s[j].cur, time=s[j].time, pend=s[j].pend)
        assert not _checker(protocol, "exclusivity").satisfies([tuple(clash)])
        far = int(np.flatnonzero((tb.distance[s[i].cur] == 2) & (tb.inside == 1))[0])
        jump = list(s)
        jump[i] = _shift(s[i], pend=far)
        assert not _checker(protocol, "legality").satisfies([tuple(jump)])


VIOLATIONS = (sem.CELL_CLASH, sem.EDGE_CLASH, sem.ILLEGAL_MOVE, sem.LEFT_LATTICE)


@pytest.mark.parametrize("name", sorted(BROKEN))
def test_mutant_events_are_steps_and_violations_are_seen_by_the_monitor(name):
    """The mutant's rules are encoded as the kernel plays them (its events are steps), and
    the monitor sees each violation the kernel reports."""
    protocol = MUTANTS[name]
    rng = np.random.default_rng(3)
    set_name = "collab_rec" if name == "intruder-no-wait" else "collab_u"
    plays = _plays(protocol, set_name, 10 * SCALE, 5)
    bad = _plays(protocol, set_name, (300 if name == "intruder-no-wait" else 3_000) * SCALE, 23,
                 lambda status, log: status in VIOLATIONS, 6 * SCALE)
    chk = _checker(protocol, "exclusivity")
    steps = [e for events in plays + bad for e in _sample(events, rng, 2)]
    assert chk.are_steps([(e.pre, e.post, e.picks) for e in steps])
    for events in bad:
        last = events[-1]
        kind = last.kinds[-1]
        assert sem.PROPERTY_OF[kind] == BROKEN[name]
        assert sem.EVENT_NAMES[kind] in chk.monitor(last.pre), (name, last)
        # the model's step from that state cannot avoid the violation
        assert not chk.can_complete(last.pre, ())
    if name != "intruder-no-wait":  # its violations need a taken entry cell: rare
        assert bad, name


def test_the_documents_w_intruder_fails_at_the_aligned_start_of_collab_rec():
    """The gap this encoding amends (``DOC_GAPS``): in collab_rec's aligned phase the
    intruder's first attempt ties with the regulars' departures at tick 0."""
    cf = build(SAFE, "collab_rec", "file", ids=np.array([0]))
    aligned = cf.timing_names.index("intruder aligned")
    inst = instance_of(SAFE, cf, Play(0, aligned, 0))
    _, log = xe.play(SAFE, inst)
    start = ich.kernel_states(inst, log, 4, _checker(SAFE, "exclusivity").scale.q)[0].pre
    assert _checker(SAFE, "exclusivity").satisfies([start])
    assert not _checker(SAFE, "exclusivity", doc_intruder=True).satisfies([start])


def test_an_intruder_waits_for_an_entry_cell_that_is_only_reserved():
    """V0 (7 -> 9) reserves 8 at tick 0 for [4, 8); the intruder's attempt at 8 at tick 1
    overlaps that reservation (not a current cell), so it must wait: the kernel's wait is a
    step of the model, appearing instead is not. Without the wait (the mutant) V0 flies into
    the intruder's cell, and the model's monitor says so."""
    sc = Scenario((Mission(7, 9), Mission(8, 7)), intruder=True)
    for protocol in (SAFE, MUTANTS["intruder-no-wait"]):
        chk = ich.Checker(protocol, "exclusivity", 2, batch=1)
        inst = xi.instance(protocol, sc, (0,), None, None, "interleaved")
        status, log = xe.play(protocol, inst)
        events = ich.kernel_states(inst, log, 4, chk.scale.q)
        done = [e for e in events if e.complete]
        assert chk.are_steps([(e.pre, e.post, e.picks) for e in done])
        if protocol is SAFE:
            assert status == sem.OK
            wait = next(e for e in events if sem.WAIT in e.kinds)
            tb = xi.tables_of(protocol)
            for x in tb.candidates[8]:
                if x < 0 or not tb.inside[x]:
                    continue
                enter = (wait.post[0], _shift(wait.post[1], phase="flying", cur=8, prev=-1,
                                              pend=int(x), time=0))
                assert not chk.are_steps([(wait.pre, enter)])
        else:
            assert status == sem.CELL_CLASH and sem.WAIT not in log[:, 2]
            assert "cell-clash" in chk.monitor(events[-1].pre)


def test_the_exact_step_rejects_a_rescue_while_a_cell_is_free():
    """In a safe kernel event whose actor took a free cell, taking instead a candidate that a
    peer has reserved (a rescue) completes in the coarse step but not in the exact one."""
    chk = _checker(SAFE, "exclusivity")
    exact = _checker(SAFE, "no-stuck", mission=RING)
    tb = xi.tables_of(SAFE)
    for events in _plays(SAFE, "collab_u", 25 * SCALE, 11):
        for e in events:
            if not e.complete or not e.picks or sem.PREEMPTED in e.kinds:
                continue
            actor = next(i for i, (a, b) in enumerate(zip(e.pre, e.post, strict=True))
                         if a != b)
            taken = {a.pend for k, a in enumerate(e.post) if k != actor and a.phase == "flying"}
            pre = exact.rescale([e], chk.scale.q)[0].pre
            for y in (int(y) for y in tb.candidates[e.post[actor].cur]):
                if y in taken and tb.inside[y] and chk.can_complete(e.pre, (y,)):
                    assert exact.can_complete(pre, e.picks[:1])
                    assert not exact.can_complete(pre, (y,))
                    return
    pytest.fail("no rescue opportunity in the sampled plays")
