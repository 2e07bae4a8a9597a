"""The Z3 engine agrees with the explicit engine (the numba kernel) on small families, on
single configurations drawn by Hypothesis, and finds every seeded mutant."""

from __future__ import annotations

import dataclasses
import functools
from pathlib import Path

import numpy as np
import pytest
import z3
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from aamverify.collaborative import configs as cfg
from aamverify.collaborative.bounded import z3_engine as ze
from aamverify.collaborative.explicit import engine as xe
from aamverify.collaborative.explicit import instance as xi
from aamverify.collaborative.explicit import semantics as sem
from aamverify.collaborative.protocol import load_protocol
from aamverify.scenarios import Mission, Scenario, UniformFamily
from aamverify.verdict import Verdict

MODELS = Path(__file__).resolve().parent.parent / "models"
FAITHFUL = MODELS / "collaborative.toml"
SAFE = MODELS / "collaborative-safe.toml"


def with_aircraft(protocol, n):
    m = protocol.model
    return dataclasses.replace(
        protocol, model=dataclasses.replace(m, aircraft=dataclasses.replace(m.aircraft, count=n)))


def one_row(configs, w):
    return dataclasses.replace(configs, attempts=configs.attempts[w:w + 1],
                               timing_names=configs.timing_names[w:w + 1])


def expected(protocol, configs):
    e = xe.explore(protocol, configs.missions, configs.attempts, configs.is_intruder,
                         configs.ranks, configs.plans)
    return {p: Verdict.COUNTEREXAMPLE if np.isin(e.status, k).any() else Verdict.PROVED
            for p, k in ze.KINDS.items()}


def replay(protocol, configs, wit):
    """Replay a witness with the explicit engine; its first violation's property."""
    sc = Scenario(tuple(Mission(o, d) for o, d in wit["missions"]),
                  intruder=bool(configs.is_intruder[-1]))
    att = configs.attempts[wit["timing"]]
    offs = tuple(int(x) for x in att[:, 0])
    plans = None
    if configs.plans is not None:
        row = next(s for s in range(configs.count)
                   if configs.missions[s].tolist() == wit["missions"])
        plans = tuple(tuple(int(c) for c in p if c >= 0) for p in configs.plans[row])
    phase = "interleaved"
    if configs.is_intruder[-1]:
        phase = configs.timing_names[wit["timing"]].split()[-1]
    inst = xi.instance(protocol, sc, offsets=offs[:sc.n_aircraft - sc.intruder],
                             ranks=configs.ranks[wit["priority"]], plans=plans, phase=phase)
    status, _ = xe.play(protocol, inst)
    return sem.PROPERTY_OF.get(int(status))


def test_family_constraint_counts_the_family():
    p = with_aircraft(load_protocol(SAFE), 2)
    c = cfg.build(p, "collab_u")
    enc, _ = ze.encoding(p, c, 0, 0)
    s = z3.Solver()
    s.add(*[z3.ULT(m, len(enc.mission_table)) for m in enc.m], *ze.uniform_family(enc, c.family))
    count = 0
    while s.check() == z3.sat:
        model = s.model()
        s.add(z3.Or([m != model.eval(m) for m in enc.m]))
        count += 1
    assert count == UniformFamily(c.family.lattice, 2).count == c.count


@pytest.mark.slow
@pytest.mark.parametrize("path", [SAFE], ids=["safe"])
def test_two_aircraft_slice_agrees_with_explicit(path):
    # the whole 2-aircraft family takes 20 s to over 2 min per timing row: a 120-scenario slice
    p = with_aircraft(load_protocol(path), 2)
    c = one_row(cfg.build(p, "collab_u", ids=np.arange(0, 1050, 7)[:120]), 0)
    res = ze.check(p, c, 300)
    assert res.verdicts == expected(p, c)
    assert "termination, legality: 1 BMC queries" in res.detail  # one query covers the slice


@functools.cache
def _built(faithful, w):
    p = with_aircraft(load_protocol(FAITHFUL if faithful else SAFE), 3)
    return p, ze.encoding(p, cfg.build(p, "collab_u", ids=np.array([0])), w, 0)


@pytest.mark.slow
@settings(max_examples=15, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(s=st.integers(0, 13839), w=st.sampled_from([0, 9]), faithful=st.booleans())
def test_single_configurations_agree_with_the_kernel(s, w, faithful):
    # three aircraft; the faithful protocol's first stuck play is scenario 820 under row 9
    p, built = _built(faithful, w)
    c = cfg.build(p, "collab_u", ids=np.array([s]))
    status, _ = xe.play(p, xi.instance(
        p, c.family.unrank(s), offsets=tuple(int(x) for x in c.attempts[w, :, 0])))
    assert ze.first_violation(p, c, 0, w, 0, built) == status


@pytest.mark.slow
def test_faithful_stuck_is_found_with_three_aircraft():
    p = with_aircraft(load_protocol(FAITHFUL), 3)
    c = one_row(cfg.build(p, "collab_u", ids=np.array([819, 820, 821])), 9)
    res = ze.check(p, c, 120)
    assert res.verdicts == expected(p, c)
    assert res.verdicts["termination"] == Verdict.COUNTEREXAMPLE
    assert replay(p, c, res.witnesses["termination"]) == "termination"


# Each mutant on a cheap slice where the explicit engine shows its fault: (file, aircraft,
# set, scenario ids, timing row).
MUTANTS = {
    "early-release": (2, "collab_u", range(0, 4), 1),
    "edge-off": (2, "collab_u", range(226, 230), 0),
    "leave-lattice": (2, "collab_u", range(28, 32), 2),
    "non-neighbour": (2, "collab_u", range(0, 2), 0),
    "hover": (3, "collab_u", range(0, 2), 0),
    "intruder-no-wait": (4, "collab_rec", range(216, 243), 0),
    "silent-rescue": (4, "collab_rec", range(21006 // 27 * 27, 21006 // 27 * 27 + 27), 0),
}


def test_every_mutant_file_is_covered():
    assert {f.stem for f in (MODELS / "mutants").glob("*.toml")} == set(MUTANTS)


#: Over 10 s each on the shared 2-core machine: slow (CI runs them; the others stay in the loop).
SLOW_MUTANTS = {"hover", "intruder-no-wait", "non-neighbour", "silent-rescue"}


@pytest.mark.parametrize("name", [pytest.param(n, marks=pytest.mark.slow) if n in SLOW_MUTANTS
                                  else n for n in sorted(MUTANTS)])
def test_mutant_is_found_with_a_replayable_witness(name):
    n, set_name, ids, w = MUTANTS[name]
    p = with_aircraft(load_protocol(MODELS / "mutants" / f"{name}.toml"), n)
    c = one_row(cfg.build(p, set_name, ids=np.array(list(ids))), w)
    want = expected(p, c)
    assert Verdict.COUNTEREXAMPLE in want.values()
    res = ze.check(p, c, 300)
    assert res.verdicts == want
    for prop, wit in res.witnesses.items():
        assert (wit is None) == (want[prop] == Verdict.PROVED)
        if wit:
            assert replay(p, c, wit) == prop


def test_tiny_time_limit_is_unknown():
    p = with_aircraft(load_protocol(SAFE), 2)
    c = cfg.build(p, "collab_u")
    res = ze.check(p, c, 0.01)
    assert all(v == Verdict.UNKNOWN for v in res.verdicts.values())
    assert res.witnesses == dict.fromkeys(ze.PROPERTIES)
