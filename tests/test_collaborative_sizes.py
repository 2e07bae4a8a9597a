"""The Collaborative protocol on other lattices and fleets: sizes, the timing reduction there,
bad sizes, traces of another size."""

from __future__ import annotations

import dataclasses
import itertools
import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from aamverify.cli import main
from aamverify.collaborative.explicit import engine as xe
from aamverify.collaborative.explicit import instance as xi
from aamverify.collaborative.explicit.trace import make_trace, read_trace, write_trace
from aamverify.collaborative.protocol import AIRCRAFT, RADII, load_protocol
from aamverify.collaborative.timing import weak_order_array, weak_orders
from aamverify.errors import InputError
from aamverify.scenarios import family_of

ROOT = Path(__file__).resolve().parents[1]
FAITHFUL = ROOT / "models" / "collaborative.toml"
SAFE = ROOT / "models" / "collaborative-safe.toml"
FINE = 100_000  # ticks per cell time of the "real" play


def _fubini(n: int) -> int:
    """Ordered set partitions of n elements, by the recurrence a(n) = sum C(n,k) a(n-k)."""
    a = [1]
    for m in range(1, n + 1):
        a.append(sum(math.comb(m, k) * a[m - k] for k in range(1, m + 1)))
    return a[n]


@pytest.mark.parametrize("n", range(0, 7))
def test_weak_orders_are_every_surjective_ranking_once(n):
    brute = sorted(r for r in itertools.product(range(n), repeat=n)
                   if set(r) == set(range(len(set(r)))))
    assert list(weak_orders(n)) == brute


def test_weak_orders_count_the_fubini_numbers_up_to_eight():
    for n in range(1, 9):
        arr = weak_order_array(n)
        assert arr.shape == (_fubini(n), n)
        assert len({tuple(r) for r in arr.tolist()}) == len(arr)


@pytest.mark.parametrize("n", AIRCRAFT)
def test_every_rank_stays_below_one_cell_time(n):
    """The reduction's soundness condition, for every fleet size allowed."""
    for path in (SAFE, FAITHFUL):
        p = load_protocol(path, aircraft=n)
        assert p.ticks.q >= p.timing.ticks_per_cell
        assert int(weak_order_array(n).max()) < p.ticks.q


def _protocol(path: Path, radius: int, n: int):
    return load_protocol(path, radius=radius, aircraft=n)


@st.composite
def _real_offsets(draw, n: int, cell_s: float):
    """n real offsets in [0, T), with ties: each is one of a few distinct reals."""
    pool = draw(st.lists(st.floats(0.0, cell_s, exclude_max=True, allow_nan=False),
                         min_size=1, max_size=n, unique=True))
    return [pool[draw(st.integers(0, len(pool) - 1))] for _ in range(n)]


@settings(max_examples=40, deadline=None)
@given(data=st.data(), radius=st.sampled_from((2, 3)), n=st.integers(2, 8),
       safe=st.booleans())
