"""The reference interpreter against the kernel (events and outcomes, every model file, samples
of both sets), `check collaborative`, and the verdict rule of `prove collaborative`."""

from __future__ import annotations

import dataclasses
import glob
import json
from pathlib import Path

import numpy as np
import pytest

from aamverify.cli import main
from aamverify.collaborative import crosscheck as cc
from aamverify.collaborative import prove as prove_mod
from aamverify.collaborative.configs import build
from aamverify.collaborative.protocol import load_protocol
from aamverify.collaborative.reference import interpreter as ref
from aamverify.collaborative.result import EngineResult
from aamverify.collaborative.rule import rule
from aamverify.collaborative.vocabulary import PROPERTIES
from aamverify.verdict import Verdict

ROOT = Path(__file__).resolve().parents[1]
FAITHFUL = str(ROOT / "models" / "collaborative.toml")
SAFE = str(ROOT / "models" / "collaborative-safe.toml")
MUTANTS = sorted(glob.glob(str(ROOT / "models" / "mutants" / "*.toml")))
# Slices chosen by scanning the kernel's outcomes so that each faulty file violates on them
# (the faithful file gets stuck, every mutant breaks): four regular triples x their 27
# intruders of collab_rec, and 16 consecutive configurations x 75 timings of collab_u.
REC_SLICE = np.concatenate([np.arange(t * 27, t * 27 + 27) for t in (40, 80, 760, 1160)])
U_SLICE = np.arange(40_040, 40_056)
U_SAMPLE = 12  # random uniform configurations (x 75 timings)


def _kernel_kinds(protocol, configs) -> set[str]:
    """Violation kinds the kernel finds on ``configs`` (play by play, the kernel's outcomes)."""
    return {cc.kernel_outcome(protocol, configs, s, w, r).status
            for s in range(configs.count) for w in range(configs.attempts.shape[0])
            for r in range(configs.ranks.shape[0])} - {"ok"}


# --- the interpreter agrees with the kernel ---------------------------------------------------

@pytest.mark.parametrize("path", [FAITHFUL, SAFE], ids=["faithful", "safe"])
@pytest.mark.parametrize("set_name", ["collab_u", "collab_rec"])
def test_reference_agrees_with_the_kernel_on_a_sample(path, set_name):
    protocol = load_protocol(path)
    if set_name == "collab_u":
        configs, ids = cc.select(protocol, set_name, sample=U_SAMPLE, seed=13)
        configs = dataclasses.replace(configs, attempts=configs.attempts[::3],
                                      timing_names=configs.timing_names[::3])
    else:
        configs, ids = build(protocol, set_name, ids=REC_SLICE), REC_SLICE
    check = cc.crosscheck(protocol, configs, ids=ids)
    assert check.plays == configs.coverage()["plays"] > 0
    assert check.disagreements == 0, cc.summary(protocol, check)["first_disagreement"]
    # its own outcome counts are the kernel's, kind by kind
    assert set(check.outcomes) - {"ok"} == _kernel_kinds(protocol, configs)


def test_faithful_stuck_plays_are_found_by_both():
    protocol = load_protocol(FAITHFUL)
    for set_name, ids in (("collab_u", U_SLICE), ("collab_rec", REC_SLICE)):
        configs = build(protocol, set_name, ids=ids)
        check = cc.crosscheck(protocol, configs, ids=ids)
        assert check.disagreements == 0, cc.summary(protocol, check)["first_disagreement"]
        assert check.outcomes.get("stuck", 0) > 0, set_name


@pytest.mark.parametrize("path", MUTANTS, ids=lambda p: Path(p).stem)
def test_reference_finds_every_seeded_fault_as_the_kernel_does(path):
    """Each mutant on collab_u (collab_rec for intruder-no-wait, the only one that needs the
    intruder): the reference finds violations, of the kinds the kernel finds, play by play."""
    protocol = load_protocol(path)
    set_name, ids = (("collab_rec", REC_SLICE) if "intruder" in Path(path).stem
                     else ("collab_u", U_SLICE))
    configs = build(protocol, set_name, ids=ids)
    check = cc.crosscheck(protocol, configs, ids=ids)
    found = set(check.outcomes) - {"ok"}
    assert found, f"{Path(path).stem}: no violation on the slice"
    assert check.disagreements == 0, cc.summary(protocol, check)["first_disagreement"]
    assert found == _kernel_kinds(protocol, configs)


@pytest.mark.slow
@pytest.mark.parametrize("path", [FAITHFUL, SAFE], ids=["faithful", "safe"])
def test_reference_agrees_with_the_kernel_on_a_larger_sample(path):
    """30 random configurations of collab_u, every one of the 75 timings: no disagreement."""
    protocol = load_protocol(path)
    configs, ids = cc.select(protocol, "collab_u", sample=30, seed=5)
    check = cc.crosscheck(protocol, configs, ids=ids)
    assert check.plays == configs.coverage()["plays"] == 30 * 75
    assert check.disagreements == 0, cc.summary(protocol, check)["first_disagreement"]


