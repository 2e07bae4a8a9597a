"""The coordination abstraction and its proofs: the engines agree with each other and with the
reference semantics, every seeded fault is a COUNTEREXAMPLE that replays, UNKNOWN is never
PROVED, and a flight's coordination log maps onto the abstraction (or names the rule it breaks).
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import pytest

from aamverify.cli import main
from aamverify.coordination import abstraction as absn
from aamverify.coordination.abstraction import Craft, abstraction_of, rho, successors
from aamverify.coordination.cpsat_engine import cpsat_engine
from aamverify.coordination.explicit import explicit_engine
from aamverify.coordination.mapping import Event, map_events
from aamverify.coordination.prove import prove, replays
from aamverify.coordination.result import EngineResult, Witness
from aamverify.coordination.rule import rule
from aamverify.coordination.vocabulary import CLEARED, RULES
from aamverify.coordination.z3_engine import z3_engine
from aamverify.model import default_models_dir, load_model
from aamverify.verdict import Verdict

MODELS = default_models_dir()
P, X, U = Verdict.PROVED, Verdict.COUNTEREXAMPLE, Verdict.UNKNOWN
#: file -> what every engine must say (exclusivity is claimed only with sequencing)
EXPECTED = {
    "coordination.toml": {"exclusivity": P, "arrival": P},
    "coordination-random.toml": {"exclusivity": P, "arrival": P},
    "coordination-priority.toml": {"arrival": P},
    "coordination-yield.toml": {"exclusivity": P, "arrival": P},
    "coordination-yield-free.toml": {"exclusivity": P, "arrival": P},
    "coordination-yield-free-near.toml": {"exclusivity": P, "arrival": P},
    "coordination-yield-free-near-anywhere.toml": {"exclusivity": P, "arrival": P},
    "coordination-yield-free-alongside.toml": {"exclusivity": P, "arrival": P},
    "coordination-yield-toward.toml": {"exclusivity": P, "arrival": P},
    "coordination-yield-home.toml": {"exclusivity": P, "arrival": P},
    "coordination-yield-home-stalls13.toml": {"exclusivity": P, "arrival": P},
    "coordination-sequencing.toml": {"exclusivity": P, "arrival": X},
    "paper.toml": {"arrival": X},
    "mutants/coordination/occupied.toml": {"exclusivity": X, "arrival": P},
    "mutants/coordination/reorder.toml": {"exclusivity": X, "arrival": X},
    "mutants/coordination/yield-reorder.toml": {"exclusivity": X, "arrival": X},
    "mutants/coordination/toward-occupied.toml": {"exclusivity": X, "arrival": P},
    "mutants/coordination/toward-reorder.toml": {"exclusivity": X, "arrival": X},
}


def small(name: str, n: int = 2):
    return abstraction_of(load_model(MODELS / name), aircraft=n, reach=4, stalls=1)


@pytest.mark.parametrize("name", EXPECTED)
def test_the_three_engines_agree_on_every_file_and_their_runs_replay(name: str) -> None:
    ab = small(name)
    for engine in (explicit_engine(ab), z3_engine(ab, depth=8), cpsat_engine(ab, depth=8)):
        assert engine.verdicts == EXPECTED[name], engine
        for prop, verdict in engine.verdicts.items():
            w = engine.witnesses[prop]
            assert (verdict == X) == (w is not None), (engine.engine, prop)
            if w is not None:
                assert replays(ab, prop, w), (engine.engine, prop, w)


@pytest.mark.parametrize("name", EXPECTED)
def test_holders_anywhere_keep_every_verdict_and_every_fault_caught(name: str) -> None:
    """C5 letting the DAA push an uncleared aircraft inside the hold boundary (``uncleared =
    "anywhere"``) is a weaker assumption: the variants stay PROVED, the faults COUNTEREXAMPLE,
    and the explicit engine explores more states than under the kept boundary."""
    kept = dataclasses.replace(small(name), inside=False)
    ab = dataclasses.replace(kept, inside=True)
    assert ab.floor == 0 < kept.floor == kept.hold
    wide = explicit_engine(ab)
    for engine in (wide, z3_engine(ab, depth=8), cpsat_engine(ab, depth=8)):
        assert engine.verdicts == EXPECTED[name], engine
        for prop, w in engine.witnesses.items():
            assert w is None or replays(ab, prop, w), (engine.engine, prop, w)
    if wide.figures["complete"]:
        assert wide.figures["states"] > explicit_engine(kept).figures["states"]


def test_the_anywhere_file_is_the_near_file_with_holders_anywhere() -> None:
    near = abstraction_of(load_model(MODELS / "coordination-yield-free-near.toml"))
    anywhere = abstraction_of(load_model(MODELS / "coordination-yield-free-near-anywhere.toml"))
    assert dataclasses.replace(near, inside=True) == anywhere and anywhere.bound == 395
    s = next(s for s in absn.initial_states(anywhere) if s[0].dest == s[1].dest)
    at = (dataclasses.replace(s[0], k=1), dataclasses.replace(s[1], k=1), *s[2:])
    # the leader is cleared; the second of its queue, holding, is pushed inside the boundary
    t = (dataclasses.replace(at[0], phase=CLEARED), dataclasses.replace(at[1], k=0),
         *at[2:])
    assert absn.is_step(anywhere, at, t) and not absn.is_step(near, at, t)
    assert t in set(successors(anywhere, at)) and absn.excluded(t)


@pytest.mark.parametrize("n", [3])
def test_the_solvers_decide_larger_fleets_alike(n: int) -> None:
    for name in ("coordination.toml", "mutants/coordination/reorder.toml"):
        ab = abstraction_of(load_model(MODELS / name), aircraft=n)
        assert z3_engine(ab).verdicts == cpsat_engine(ab).verdicts == EXPECTED[name]


def test_the_explicit_worst_case_is_within_the_stated_bound_and_rho_falls() -> None:
    ab = small("coordination.toml", 3)
    r = explicit_engine(ab)
    assert r.verdicts == {"exclusivity": P, "arrival": P}
    assert 0 < r.figures["worst_rounds"] <= ab.bound
    two = small("coordination.toml")
    todo, seen = list(absn.initial_states(two)), set()
    while todo:  # rho falls on every step the reference allows from every reachable state
        s = todo.pop()
        if s in seen or absn.leader(s) < 0:
            continue
        seen.add(s)
        for t in successors(two, s):
            assert rho(two, t) < rho(two, s), (s, t)
            todo.append(t)
    assert len(seen) > 100


def test_every_rule_label_occurs_in_every_encoding() -> None:
    from aamverify.coordination import abstraction, cpsat_engine, z3_engine

    for module in (abstraction, z3_engine, cpsat_engine):
        text = Path(module.__file__).read_text()
        missing = [c for c in RULES if c not in text]
        assert not missing, (module.__name__, missing)


def test_a_counterexample_that_does_not_replay_is_rejected() -> None:
    ab = abstraction_of(load_model(MODELS / "coordination.toml"))
    s0 = next(absn.initial_states(ab))
    teleport = tuple(dataclasses.replace(a, k=a.k - 2) for a in s0)  # two cells in one round
    bogus = EngineResult("z3", {"exclusivity": P, "arrival": X},
                         {"exclusivity": None, "arrival": Witness((s0, teleport), 0)}, 0.0, "")
    assert not replays(ab, "arrival", bogus.witnesses["arrival"])
    from aamverify.coordination import prove as prove_mod

    checked, bad = prove_mod._checked(ab, bogus)
    assert checked.verdicts["arrival"] == U and bad == ["z3 arrival"]


def test_the_rule_needs_two_engines_and_flags_contradictions() -> None:
    def r(engine: str, v: Verdict) -> EngineResult:
        return EngineResult(engine, {"arrival": v}, {"arrival": None}, 0.0, "")

    assert rule([r("z3", P)], ["arrival"]).verdict == U
    assert rule([r("z3", P), r("cpsat", U)], ["arrival"]).verdict == U
    assert rule([r("z3", P), r("cpsat", P)], ["arrival"]).verdict == P
    contra = rule([r("z3", P), r("cpsat", X)], ["arrival"])
    assert contra.verdict == X and not contra.agree


def test_prove_proves_the_variant_and_catches_both_mutants() -> None:
    m = load_model(MODELS / "coordination.toml")
    report = prove(m, abstraction_of(m))
    assert report.verdict == P and report.agree
    assert {p: v.decided_by for p, v in report.ruling.properties.items()} == {
        "exclusivity": ("z3", "cpsat"), "arrival": ("z3", "cpsat")}
    for name in ("occupied", "reorder"):
        m = load_model(MODELS / "mutants" / "coordination" / f"{name}.toml")
        report = prove(m, abstraction_of(m))
        assert report.verdict == X and report.agree and not report.rejected


def test_one_engine_alone_is_unknown_never_proved() -> None:
    m = load_model(MODELS / "coordination.toml")
    assert prove(m, abstraction_of(m), ("z3",)).verdict == U


@pytest.mark.parametrize("args, code", [
    ([], 0), (["--model", str(MODELS / "mutants" / "coordination" / "reorder.toml")], 1),
    (["--engine", "cpsat"], 3), (["--aircraft", "9"], 2), (["--reach", "3"], 2)])
def test_cli_exit_codes(args: list[str], code: int, capsys: pytest.CaptureFixture) -> None:
    assert main(["prove", "coordination", *args]) == code
    out = capsys.readouterr()
    if code in (0, 1, 3):
        assert out.out.startswith("prove coordination (")
        assert {0: "PROVED", 1: "COUNTEREXAMPLE", 3: "UNKNOWN"}[code] in out.out.splitlines()[0]


def test_cli_json(capsys: pytest.CaptureFixture) -> None:
    import json

    assert main(["prove", "coordination", "--json", "--model",
                 str(MODELS / "mutants" / "coordination" / "occupied.toml")]) == 1
    s = json.loads(capsys.readouterr().out)
    assert s["properties"]["exclusivity"]["verdict"] == "COUNTEREXAMPLE"
    assert s["properties"]["exclusivity"]["witness"]["rounds"]
    assert s["properties"]["arrival"]["verdict"] == "PROVED"


# --- the mapping of a flight's coordination log --------------------------------------------


def _log(*extra: Event) -> list[Event]:
    """Two aircraft bound for cell 9 (V0 first), V2 for cell 3: V1 holds until V0 arrives."""
    return [Event(0, 0, "depart", 0, 9), Event(0, 1, "depart", 1, 9),
            Event(0, 2, "depart", 2, 3), Event(200, 1, "hold"), Event(250, 0, "clear"),
            Event(280, 2, "clear"), Event(300, 0, "arrive"), *extra]


SEQ = abstraction_of(load_model(MODELS / "coordination.toml"))


def test_a_sequenced_log_maps_onto_a_run() -> None:
    got = map_events(SEQ, _log(Event(310, 1, "clear"), Event(330, 2, "arrive"),
                               Event(400, 1, "forced"), Event(420, 1, "arrive")))
    assert got.ok and got.complete
    assert got.snapshots[-1].stalls[1] == SEQ.stalls - 1  # V1 was the leader then
    assert [s.phase.get(1) for s in got.snapshots] == [None, 0, 0, 0, 0, 0, 0, 1, 1, 1, 2]


@pytest.mark.parametrize("extra, rule_id", [
    ((Event(260, 1, "clear"),), "C3"),  # into an occupied destination
    ((Event(310, 2, "reorder", rank=0),), "C1"),
    ((Event(320, 2, "arrive"), Event(330, 1, "hold")), "C4"),  # the leader holds for nothing
    (tuple(Event(310 + k, 1, "forced") for k in range(SEQ.stalls + 1)), "C4"),  # one too many
    ((Event(320, 0, "forced"),), "C6"),
])
def test_a_log_that_breaks_a_rule_names_it(extra: tuple[Event, ...], rule_id: str) -> None:
    got = map_events(SEQ, _log(*extra))
    assert not got.ok and got.violation.startswith(rule_id), got.violation
    assert not got.complete


def test_without_sequencing_a_shared_destination_is_no_violation() -> None:
    ab = abstraction_of(load_model(MODELS / "coordination-priority.toml"))
    assert map_events(ab, [Event(0, 0, "depart", 0, 9), Event(0, 1, "depart", 1, 9),
                           Event(5, 1, "arrive"), Event(9, 0, "arrive")]).complete
    assert map_events(SEQ, [Event(0, 0, "depart", 0, 9), Event(5, 0, "arrive")]).violation \
        .startswith("C6")


def test_craft_states_are_hashable_values() -> None:
    assert Craft(0, 0, 0, 4, 1) == Craft(0, 0, 0, 4, 1)
    assert len({Craft(0, 0, 0, 4, 1), Craft(0, 0, 0, 4, 1)}) == 1


def test_the_stalls13_file_is_variant_i_with_more_stalls_proved_in_full() -> None:
    """The file under which every flight of (i) maps (tests/test_coordination_rows.py): (i)'s
    rules with ``leader_stalls`` 13, PROVED at full size by Z3 and CP-SAT with the bound that
    grows with it (395 to 503 rounds)."""
    home, more = (load_model(MODELS / n) for n in ("coordination-yield-home.toml",
                                                     "coordination-yield-home-stalls13.toml"))
    assert dataclasses.replace(home.coordination, leader_stalls=13) == more.coordination
    a, b = abstraction_of(home), abstraction_of(more)
    assert dataclasses.replace(a, stalls=13) == b and (a.bound, b.bound) == (395, 503)
    assert z3_engine(b).verdicts == cpsat_engine(b).verdicts == {"exclusivity": P, "arrival": P}
