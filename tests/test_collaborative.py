"""The Collaborative protocol's executable semantics, timing reduction, mutants and traces."""

from __future__ import annotations

import dataclasses
import glob
import json
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from aamverify.cli import main
from aamverify.collaborative import configs
from aamverify.collaborative.configs import Play
from aamverify.collaborative.explicit import engine as xe
from aamverify.collaborative.explicit import instance as xi
from aamverify.collaborative.explicit import semantics as sem
from aamverify.collaborative.explicit.engine import KIND_CODES
from aamverify.collaborative.explicit.trace import read_trace, write_trace
from aamverify.collaborative.protocol import load_protocol
from aamverify.collaborative.prove import prove, trace_of
from aamverify.errors import InputError
from aamverify.scenarios import Mission, Scenario

ROOT = Path(__file__).resolve().parents[1]
FAITHFUL = ROOT / "models" / "collaborative.toml"
SAFE = ROOT / "models" / "collaborative-safe.toml"
MUTANTS = sorted(glob.glob(str(ROOT / "models" / "mutants" / "*.toml")))
MUTANT_SLICE = np.arange(0, 373_680, 211)


@pytest.fixture(scope="module")
def faithful():
    return load_protocol(FAITHFUL)


@pytest.fixture(scope="module")
def safe():
    return load_protocol(SAFE)


def _play(protocol, missions, offsets=None, ranks=None):
    sc = Scenario(tuple(Mission(o, d) for o, d in missions))
    return xe.play(protocol, xi.instance(protocol, sc, offsets, ranks))


def _holds(log, q):
    """(aircraft, cell, start, end) of every hold, rebuilt from the log alone."""
    out = []
    for e in log:
        if e[2] == sem.ENTER:
            out.append((int(e[1]), int(e[3]), int(e[0]), int(e[0]) + q))
    return out


def _assert_exclusive(log, q):
    holds = _holds(log, q)
    for a, (i, c, s, e) in enumerate(holds):
        for j, d, s2, e2 in holds[a + 1:]:
            assert not (i != j and c == d and s < e2 and s2 < e), (i, j, c, s, s2)


# --- the step function on hand-built cases -----------------------------------------------------

def test_head_on_pair_is_separated_and_the_lower_priority_aircraft_gives_way(faithful):
    status, log = _play(faithful, [(7, 13), (13, 7)])  # N to S and S to N through the centre
    assert status == sem.OK
    _assert_exclusive(log, 4)
    arrive = {int(e[1]): int(e[0]) for e in log if e[2] == sem.ARRIVE}
    assert arrive[0] == 16  # V0 flies its 4 cells undisturbed
    assert arrive[1] >= 16


def test_same_destination_pair_arrives_one_after_the_other(faithful):
    status, log = _play(faithful, [(7, 13), (11, 13)])
    assert status == sem.OK
    _assert_exclusive(log, 4)
    arrive = sorted(int(e[0]) for e in log if e[2] == sem.ARRIVE)
    assert arrive[1] - arrive[0] >= 4  # never in the destination together


def test_blocked_low_priority_aircraft_takes_its_next_best_cell(faithful):
    # V0 7->13 and V1 9->15 both prefer the same ring-1 cell at their first request.
    status, log = _play(faithful, [(7, 13), (9, 15)])
    assert status == sem.OK
    reserves = [(int(e[1]), int(e[3])) for e in log if e[2] == sem.RESERVE and e[0] == 0]
    first = dict(reserves)
    assert first[0] != first[1]
    tb = xi.tables_of(faithful)
    assert tb.distance[9, first[1]] == 1  # still a neighbour of V1's origin


def test_a_stuck_aircraft_really_had_every_neighbour_taken(faithful):
    """The faithful protocol's stuck verdicts are genuine: rebuild, from the trace alone, what
    was reserved when the aircraft got stuck."""
    fam = configs.build(faithful, "collab_u", ids=np.arange(9000, 11000)).family
    found = 0
    for sid in range(9000, 11000):
        status, log = _play(faithful, [(m.origin, m.destination)
                                       for m in fam.unrank(sid).missions], (0, 0, 0, 0))
        if status != sem.STUCK:
            continue
        found += 1
        tick, who, cell = int(log[-1, 0]), int(log[-1, 1]), int(log[-1, 3])
        reserved = {}
        for e in log[:-1]:
            if e[2] == sem.RESERVE:
                reserved[int(e[1])] = int(e[3])
            elif e[2] == sem.ENTER:
                reserved.pop(int(e[1]), None) if reserved.get(int(e[1])) == e[3] else None
        tb = xi.tables_of(faithful)
        lattice_nbrs = {int(x) for x in tb.candidates[cell] if x >= 0 and tb.inside[x]}
        taken = {c for a, c in reserved.items() if a != who}
        assert lattice_nbrs <= taken, (sid, tick, lattice_nbrs, taken)
    assert found > 0