def test_the_two_interpreters_are_independent():
    """The reference imports neither the kernel nor the engines built on it (the layering of
    every proof method is tests/test_collaborative_layers.py's)."""
    folder = ROOT / "aamverify" / "collaborative" / "reference"
    imports = [ln for f in sorted(folder.glob("*.py")) for ln in f.read_text().splitlines()
               if ln.startswith(("import ", "from "))]
    assert not [ln for ln in imports
                if any(m in ln for m in ("semantics", "explicit", "numba", "trace", "prove"))]
    assert any("aamverify.airspace" in ln for ln in imports)


def test_a_differing_event_is_reported_as_a_disagreement(monkeypatch):
    protocol = load_protocol(SAFE)
    configs = build(protocol, "collab_u", ids=np.arange(3))
    real = ref.play

    def tampered(rules, setup):
        out = real(rules, setup)
        t, a, kind, cell, other = out.events[4]
        events = (*out.events[:4], (t, a, kind, cell + 1, other), *out.events[5:])
        return dataclasses.replace(out, events=events)

    monkeypatch.setattr(ref, "play", tampered)
    check = cc.crosscheck(protocol, configs)
    assert check.verdict == Verdict.COUNTEREXAMPLE
    assert check.disagreements == check.plays
    assert check.first_disagreement.index == 4


# --- check collaborative -------------------------------------------------------------------------

