"""The lockstep interpreter against the kernel: events and outcomes on samples of both sets for
every model file, outcomes play by play on slices, every seeded fault, and its place in
``prove collaborative``."""

from __future__ import annotations

import dataclasses
import glob
from pathlib import Path

import numpy as np
import pytest

from aamverify.collaborative import crosscheck as cc
from aamverify.collaborative.configs import build
from aamverify.collaborative.explicit.engine import explore
from aamverify.collaborative.lockstep import semantics as ls
from aamverify.collaborative.lockstep.engine import lanes_of, lockstep_engine, run_set
from aamverify.collaborative.protocol import load_protocol
from aamverify.collaborative.prove import prove
from aamverify.collaborative.vocabulary import EVENTS, OK, VIOLATIONS
from aamverify.verdict import Verdict

ROOT = Path(__file__).resolve().parents[1]
FAITHFUL = str(ROOT / "models" / "collaborative.toml")
SAFE = str(ROOT / "models" / "collaborative-safe.toml")
PROGRESS = str(ROOT / "models" / "collaborative-progress.toml")
MUTANTS = sorted(glob.glob(str(ROOT / "models" / "mutants" / "*.toml")))
FILES = [FAITHFUL, SAFE, *MUTANTS]
# the slices of tests/test_reference.py: each faulty file violates on them
REC_SLICE = np.concatenate([np.arange(t * 27, t * 27 + 27) for t in (40, 80, 760, 1160)])
U_SLICE = np.arange(40_040, 40_056)


def _configs(protocol, set_name):
    """The slice of ``set_name`` (every timing row)."""
    return build(protocol, set_name, ids=REC_SLICE if set_name == "collab_rec" else U_SLICE)


def _disagreements(protocol, configs) -> tuple[int, set[str], object]:
    """Plays on which the lockstep run of each row and the kernel's play differ (events or
    outcome), the violation kinds seen, and the first difference."""
    g = ls.setting_of(protocol)
    bad, kinds, first = 0, set(), None
    for w in range(configs.attempts.shape[0]):
        for r in range(configs.ranks.shape[0]):
            out = ls.play_row(g, lanes_of(configs, w, r), log=True)
            assert out.events is not None
            for s in range(configs.count):
                theirs = cc.kernel_outcome(protocol, configs, s, w, r)
                status = "ok" if out.status[s] == OK else EVENTS[out.status[s]]
                kinds.add(status)
                if (out.events[s], status) != (theirs.events, theirs.status):
                    bad += 1
                    first = first or (s, w, r, theirs, out.events[s], status)
    return bad, kinds - {"ok"}, first


@pytest.mark.parametrize("path", FILES, ids=lambda p: Path(p).stem)
@pytest.mark.parametrize("set_name", ["collab_u", "collab_rec"])
def test_lockstep_agrees_with_the_kernel_event_by_event(path, set_name):
    protocol = load_protocol(path)
    configs = _configs(protocol, set_name)
    bad, kinds, first = _disagreements(protocol, configs)
    assert bad == 0, first
    # the engine's verdicts are those of the kinds seen (the kernel's, as the events agree)
    res = lockstep_engine(protocol, configs, workers=1)
    assert {p for p, v in res.verdicts.items() if v == Verdict.COUNTEREXAMPLE} \
        == {VIOLATIONS[k] for k in kinds}
    # the slices are chosen so that the faulty files violate: collab_u for all but
    # intruder-no-wait, collab_rec for that one and the faithful file
    if (set_name == "collab_u" and path != SAFE and "intruder" not in path) or \
            (set_name == "collab_rec" and ("intruder" in path or path == FAITHFUL)):
        assert kinds, "the slice exercises no violation of this faulty file"


def test_a_changed_rule_is_a_disagreement(monkeypatch):
    """The comparison can fail: counter-clockwise before clockwise (R4's last tie-break
    reversed) disagrees with the kernel on the faithful file's slice."""
    protocol = load_protocol(FAITHFUL)
    real = ls._preference

    def ccw_first(*args):
        key = real(*args)
        return key ^ 1  # the lowest bit is the clockwise/counter-clockwise tie-break

    monkeypatch.setattr(ls, "_preference", ccw_first)
    bad, _, _ = _disagreements(protocol, _configs(protocol, "collab_u"))
    assert bad > 0


def test_the_progress_file_is_not_encoded():
    """R10/R11 are not encoded: the engine says so and decides nothing (never PROVED)."""
    protocol = load_protocol(PROGRESS)
    res = lockstep_engine(protocol, build(protocol, "collab_u", ids=U_SLICE), workers=1)
    assert set(res.verdicts.values()) == {Verdict.UNKNOWN}
    assert "R10" in res.detail and "R11" in res.detail


