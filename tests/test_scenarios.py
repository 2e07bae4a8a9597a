"""Scenario families: the paper's counts, rank/unrank, iteration order, symmetry."""

from itertools import combinations

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from aamverify.airspace import HexLattice
from aamverify.errors import InputError
from aamverify.scenarios import (
    PAPER_RECOVERY_COUNT,
    PAPER_UNIFORM_COUNT,
    Mission,
    RecoveryFamily,
    Scenario,
    UniformFamily,
    missions,
)

PAPER = UniformFamily(HexLattice(2))


def test_paper_uniform_count_is_122415():
    assert len(PAPER.missions) == 48
    assert PAPER.count == PAPER_UNIFORM_COUNT == 122_415


def test_recovery_rules_and_the_papers_figure():
    lat = HexLattice(2)
    opposite = RecoveryFamily(lat, "opposite")
    assert opposite.regular.count == 13_840
    assert opposite.count == PAPER_RECOVERY_COUNT == 13_840 * 27
    assert RecoveryFamily(lat, "any-other-origin").count == 489_660 == 4 * 122_415
    with pytest.raises(InputError, match="allowed 'opposite'"):
        RecoveryFamily(lat, "nearest")


def brute_force(lat, n, dmin):
    ms = missions(lat, dmin)
    return [c for c in combinations(ms, n) if len({m.origin for m in c}) == n]


@pytest.mark.parametrize("radius,n", [(2, 1), (2, 2), (2, 3), (3, 2), (4, 1), (2, 8)])
def test_count_and_order_match_brute_force(radius, n):
    lat = HexLattice(radius)
    fam = UniformFamily(lat, n)
    expected = brute_force(lat, n, 4) if n <= 3 else None
    if expected is not None:
        assert fam.count == len(expected)
        assert [s.missions for s in fam] == list(expected)  # lexicographic id order
    for i in sorted({0, fam.count // 3, fam.count - 1}):
        assert fam.rank(fam.unrank(i)) == i


def test_full_paper_family_iterates_in_id_order():
    for i, s in enumerate(PAPER):
        if i % 1009 == 0:
            assert PAPER.unrank(i) == s and PAPER.rank(s) == i
    assert i == PAPER.count - 1


@st.composite
def family_and_id(draw):
    radius = draw(st.integers(2, 4))
    n = draw(st.integers(1, 8))
    fam = UniformFamily(HexLattice(radius), n)
    return fam, draw(st.integers(0, fam.count - 1))


@given(family_and_id())
def test_rank_unrank_round_trip_and_fixed_id_order(fi):
    fam, i = fi
    s = fam.unrank(i)
    assert fam.rank(s) == i
    assert list(s.origins) == sorted(set(s.origins))
    assert all(fam.lattice.distance(m.origin, m.destination) >= 4 for m in s.missions)


@given(st.integers(0, PAPER_RECOVERY_COUNT - 1), st.sampled_from(["opposite", "any-other-origin"]))
def test_recovery_round_trip(i, rule):
    fam = RecoveryFamily(HexLattice(2), rule)
    i = i % fam.count
    s = fam.unrank(i)
    assert s.intruder and fam.rank(s) == i
    assert s.missions[-1].origin not in s.origins[:-1]
    for k in range(6):
        rotated, perm = fam.rotate(s, k)
        assert fam.rank(rotated) in fam.orbit(i) and perm[-1] == 3


@given(st.integers(0, PAPER_UNIFORM_COUNT - 1), st.integers(0, 5))
def test_rotation_orbit_canonical(i, k):
    s = PAPER.unrank(i)
    rotated, perm = PAPER.rotate(s, k)
    j = PAPER.rank(rotated)
    assert PAPER.rotation_between(i, j) is not None
    assert PAPER.unrank(PAPER.orbit(i)[PAPER.rotation_between(i, j)]) == rotated
    assert PAPER.canonical(i) == PAPER.canonical(j) == min(PAPER.orbit(j))
    for old, new in enumerate(perm):  # aircraft old is renumbered new, same mission rotated
        lat = PAPER.lattice
        assert rotated.missions[new] == Mission(lat.rotate(s.missions[old].origin, k),
                                                lat.rotate(s.missions[old].destination, k))


def test_vectorised_orbit_table_matches_scalar_canonical():
    rng = np.random.default_rng(0)
    ids = rng.choice(PAPER.count, 200, replace=False)
    reps, _ = PAPER.orbit_table(PAPER.lattice.symmetry_table[:6], ids)
    assert [PAPER.canonical(int(i)) for i in ids] == reps.tolist()
    all_reps, _ = PAPER.orbit_table(PAPER.lattice.symmetry_table[:6])
    assert len(set(all_reps.tolist())) == 20_442  # orbits under the six rotations


def test_bad_ids_and_scenarios_raise_one_clear_error():
    with pytest.raises(InputError, match=r"allowed 0\.\.122414"):
        PAPER.unrank(122_415)
    with pytest.raises(InputError, match="allowed 0"):
        PAPER.unrank(-1)
    with pytest.raises(InputError, match="not in the family"):
        PAPER.rank(Scenario((Mission(7, 8),) * 4))
    with pytest.raises(InputError, match="increasing"):
        PAPER.rank(Scenario(tuple(reversed(PAPER.unrank(0).missions))))
    with pytest.raises(InputError, match="aircraft count"):
        UniformFamily(HexLattice(1), 7)


@given(st.integers(2, 4), st.sampled_from(["opposite", "any-other-origin"]), st.data())
def test_recovery_families_across_radii(radius, rule, data):
    fam = RecoveryFamily(HexLattice(radius), rule)
    i = data.draw(st.integers(0, fam.count - 1))
    s = fam.unrank(i)
    assert fam.rank(s) == i and s.intruder
    assert s.missions[-1].origin not in s.origins[:-1]
    assert all(fam.lattice.distance(m.origin, m.destination) >= 4 for m in s.missions)
    assert fam.canonical(i) == min(fam.orbit(i))
