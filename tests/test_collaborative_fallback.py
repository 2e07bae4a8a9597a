"""The bounded search that stands in for enumeration on sets too large to play in full: it
finds the seeded faults, it is UNKNOWN (exit 3) when it finds nothing, never PROVED."""

from __future__ import annotations

import glob
from pathlib import Path

import numpy as np
import pytest

from aamverify.cli import main
from aamverify.collaborative.bounded_fallback import drawn_violations, plan, set_plays
from aamverify.collaborative.explicit.trace import read_trace
from aamverify.collaborative.protocol import load_protocol
from aamverify.collaborative.prove import prove
from aamverify.verdict import Verdict

ROOT = Path(__file__).resolve().parents[1]
SAFE = ROOT / "models" / "collaborative-safe.toml"
MUTANTS = sorted(glob.glob(str(ROOT / "models" / "mutants" / "*.toml")))


def test_a_set_within_the_budget_is_played_in_full():
    p = load_protocol(SAFE)
    count, rows, orders = set_plays(p, "collab_u", "file")
    assert count * rows * orders == 122_415 * 75
    assert plan(p, "collab_u", "file", max_plays=count * rows) is None
    ids = plan(p, "collab_u", "file", max_plays=count * rows - 1, seed=3)
    assert ids is not None and 0 < len(ids) < count
    assert np.array_equal(ids, plan(p, "collab_u", "file", max_plays=count * rows - 1, seed=3))


def test_a_set_beyond_the_budget_is_searched_and_never_proved():
    p = load_protocol(SAFE, radius=3, aircraft=4)
    report = prove(p, "collab_u", ("explicit",), max_plays=30_000, examples=12, seed=1)
    assert report.search is not None
    c = report.summary()["coverage"]
    assert not c["whole_set"] and c["set_configurations"] == report.search.total
    assert c["configurations"] == len(report.search.sample) < report.search.total
    assert c["plays"] <= 30_000 + c["timings"] * len(report.search.found)
    assert report.search.drawn >= 12
    explicit = report.results[0]
    assert Verdict.PROVED not in explicit.verdicts.values()
    assert Verdict.PROVED not in explicit.parts.values()
    assert "not a proof" in explicit.detail
    assert report.verdict == Verdict.UNKNOWN


def test_the_search_is_unknown_with_exit_3_and_says_what_it_searched(capsys, tmp_path):
    code = main(["prove", "collaborative", "--model", str(SAFE), "--radius", "3",
                 "--aircraft", "4", "--max-plays", "5000", "--examples", "0",
                 "--out-dir", str(tmp_path)])
    out = capsys.readouterr().out
    assert code == 3
    assert "searches    a bounded search, not the set" in out
    assert "R = 3 (37 cells), 4 aircraft" in out
    assert "PROVED" not in out.replace("UNKNOWN", "")


#: the property each seeded fault breaks, and where the search looks for it at R = 3:
#: collab_rec for the intruder's fault; collab_u with six aircraft for the rest (a rescue, the
#: silent-rescue fault's trigger, is rare with fewer)
TARGET = {"edge-off": "exclusivity", "early-release": "exclusivity",
          "silent-rescue": "exclusivity", "intruder-no-wait": "exclusivity",
          "non-neighbour": "legality", "leave-lattice": "legality", "hover": "legality"}
WHERE = {"intruder-no-wait": ("collab_rec", 4, 4_000)}
DEFAULT_WHERE = ("collab_u", 6, 50_000)


def _search(protocol, set_name, budget, out_dir):
    return prove(protocol, set_name, ("explicit",), max_plays=budget, examples=0, seed=0,
                 out_dir=out_dir)


@pytest.mark.slow  # 95 s in all on the loaded 2-core machine (75 s the intruder's, planning)
@pytest.mark.parametrize("path", MUTANTS, ids=lambda p: Path(p).stem)
def test_the_bounded_search_catches_every_mutant_at_r3(path, tmp_path):
    """Every seeded fault on R = 3, by the search of a sample (the sets have 97.7 million
    and 154 trillion plays): the mutant breaks the property it attacks, which the safe file
    does not break on the same sample."""
    stem = Path(path).stem
    set_name, n, budget = WHERE.get(stem, DEFAULT_WHERE)
    prop = TARGET[stem]
    mutant = _search(load_protocol(path, radius=3, aircraft=n), set_name, budget, tmp_path)
    baseline = _search(load_protocol(SAFE, radius=3, aircraft=n), set_name, budget, None)
    assert mutant.search is not None
    assert np.array_equal(mutant.search.sample, baseline.search.sample)
    assert mutant.verdict_of(prop) == Verdict.COUNTEREXAMPLE, mutant.summary()["explicit"]
    replayed = next(r for r in mutant.results if r.engine == "reference")
    assert replayed.verdicts[prop] == Verdict.COUNTEREXAMPLE  # the interpreter reproduced it
    assert baseline.results[0].verdicts[prop] == Verdict.UNKNOWN  # searched, nothing found
    assert mutant.exported.get(prop)
    for paths in mutant.exported.values():
        for p in paths:
            trace, recorded = read_trace(p)
            assert trace.to_json()["events"] == recorded and trace.violated is not None
            assert trace.protocol.model.airspace.radius == 3


def test_hypothesis_draws_find_a_seeded_fault_on_their_own():
    mutant = load_protocol(ROOT / "models" / "mutants" / "non-neighbour.toml", radius=3,
                           aircraft=5)
    drawn, found = drawn_violations(mutant, "collab_u", examples=30, seed=2)
    assert drawn > 0 and found  # drawn counts the shrinking plays too
    report = prove(mutant, "collab_u", ("explicit",), ids=np.array(found))
    assert report.results[0].verdicts["legality"] == Verdict.COUNTEREXAMPLE


def test_hypothesis_draws_find_nothing_in_the_safe_file_where_the_sample_does_not():
    p = load_protocol(SAFE, radius=3, aircraft=3)
    drawn, found = drawn_violations(p, "collab_u", examples=15, seed=0)
    assert drawn >= 15 and found == ()