# --- the timing reduction ----------------------------------------------------------------------

@settings(max_examples=60, deadline=None)
@given(sid=st.integers(0, 122_414), offs=st.lists(st.integers(0, 999), min_size=4, max_size=4))
def test_real_offsets_behave_like_their_weak_order(faithful, sid, offs):
    """Offsets on a 1,000-tick grid play the same events as their weak order at 4 ticks."""
    fine = dataclasses.replace(faithful, timing=dataclasses.replace(faithful.timing,
                                                                    ticks_per_cell=1000))
    fam = configs.build(faithful, "collab_u", ids=np.array([0])).family
    missions = [(m.origin, m.destination) for m in fam.unrank(sid).missions]
    ranks = sorted(set(offs))
    order = tuple(ranks.index(o) for o in offs)
    s1, log1 = _play(fine, missions, tuple(offs))
    s2, log2 = _play(faithful, missions, order)
    assert s1 == s2

    def coarse(e):
        # an event happens at the boundary of the aircraft whose event it is part of
        b = next(b for b in range(4) if (int(e[0]) - offs[b]) % 1000 == 0)
        return (order[b] + 4 * ((int(e[0]) - offs[b]) // 1000), int(e[1]), int(e[2]),
                int(e[3]), int(e[4]))

    assert [coarse(e) for e in log1] == [tuple(int(x) for x in e) for e in log2]


# --- whole sets, mutants, traces ---------------------------------------------------------------

@pytest.mark.slow
def test_safe_variant_has_no_violation_on_a_slice_of_both_sets(safe):
    for name, ids in (("collab_u", np.arange(0, 122_415, 97)),
                      ("collab_rec", np.arange(0, 373_680, 499))):
        report = prove(safe, name, ("explicit",), ids=ids)
        explicit = report.results[0]
        assert explicit.engine == "explicit"
        assert str(explicit.verdict) == "PROVED", report.summary()
        # one engine alone proves nothing under the verdict rule: UNKNOWN, naming the others
        assert str(report.verdict) == "UNKNOWN"
        assert report.summary()["properties"]["exclusivity"]["parts"]["exclusivity"][
            "missing"] == ["lockstep", "z3", "cpsat"]


@pytest.mark.slow  # 2,000 configurations x 75 timings explored, then replayed by the reference
def test_faithful_variant_gets_stuck(faithful):
    report = prove(faithful, "collab_u", ("explicit",), ids=np.arange(9000, 11000))
    # the stuck plays are confirmed by the reference interpreter's replay: two engines
    assert str(report.verdict_of("termination")) == "COUNTEREXAMPLE"
    assert report.ruling.parts["no-stuck"].decided_by == ("explicit", "reference")
    assert str(report.results[0].verdicts["exclusivity"]) == "PROVED"
    assert str(report.verdict_of("exclusivity")) == "UNKNOWN"  # the explicit engine alone


@pytest.mark.parametrize("path", MUTANTS, ids=lambda p: Path(p).stem)
def test_every_mutant_is_caught_by_the_explicit_engine(path, tmp_path):
    mutant = load_protocol(path)
    report = prove(mutant, "collab_rec", ("explicit",), ids=MUTANT_SLICE,
                   out_dir=tmp_path)
    assert str(report.verdict) == "COUNTEREXAMPLE"
    # each exported counterexample replays to the same violation
    for paths in report.exported.values():
        for p in paths:
            trace, recorded = read_trace(p)
            assert trace.to_json()["events"] == recorded
            assert trace.violated is not None


@pytest.mark.parametrize("path", MUTANTS, ids=lambda p: Path(p).stem)
def test_every_mutant_is_caught_by_the_lockstep_engine(path):
    """The lockstep interpreter, run on the same slice without the kernel, breaks exactly the
    properties the explicit engine breaks (its counterexamples confirmed by the reference's
    replay)."""
    mutant = load_protocol(path)
    report = prove(mutant, "collab_rec", ("lockstep",), ids=MUTANT_SLICE)
    lockstep = report.results[0]
    assert lockstep.engine == "lockstep" and str(report.verdict) == "COUNTEREXAMPLE"
    cfg = configs.build(mutant, "collab_rec", ids=MUTANT_SLICE)
    ex = xe.explore(mutant, cfg.missions, cfg.attempts, cfg.is_intruder, cfg.ranks, cfg.plans)
    kernel = {p for p, codes in KIND_CODES.items() if np.isin(ex.status, codes).any()}
    assert {p for p, v in lockstep.verdicts.items() if str(v) == "COUNTEREXAMPLE"} == kernel


def test_mutant_files_differ_from_the_safe_file_in_one_rule(safe):
    for path in MUTANTS:
        rules = load_protocol(path).rules
        diff = [k for k, v in rules.__dict__.items()
                if k != "name" and v != getattr(safe.rules, k)]
        assert len(diff) == 1, (path, diff)


def test_trace_export_and_replay_through_the_cli(faithful, tmp_path, capsys):
    cfg = configs.build(faithful, "collab_u", ids=np.array([9841]))
    trace = trace_of(faithful, cfg, Play(0, 0, 0), ids=np.array([9841]))
    assert trace.violated == "termination"
    path = tmp_path / "t.json"
    write_trace(trace, path)
    assert main(["simulate", "collaborative", "--trace", str(path)]) == 1
    assert "the same violation" in capsys.readouterr().err
    data = json.loads(path.read_text())
    data["events"][3]["cell"] = 0  # tamper: the replay must notice
    path.write_text(json.dumps(data))
    assert main(["simulate", "collaborative", "--trace", str(path)]) == 2
    assert "DIFFER" in capsys.readouterr().err


def test_simulate_prints_a_trace_and_json(capsys):
    assert main(["simulate", "collaborative", "--scenario", "0", "--model", str(SAFE),
                 "--offsets", "0,10.5,10.5,80"]) == 0
    out = capsys.readouterr().out
    assert "arrive" in out and "offsets (ticks) 0,1,1,2" in out
    assert main(["simulate", "collaborative", "--scenario", "5", "--set", "collab_rec",
                 "--model", str(SAFE), "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["aircraft"][3]["role"] == "intruder" and data["aircraft"][0]["plan"]


# --- bad input ---------------------------------------------------------------------------------

def _variant(tmp_path, old, new, name="bad.toml"):
    text = FAITHFUL.read_text().replace(old, new)
    (tmp_path / "paper.toml").write_text((ROOT / "models" / "paper.toml").read_text())
    path = tmp_path / name
    path.write_text(text)
    return path


def test_unknown_priority_rule_is_one_clear_error(tmp_path, capsys):
    path = _variant(tmp_path, 'priority = "by-id"', 'priority = "by-age"')
    with pytest.raises(InputError, match=r"priority.*by-age.*by-id"):
        load_protocol(path)
    assert main(["prove", "collaborative", "--model", str(path)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "priority" in err and "Traceback" not in err


def test_negative_wait_time_is_one_clear_error(tmp_path, capsys):
    path = _variant(tmp_path, "", "")
    paper = tmp_path / "paper.toml"
    paper.write_text(paper.read_text().replace("retry_wait_s = 40.0", "retry_wait_s = -5.0"))
    assert main(["simulate", "collaborative", "--scenario", "0", "--model", str(path)]) == 2
    err = capsys.readouterr().err
    assert "retry_wait_s" in err and ">= 0" in err and err.count("\n") == 1


def test_mission_off_the_lattice_is_one_clear_error(faithful, tmp_path, capsys):
    cfg = configs.build(faithful, "collab_u", ids=np.array([3]))
    path = tmp_path / "t.json"
    write_trace(trace_of(faithful, cfg, Play(0, 0, 0), ids=np.array([3])), path)
    data = json.loads(path.read_text())
    data["aircraft"][1]["destination"] = 99
    path.write_text(json.dumps(data))
    assert main(["simulate", "collaborative", "--trace", str(path)]) == 2
    err = capsys.readouterr().err
    assert "off the lattice" in err and err.count("\n") == 1


def test_bad_flags_are_one_clear_error(capsys):
    assert main(["simulate", "collaborative", "--scenario", "0", "--offsets", "0,1,2"]) == 2
    assert "4 offsets" in capsys.readouterr().err
    assert main(["simulate", "collaborative", "--scenario", "0", "--set", "strategic_u"]) == 2
    assert "allowed collab_u, collab_rec" in capsys.readouterr().err
    assert main(["prove", "collaborative", "--set", "daa_u0.66nmi"]) == 2


def test_kinds_cover_every_violation_once():
    kinds = [k for ks in KIND_CODES.values() for k in ks]
    assert sorted(kinds) == sorted(sem.PROPERTY_OF)


def test_agreement_counts_contradictions_not_unknowns():
    from aamverify.collaborative.prove import CollaborativeReport
    from aamverify.collaborative.result import EngineResult
    from aamverify.verdict import Verdict

    def res(engine, term):
        v = {"exclusivity": Verdict.PROVED, "termination": term, "legality": Verdict.PROVED}
        return EngineResult(engine, v, dict.fromkeys(v), 1, 0.0, "")

    def report(*results):
        return CollaborativeReport(None, None, results, None)

    r = report(res("explicit", Verdict.PROVED), res("z3", Verdict.UNKNOWN))
    assert r.agree and r.verdict == Verdict.UNKNOWN
    assert r.undecided() == {"termination": ["z3"]}
    r = report(res("explicit", Verdict.PROVED), res("cpsat", Verdict.COUNTEREXAMPLE))
    assert not r.agree
    assert report(res("explicit", Verdict.PROVED), res("z3", Verdict.PROVED)).verdict == \
        Verdict.PROVED