def test_check_cli_agrees_and_prints(capsys):
    assert main(["check", "collaborative", "--model", SAFE, "--set", "collab_rec", "--sample",
                 "12", "--seed", "3", "--workers", "1", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["verdict"] == "PROVED" and out["disagreeing_plays"] == 0
    assert out["agreeing_plays"] == out["plays"] == out["coverage"]["plays"] == 24


def test_check_cli_exits_1_on_a_disagreement(monkeypatch, capsys):
    real = ref.play
    monkeypatch.setattr(ref, "play", lambda rules, setup: dataclasses.replace(
        real(rules, setup), status="late"))
    code = main(["check", "collaborative", "--model", SAFE, "--sample", "2", "--workers", "1"])
    out = capsys.readouterr().out
    assert code == 1
    assert "COUNTEREXAMPLE" in out and "first disagreement" in out


@pytest.mark.parametrize("argv", [
    ["--sample", "0"], ["--sample", "122416"], ["--set", "strategic_u", "--sample", "2"],
    ["--sample", "2", "--workers", "-1"], ["--model", "no-such.toml", "--sample", "2"],
    ["--sample", "2", "--all"]])
def test_check_cli_bad_input_is_one_line_exit_2(argv, capsys):
    assert main(["check", "collaborative", *argv]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("aamverify: error:")


# --- the verdict rule -----------------------------------------------------------------------------

def _res(engine, verdict=Verdict.PROVED, parts=None, **override):
    v = {p: override.get(p, verdict) for p in PROPERTIES}
    return EngineResult(engine, v, dict.fromkeys(v), 1, 0.0, "", parts or {})


PROVED_PARTS = {"no-stuck": Verdict.PROVED, "arrival": Verdict.UNKNOWN}


def test_rule_two_engines_per_part_prove():
    r = rule([_res("explicit", parts={"no-stuck": Verdict.PROVED, "arrival": Verdict.PROVED}),
              _res("z3", termination=Verdict.UNKNOWN, parts=PROVED_PARTS),
              _res("reference", parts={"no-stuck": Verdict.PROVED, "arrival": Verdict.PROVED})])
    assert r.verdict == Verdict.PROVED and r.agree
    assert r.parts["arrival"].decided_by == ("explicit", "reference")


def test_rule_a_single_decision_is_unknown_and_names_the_missing_engine():
    full = {"no-stuck": Verdict.PROVED, "arrival": Verdict.PROVED}
    r = rule([_res("explicit", parts=full),
              _res("z3", termination=Verdict.UNKNOWN, parts=PROVED_PARTS),
              _res("cpsat", termination=Verdict.UNKNOWN, parts=PROVED_PARTS)])
    assert r.agree
    assert r.properties["exclusivity"] == Verdict.PROVED
    assert r.parts["no-stuck"].verdict == Verdict.PROVED
    assert r.parts["arrival"].verdict == Verdict.UNKNOWN
    assert r.parts["arrival"].missing == ("lockstep",)
    assert "missing lockstep" in r.parts["arrival"].explain()
    assert r.properties["termination"] == Verdict.UNKNOWN and r.verdict == Verdict.UNKNOWN
    alone = rule([_res("explicit", parts=full)])
    assert alone.verdict == Verdict.UNKNOWN
    assert alone.parts["legality"].missing == ("lockstep", "z3", "cpsat")


def test_rule_proved_against_counterexample_is_a_contradiction():
    full = {"no-stuck": Verdict.PROVED, "arrival": Verdict.PROVED}
    # on a whole property
    r = rule([_res("explicit", parts=full), _res("z3", exclusivity=Verdict.COUNTEREXAMPLE,
                                                 parts=PROVED_PARTS)])
    assert not r.agree and r.contradicted == ("exclusivity",)
    assert r.properties["exclusivity"] == Verdict.COUNTEREXAMPLE
    # on one part of termination only (the induction's no-stuck against the explicit engine)
    r = rule([_res("explicit", parts=full),
              _res("cpsat", termination=Verdict.UNKNOWN,
                   parts={"no-stuck": Verdict.COUNTEREXAMPLE})])
    assert not r.agree and r.contradicted == ("termination",)


def test_rule_a_confirmed_counterexample_needs_no_proof():
    r = rule([_res("explicit", termination=Verdict.COUNTEREXAMPLE,
                   parts={"no-stuck": Verdict.COUNTEREXAMPLE, "arrival": Verdict.PROVED}),
              _res("reference", Verdict.UNKNOWN, termination=Verdict.COUNTEREXAMPLE,
                   parts={"no-stuck": Verdict.COUNTEREXAMPLE, "arrival": Verdict.UNKNOWN})])
    assert r.agree and r.verdict == Verdict.COUNTEREXAMPLE
    assert r.properties["exclusivity"] == Verdict.UNKNOWN


# --- the rule end to end: prove collaborative on a slice, engines forced -----------------------

SLICE = np.arange(0, 373_680, 7477)  # 50 recovery configurations


@pytest.fixture
def small_set(monkeypatch):
    """`prove collaborative` over a 50-configuration slice of collab_rec, the explicit engine
    answering PROVED without being compiled (tests/test_collaborative.py runs the real one
    alone: UNKNOWN under the rule); the reference interpreter runs for real."""
    real = prove_mod.build
    monkeypatch.setattr(prove_mod, "build",
                        lambda protocol, name, priorities="file", ids=None:
                        real(protocol, name, priorities, SLICE))
    full = {"no-stuck": Verdict.PROVED, "arrival": Verdict.PROVED}
    monkeypatch.setattr(prove_mod, "explicit_engine",
                        lambda protocol, configs, *executor: (_res("explicit", parts=full),
                                                              None))


def _force(monkeypatch, **answers):
    """Replace the Z3 and CP-SAT engines (induction and bounded search together) by fixed
    answers: ``z3=(verdict, parts)``, ``cpsat=(verdict, parts)``."""
    def symbolic(solver, protocol, configs, *args, **kwargs):
        verdict, parts = answers[solver]
        return _res(solver, verdict, parts=parts)
    monkeypatch.setattr(prove_mod, "symbolic_engine", symbolic)


def _prove(capsys, *extra):
    code = main(["prove", "collaborative", "--model", SAFE, "--set", "collab_rec",
                 "--workers", "1", *extra])
    return code, capsys.readouterr().out


def test_prove_one_engine_alone_is_unknown_exit_3(small_set, capsys):
    code, out = _prove(capsys, "--engine", "explicit")
    assert code == 3
    assert "collab_rec" in out and "UNKNOWN" in out and "PROVED" not in out.splitlines()[0]
    assert "missing lockstep, z3, cpsat" in out and "missing lockstep" in out


def test_prove_by_default_runs_two_explicit_engines_exit_0(small_set, capsys):
    """Without ``--engine``: the explicit engine (forced PROVED here) and the lockstep
    interpreter (run for real on the slice) decide every part: PROVED under the rule."""
    code, out = _prove(capsys)
    assert code == 0, out
    assert out.splitlines()[0].endswith("PROVED")
    assert "arrival within H: PROVED, decided by explicit, lockstep" in out
    assert "engine      lockstep: PROVED" in out


def test_prove_all_engines_agreeing_is_proved_exit_0(small_set, monkeypatch, capsys):
    parts = {"no-stuck": Verdict.PROVED}
    _force(monkeypatch, z3=(Verdict.PROVED, parts), cpsat=(Verdict.PROVED, parts))
    code, out = _prove(capsys, "--engine", "all")
    assert code == 0, out
    assert out.splitlines()[0].endswith("PROVED")
    assert "arrival within H: PROVED, decided by explicit, lockstep, z3, cpsat" in out
    assert "reference" not in out  # the slow audit is not part of --engine all


def test_prove_a_contradiction_exits_4(small_set, monkeypatch, capsys):
    _force(monkeypatch, z3=(Verdict.COUNTEREXAMPLE, {"no-stuck": Verdict.PROVED}),
           cpsat=(Verdict.PROVED, {"no-stuck": Verdict.PROVED}))
    # z3 alone, with no replayable witness: an unconfirmed counterexample is one decision
    code, out = _prove(capsys, "--engine", "z3")
    assert code == 3 and "UNKNOWN" in out.splitlines()[0]
    code, out = _prove(capsys, "--engine", "all")
    assert code == 4
    assert "ENGINES DISAGREE" in out and "CONTRADICT" in out