@pytest.mark.slow  # compiles the kernel's exhaustive loop
def test_prove_with_the_two_explicit_engines_decides_every_part():
    """The default engines: the kernel and the lockstep interpreter, two deciding engines for
    every part (the safe file on a slice: PROVED; the faithful file: COUNTEREXAMPLE)."""
    safe = prove(load_protocol(SAFE), "collab_u", ids=U_SLICE)
    assert [r.engine for r in safe.results] == ["explicit", "lockstep"]
    assert safe.verdict == Verdict.PROVED
    assert all(p.decided_by == ("explicit", "lockstep") for p in safe.ruling.parts.values())
    faithful = prove(load_protocol(FAITHFUL), "collab_u", ids=U_SLICE)
    assert faithful.verdict_of("termination") == Verdict.COUNTEREXAMPLE
    assert faithful.ruling.parts["no-stuck"].decided_by[:2] == ("explicit", "lockstep")
    assert faithful.agree


@pytest.mark.slow
@pytest.mark.parametrize("path", [FAITHFUL, SAFE], ids=["faithful", "safe"])
def test_lockstep_outcomes_are_the_kernels_on_two_whole_timing_rows(path):
    """Every configuration of collab_u under timing rows 0 and 74 (all offsets equal; all
    distinct), and a tenth of collab_rec: the same outcome as the kernel, play by play."""
    protocol = load_protocol(path)
    configs = build(protocol, "collab_u")
    configs = dataclasses.replace(configs, attempts=configs.attempts[[0, 74]],
                                  timing_names=(configs.timing_names[0],
                                                configs.timing_names[74]))
    ex = explore(protocol, configs.missions, configs.attempts, configs.is_intruder,
                 configs.ranks)
    np.testing.assert_array_equal(run_set(protocol, configs, workers=2).status, ex.status)
    rec = build(protocol, "collab_rec", ids=np.arange(0, 373_680, 10))
    ex = explore(protocol, rec.missions, rec.attempts, rec.is_intruder, rec.ranks, rec.plans)
    np.testing.assert_array_equal(run_set(protocol, rec, workers=2).status, ex.status)


# --- the symbolic engines stop where their bounded search could not decide -------------------

def _inductions(verdict):
    from aamverify.collaborative.induction.invariant import InductionResult

    def by_induction(solver, protocol, configs, limit, props, whole_family=False):
        return {p: InductionResult(solver, p, verdict, 0.0, 1, "forced", None) for p in props}
    return by_induction


def test_arrival_alone_on_a_whole_set_is_not_searched(monkeypatch):
    """Everything but arrival proved by induction on the whole of collab_u: the bounded search
    is not started (it would need about 204 CPU hours), and arrival stays UNKNOWN."""
    from aamverify.collaborative import prove as prove_mod

    monkeypatch.setattr(prove_mod, "by_induction", _inductions(Verdict.PROVED))

    def no_search(*args, **kwargs):
        raise AssertionError("the bounded search was started")

    monkeypatch.setattr(prove_mod, "bounded_check", no_search)
    protocol = load_protocol(SAFE)
    res = prove_mod.symbolic_engine("z3", protocol, build(protocol, "collab_u"), no_stuck=True)
    assert res.verdicts["termination"] == Verdict.UNKNOWN
    assert res.parts == {"no-stuck": Verdict.PROVED, "arrival": Verdict.UNKNOWN}
    assert "not started" in res.detail and "CPU hours" in res.detail


def test_a_small_slice_or_a_failed_induction_is_still_searched(monkeypatch):
    """The bounded search still runs where it can finish (a slice) or where an induction
    failed (it finds the mutants' counterexamples)."""
    from aamverify.collaborative import prove as prove_mod
    from aamverify.collaborative.result import EngineResult

    calls = []

    def search(module, protocol, configs, limit, progress, inductive, executor):
        calls.append(sorted(inductive))
        return EngineResult("z3", dict.fromkeys(("termination", "exclusivity", "legality"),
                                                 Verdict.PROVED), {}, 1, 0.0, "searched")

    monkeypatch.setattr(prove_mod, "bounded_check", search)
    protocol = load_protocol(SAFE)
    monkeypatch.setattr(prove_mod, "by_induction", _inductions(Verdict.PROVED))
    prove_mod.symbolic_engine("z3", protocol, build(protocol, "collab_u", ids=U_SLICE[:2]),
                              no_stuck=True)
    monkeypatch.setattr(prove_mod, "by_induction", _inductions(Verdict.UNKNOWN))
    prove_mod.symbolic_engine("z3", protocol, build(protocol, "collab_u"), no_stuck=True)
    assert len(calls) == 2
