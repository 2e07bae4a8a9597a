"""The progress variant (R10 guard, R11 push with backtracking) and the leader's ranking check.

Differential: the kernel and the reference interpreter agree event by event on plays where
R10 and R11 change what happens; the ranking counter in numba agrees with a plain-Python
recount from the reference interpreter's events. Seeded weakenings of the variant
(``models/mutants/ranking/``) make the ranking check fail more often, with a failing step that
the reference interpreter's events confirm. The no-stuck inductions cover R11: the kernel's
push rounds are steps of both engines' exact step (and not of the safe file's). The symbolic
ranking query (Z3 and CP-SAT), pinned to the kernel's states, admits every decision on which
the kernel's leader gets no closer, the two engines answer alike, and on the no-push weakening
it admits failing decisions that the reference interpreter replays.
"""

from __future__ import annotations

import tomllib
from pathlib import Path

import numpy as np
import pytest

from aamverify.collaborative import configs as cfg
from aamverify.collaborative.configs import Play
from aamverify.collaborative.crosscheck import kernel_outcome
from aamverify.collaborative.explicit import semantics as sem
from aamverify.collaborative.explicit.engine import params, play
from aamverify.collaborative.explicit.instance import instance_of, tables_of
from aamverify.collaborative.induction import cpsat_harness as ich
from aamverify.collaborative.induction import cpsat_step, z3_step
from aamverify.collaborative.protocol import load_protocol
from aamverify.collaborative.ranking import (
    explore_ranking,
    leader_failures,
    next_actor,
    ranking_crosscheck,
    z3_state,
)
from aamverify.collaborative.reference import interpreter as ref
from aamverify.collaborative.reference.engine import setup_of
from aamverify.errors import InputError

ROOT = Path(__file__).resolve().parents[1]
MODELS = ROOT / "models"
PROGRESS = load_protocol(MODELS / "collaborative-progress.toml")
SAFE = load_protocol(MODELS / "collaborative-safe.toml")
WEAKENED = sorted((MODELS / "mutants" / "ranking").glob("*.toml"))
NO_PUSH = load_protocol(MODELS / "mutants" / "ranking" / "no-push.toml")
OUTER = tuple(range(7, 19))  # the outer ring: every origin and destination of both sets
#: a spread sample of collab_u: configurations 0, 7, 14, ... (every timing row)
IDS = np.arange(160) * 7


def _reference(protocol, configs, s, w, r) -> ref.Outcome:
    return ref.play(ref.rules_of(protocol), setup_of(configs, s, w, r))


def _plays_changed_by(protocol, other, configs, limit):
    """Plays (s, w, r) whose kernel events differ between two protocol files."""
    out = []
    for s in range(configs.count):
        for w in range(configs.attempts.shape[0]):
            if kernel_outcome(protocol, configs, s, w, 0) != kernel_outcome(other, configs, s,
                                                                            w, 0):
                out.append((s, w, 0))
                if len(out) >= limit:
                    return out
    return out


def test_existing_files_keep_their_parameters_and_output():
    """R10 and R11 are off in the faithful and safe files: the kernel's new parameters are 0
    and the file's JSON has no new keys (their outputs are as before the variant)."""
    for name in ("collaborative.toml", "collaborative-safe.toml"):
        p = load_protocol(MODELS / name)
        assert p.rules.leader_guard == "off" and not p.rules.leader_push
        vec = params(p)
        assert vec[sem.P_GUARD] == 0 and vec[sem.P_PUSH] == 0
        assert "leader_guard" not in p.to_json()["rules"]
    vec = params(PROGRESS)
    assert vec[sem.P_GUARD] == 2 and vec[sem.P_PUSH] == 1
    assert PROGRESS.to_json()["rules"]["leader_push"] is True


def test_a_bad_guard_rule_is_one_error_naming_the_allowed(tmp_path):
    text = (MODELS / "collaborative-progress.toml").read_text()
    bad = tmp_path / "bad.toml"
    bad.write_text(text.replace('leader_guard = "higher"', 'leader_guard = "everyone"')
                   .replace('model = "paper.toml"', f'model = "{MODELS / "paper.toml"}"'))
    with pytest.raises(InputError, match="leader_guard.*off.*leader.*higher"):
        load_protocol(bad)


@pytest.mark.slow
def test_kernel_and_reference_agree_where_guard_and_push_act():
    """Plays on which the progress file's events differ from the safe file's (R10 or R11
    acted) and from the no-push weakening's (R11 pushed): the two semantics agree."""
    configs = cfg.build(PROGRESS, "collab_u", ids=IDS)
    no_push = load_protocol(MODELS / "mutants" / "ranking" / "no-push.toml")
    changed = _plays_changed_by(PROGRESS, SAFE, configs, 40)
    pushed = _plays_changed_by(PROGRESS, no_push, configs, 40)
    assert changed and pushed  # the sample exercises both rules
    for s, w, r in changed + pushed:
        assert kernel_outcome(PROGRESS, configs, s, w, r) == _reference(PROGRESS, configs,
                                                                        s, w, r)