def test_real_offsets_behave_like_their_weak_order_at_every_size(data, radius, n, safe):
    """Real offsets (resolved to 1e5 ticks per cell time) play the same events as their weak
    order at the protocol's Q, for every fleet size up to 8 on R = 2 and 3."""
    coarse_p = _protocol(SAFE if safe else FAITHFUL, radius, n)
    q = coarse_p.ticks.q
    fine_p = dataclasses.replace(coarse_p, timing=dataclasses.replace(coarse_p.timing,
                                                                      ticks_per_cell=FINE))
    assert fine_p.ticks.q == FINE
    family = family_of(coarse_p.model, "collab_u")
    scenario = family.unrank(data.draw(st.integers(0, family.count - 1), label="scenario"))
    cell_s = coarse_p.model.cell_time_s
    reals = data.draw(_real_offsets(n, cell_s), label="offsets_s")
    offs = [min(FINE - 1, int(x / cell_s * FINE)) for x in reals]
    distinct = sorted(set(offs))
    order = tuple(distinct.index(o) for o in offs)
    assert order in weak_orders(n)
    s1, log1 = xe.play(fine_p, xi.instance(fine_p, scenario, tuple(offs)))
    s2, log2 = xe.play(coarse_p, xi.instance(coarse_p, scenario, order))
    assert s1 == s2

    def coarse(e):
        b = next(b for b in range(n) if (int(e[0]) - offs[b]) % FINE == 0)
        return (order[b] + q * ((int(e[0]) - offs[b]) // FINE), int(e[1]), int(e[2]),
                int(e[3]), int(e[4]))

    assert len(log1) == len(log2) > 0
    assert [coarse(e) for e in log1] == [tuple(int(x) for x in e) for e in log2]


@pytest.mark.parametrize("radius", RADII)
def test_a_resized_protocol_has_the_lattice_and_fleet_asked_for(radius):
    p = load_protocol(SAFE, radius=radius, aircraft=5)
    assert p.model.airspace.radius == radius and p.model.aircraft.count == 5
    assert p.model.airspace.excursion_factor > radius
    fam = family_of(p.model, "collab_u")
    assert fam.n_aircraft == 5 and len(fam.lattice.outer_cells) == 6 * radius
    rec = family_of(p.model, "collab_rec")
    assert rec.n_aircraft == 5


@pytest.mark.parametrize(("flag", "value", "allowed"),
                         [("--radius", "5", "2..4"), ("--radius", "1", "2..4"),
                          ("--aircraft", "9", "2..8"), ("--aircraft", "1", "2..8")])
@pytest.mark.parametrize("command", ["prove", "check", "simulate"])
def test_a_size_out_of_range_is_one_clear_error(command, flag, value, allowed, capsys):
    args = [command, "collaborative", flag, value]
    if command == "simulate":
        args += ["--scenario", "0"]
    assert main(args) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and flag in err[0] and allowed in err[0]


def test_a_model_file_of_a_size_out_of_range_is_one_clear_error(tmp_path):
    text = (ROOT / "models" / "paper.toml").read_text(encoding="utf-8")
    text = text.replace("radius = 2\n", "radius = 5\n", 1)
    text = text.replace("excursion_factor = 2.6", "excursion_factor = 5.6")
    (tmp_path / "paper.toml").write_text(text, encoding="utf-8")
    proto = tmp_path / "p.toml"
    proto.write_text(SAFE.read_text(encoding="utf-8"), encoding="utf-8")
    with pytest.raises(InputError, match=r"\[airspace\] radius = 5: allowed 2\.\.4"):
        load_protocol(proto)
    # the override brings it back into range
    assert load_protocol(proto, radius=3).model.airspace.radius == 3


def test_a_trace_of_another_size_replays_to_the_same_events(tmp_path):
    p = load_protocol(FAITHFUL, radius=3, aircraft=6)
    fam = family_of(p.model, "collab_u")
    sid = fam.count // 3
    inst = xi.instance(p, fam.unrank(sid), (0, 1, 1, 2, 3, 5))
    trace = make_trace(p, "collab_u", sid, "offsets 0,1,1,2,3,5", inst)
    path = tmp_path / "t.json"
    write_trace(trace, path)
    again, recorded = read_trace(path)
    assert again.protocol.model.airspace.radius == 3
    assert again.protocol.model.aircraft.count == 6
    assert again.to_json()["events"] == recorded
    assert np.array_equal(again.events, trace.events)


def test_simulate_plays_a_configuration_of_another_size(capsys):
    assert main(["simulate", "collaborative", "--model", str(SAFE), "--radius", "3",
                 "--aircraft", "6", "--scenario", "12345", "--offsets",
                 "0,10,10,20.5,30,89"]) == 0
    out = capsys.readouterr().out
    assert "V5" in out and "6 ticks per cell time" in out