def _python_failures(outcome: ref.Outcome, dest, rank, dist) -> int:
    """The leader's decisions without progress after the departures, recounted from the
    reference interpreter's events (the definition of :func:`leader_failures`, restated)."""
    n = len(dest)
    appeared, arrived, cur, failing, count = set(), set(), {}, {}, 0
    for _, a, kind, cell, other in outcome.events:
        if kind == "appear":
            appeared.add(a)
        elif kind == "arrive":
            arrived.add(a)
        elif kind == "reserve":
            flying = [j for j in appeared if j not in arrived]
            lead = min(flying, key=lambda j: rank[j])
            failing[a] = (lead == a and len(appeared) == n
                          and dist[cell, dest[a]] >= dist[cur[a], dest[a]])
        elif kind == "enter":
            if other >= 0 and failing.get(a):
                count += 1
            failing[a] = False
            cur[a] = cell
    return count


@pytest.mark.slow
@pytest.mark.parametrize("protocol", [SAFE, PROGRESS], ids=["safe", "progress"])
def test_ranking_counter_agrees_with_a_recount(protocol):
    configs = cfg.build(protocol, "collab_u", ids=IDS[:40])
    counts = explore_ranking(protocol, configs)
    dist = tables_of(protocol).distance
    for s in range(configs.count):
        dest = configs.missions[s, :, 1]
        for w in range(configs.attempts.shape[0]):
            outcome = _reference(protocol, configs, s, w, 0)
            want = _python_failures(outcome, dest, configs.ranks[0], dist)
            assert counts.after[s, w, 0] == want
    assert counts.after.sum() > 0 or protocol is PROGRESS  # the safe file's leader strays


@pytest.mark.slow
def test_the_safe_protocol_fails_the_ranking_far_more_often_than_the_progress_variant():
    configs = cfg.build(SAFE, "collab_u", ids=IDS)
    safe = explore_ranking(SAFE, configs).summary()
    prog = explore_ranking(PROGRESS, cfg.build(PROGRESS, "collab_u", ids=IDS)).summary()
    assert prog["plays_completed"] == prog["plays"]  # no stuck or late play
    assert 10 * prog["plays_failing_after_departures"] < safe["plays_failing_after_departures"]


@pytest.mark.slow
@pytest.mark.parametrize("path", WEAKENED, ids=[p.stem for p in WEAKENED])
def test_a_weakened_variant_fails_the_ranking_with_a_confirmed_step(path):
    """Each seeded weakening fails the ranking check on more plays than the variant, and its
    first failing step is, in the reference interpreter's events, an entry of the leader into
    a cell no closer to its destination."""
    weak = load_protocol(path)
    assert tomllib.loads(path.read_text())["protocol"]["name"].startswith("ranking-")
    configs = cfg.build(weak, "collab_u", ids=IDS)
    counts = explore_ranking(weak, configs)
    base = explore_ranking(PROGRESS, cfg.build(PROGRESS, "collab_u", ids=IDS))
    assert (counts.status == sem.OK).all()  # still free of stuck states on the sample
    assert counts.after.sum() > base.after.sum()
    s, w, r = (int(x) for x in np.argwhere(counts.after > 0)[0])
    outcome = _reference(weak, configs, s, w, r)
    assert kernel_outcome(weak, configs, s, w, r) == outcome
    log = np.array([(t, a, sem.EVENT_NAMES.index(k), c, o) for t, a, k, c, o in outcome.events],
                   dtype=np.int64)
    dist = tables_of(weak).distance
    dest = configs.missions[s, :, 1]
    _, after, first, _ = leader_failures(log, len(log), dest, configs.ranks[r], dist)
    assert after == counts.after[s, w, r] and first >= 0
    t, a, kind, cell, frm = (int(x) for x in log[first])
    assert kind == sem.ENTER and dist[cell, dest[a]] >= dist[frm, dest[a]]


def _push_rounds(limit: int) -> list[tuple]:
    """Complete kernel events of the progress file whose round is the leader's push (events
    that the no-push weakening plays differently, with a re-negotiation in the leader's
    round): ``(configs, kernel event)`` pairs."""
    configs = cfg.build(PROGRESS, "collab_u", ids=IDS[:40])
    out = []
    for s, w, r in _plays_changed_by(PROGRESS, NO_PUSH, configs, 3 * limit):
        inst = instance_of(PROGRESS, configs, Play(s, w, r))
        _, log = play(PROGRESS, inst)
        mine = ich.kernel_states(inst, log, PROGRESS.ticks.q, PROGRESS.ticks.q)
        other = ich.kernel_states(instance_of(NO_PUSH, configs, Play(s, w, r)),
                                  play(NO_PUSH, instance_of(NO_PUSH, configs, Play(s, w, r)))[1],
                                  NO_PUSH.ticks.q, NO_PUSH.ticks.q)
        for k, ev in enumerate(mine):
            if (ev.complete and sem.PREEMPTED in ev.kinds and k < len(other)
                    and other[k].pre == ev.pre and other[k].post != ev.post):
                out.append(ev)
                break
        if len(out) >= limit:
            break
    return out


@pytest.mark.slow
def test_kernel_push_rounds_are_steps_of_both_exact_steps_and_not_of_the_safe_files():
    """The no-stuck inductions cover R11: each kernel push round (the leader taking a
    reservation where its ordinary round would not get it closer) is a step of the Z3 and the
    CP-SAT step exact on modes for the progress file; the safe file's exact step, which has no
    push, rejects some of them (so the check can fail)."""
    events = _push_rounds(6)
    assert len(events) >= 3
    rep = z3_step.Replayer(PROGRESS, 4, OUTER, OUTER)
    safe = z3_step.Replayer(SAFE, 4, OUTER, OUTER)
    rejected = 0
    for ev in events:
        actor = next_actor(ev.pre)
        kind = "waiting" if ev.pre[actor].phase == "waiting" else "flying"
        pre, post = z3_state(ev.pre), z3_state(ev.post)
        assert rep.is_step(pre, post, actor, kind, exact=True)
        rejected += not safe.is_step(pre, post, actor, kind, exact=True)
    assert rejected > 0
    chk = ich.Checker(PROGRESS, "no-stuck", 4, origins=OUTER, dests=OUTER)
    scaled = chk.rescale(events, PROGRESS.ticks.q)
    assert chk.are_steps([(e.pre, e.post, e.picks) for e in scaled])


def _failing_configs(protocol, k: int) -> np.ndarray:
    """The first ``k`` configurations of the sample on which the kernel's leader fails the
    ranking after the departures in some timing."""
    counts = explore_ranking(protocol, cfg.build(protocol, "collab_u", ids=IDS))
    return IDS[np.flatnonzero((counts.after > 0).any(axis=(1, 2)))[:k]]


@pytest.mark.slow
def test_the_ranking_query_admits_every_failing_decision_and_the_engines_agree():
    """Pinned to the states before the leader's own decisions in kernel plays where the
    kernel's ranking fails, the Z3 and the CP-SAT ranking queries answer alike, and neither
    rules out a decision on which the kernel's leader got no closer (that would refute the
    engine or the kernel). On the no-push weakening the query admits failing decisions, and
    the reference interpreter replays the first: the leader enters the cell and reserves one
    no closer."""
    dist = tables_of(PROGRESS).distance
    for protocol in (PROGRESS, NO_PUSH):
        configs = cfg.build(protocol, "collab_u", ids=_failing_configs(protocol, 1))
        q = ranking_crosscheck(protocol, configs, every=200)
        assert q.decisions > 0 and q.checked > 0
        assert q.missed == {"z3": 0, "cpsat": 0}
        assert q.query_failing["z3"] == q.query_failing["cpsat"]
        assert q.query_progressing["z3"] == q.query_progressing["cpsat"]
    assert q.failing > 0 and q.query_failing["z3"] == q.failing  # the no-push weakening
    s, w, r, _, leader, cell, pick = q.witnesses[0]
    assert dist[pick, configs.missions[s, leader, 1]] >= dist[cell, configs.missions[s, leader, 1]]
    outcome = _reference(NO_PUSH, configs, s, w, r)
    assert outcome == kernel_outcome(NO_PUSH, configs, s, w, r)
    steps = [(a, kind, c) for _, a, kind, c, _ in outcome.events]
    assert any(steps[e] == (leader, "enter", cell) and steps[e + 1] == (leader, "reserve", pick)
               for e in range(len(steps) - 1))


@pytest.mark.slow
@pytest.mark.parametrize("engine", ["z3", "cpsat"])
def test_w_rank_is_inductive_and_the_ranking_query_separates_the_files(engine):
    """W-rank is inductive relative to W-stuck for the progress file; the ranking query is
    satisfiable for the no-push weakening (the leader without a free progress cell picks
    R4's nearest, no closer) — a verdict that can come out either way."""
    mod = z3_step if engine == "z3" else cpsat_step
    assert mod.w_rank_step(PROGRESS, 4, 1800.0, OUTER, OUTER).verdict == "PROVED"
    weak = mod.ranking_step(NO_PUSH, 4, 1800.0, OUTER, OUTER)
    assert weak.verdict == "UNKNOWN" and weak.cti is not None
