"""The separation lemma: shapes against the simulator's reference, both engines on a small
instance (the two shapes that attain S/2), and the seeded bugs each engine must find."""

from __future__ import annotations

import math

import numpy as np
import pytest

from aamverify.airspace import HexLattice
from aamverify.errors import InputError
from aamverify.flight.cells import CellSchedule, reference_segments
from aamverify.flight.kinematics import FlightParams, arc_end
from aamverify.separation import lemma_arb, lemma_z3
from aamverify.separation.delay import SLACK_M, delay_relations, least_distance, prove_delay
from aamverify.separation.prove import prove_lemma
from aamverify.separation.relations import Relation, allowed, same_phase_pairs
from aamverify.separation.routes import SetRoutes
from aamverify.separation.shapes import all_shapes, geometry_of, point
from aamverify.separation.tube_model import Tracker

V, W = 44.4, math.radians(6.5)
G = geometry_of(4000.0, V, W, 1.0)


def _pairs(names: tuple[str, ...], rel: Relation, g=G, north: int = 1):
    """The pairs of these shapes with B in the cell North of A's (``north`` 0: A's own)."""
    shapes = tuple(s for s in all_shapes(g) if s.name in names)
    return [p for p in same_phase_pairs(shapes, rel) if p.north == north]


def test_shapes_are_the_simulators_reference() -> None:
    """A walk with every turn (0, ±60, ±120, 180 degrees) flown by reference_segments: at each
    centroid time ± s/v the shape's point (shifted to the cell) is the reference's."""
    lat = HexLattice(2)
    cells = (7, 8, 2, 0, 3, 11, 3, 4, 5, 6, 1, 7)  # neighbours; includes a reversal at 11
    assert all(lat.distance(a, b) == 1 for a, b in zip(cells, cells[1:], strict=False))
    fp = FlightParams(speed_mps=V, turn_rate_rad_s=W, decision_period_s=1.0, timeout_s=2000.0,
                      capture_radius_m=V)
    t_cell = 4000.0 / V
    sched = CellSchedule(cells, tuple(k * t_cell for k in range(len(cells))))
    seg = reference_segments(lat.centroids, sched, fp)
    c = lat.centroids
    shapes = {s.name: s for s in all_shapes(G)}

    def ref(t: float) -> tuple[float, float]:
        j = int(np.searchsorted(seg[:, 0], t, side="right")) - 1
        x, y, _ = arc_end(seg[j, 1], seg[j, 2], seg[j, 3], int(seg[j, 4]), V, W, t - seg[j, 0])
        return x, y

    def direction(a: int, b: int) -> int:
        d = c[b] - c[a]
        return round(math.degrees(math.atan2(d[0], d[1])) / 60.0) % 6

    worst = 0.0
    for k in range(1, len(cells) - 1):
        sh = shapes[f"{direction(cells[k - 1], cells[k])}>{direction(cells[k], cells[k + 1])}"]
        for s in np.linspace(-1999.0, 1999.0, 97):
            px, py = point(sh, float(s), G)
            rx, ry = ref(k * t_cell + s / V)
            worst = max(worst, math.hypot(px + c[cells[k], 0] - rx, py + c[cells[k], 1] - ry))
    assert worst < 1e-6


@pytest.mark.parametrize("eng", [lemma_arb, lemma_z3])
def test_small_instance_attains_half_spacing(eng) -> None:
    """Straight on North (0>0) and a cell North of it turning to 240° (0>4): at the border
    instant A is at its cell's North edge midpoint and B at its own, adjacent, edge midpoint,
    S/2 = 2,000 m apart (hexagon geometry). So 1,999.9 holds and 2,000.1 fails, for both."""
    pairs = _pairs(("0>0", "0>4"), Relation("same-phase"))
    assert pairs
    assert all(eng.decide_pair(p, G, 1999.9).verdict == "PROVED" for p in pairs)
    bad = [eng.decide_pair(p, G, 2000.1) for p in pairs]
    assert any(b.verdict == "COUNTEREXAMPLE" for b in bad)
    hit = next(b for b in bad if b.verdict == "COUNTEREXAMPLE")
    assert hit.found is not None and 2000.0 - 1e-3 < hit.found < 2000.1


def test_offset_rules_at_zero_are_the_same_phase_rules() -> None:
    """The window rule at δ = 0 is the slot rule: the same 2,019 pairs."""
    shapes = all_shapes(G)
    a = same_phase_pairs(shapes, Relation("same-phase"))
    b = same_phase_pairs(shapes, Relation("z", 0.0, ruled_at=0.0))
    assert len(a) == len(b) == 2019


def test_following_with_an_offset_needs_the_later_entry() -> None:
    """B (North) moves South into A's cell while A leaves it to the North-East. B may enter
    only once A has left: with B's phase δ after A's (B's centroid time δ/v earlier), the
    windows of A's cell (A's slot 0, B's slot 1) must not overlap, so δ <= 0."""
    from aamverify.separation.relations import allowed

    shapes = {s.name: s for s in all_shapes(G)}
    a, b = shapes["0>1"], shapes["3>3"]
    assert allowed(a, b, Relation("x", -100.0))
    assert not allowed(a, b, Relation("x", 100.0))


def test_prover_small_instance_needs_both_engines() -> None:
    r = prove_lemma(G, 1999.9, Relation("same-phase"), names=("0>0", "0>4"))
    assert r.verdict.value == "PROVED" and set(r.decided) == {"arb", "z3"}
    r = prove_lemma(G, 1999.9, Relation("same-phase"), z3_budget_s=0.0, names=("0>0", "0>4"))
    assert r.verdict.value == "UNKNOWN"  # Z3 decided nothing: one engine is not enough


def test_prover_shares_pairs_among_workers() -> None:
    """Two workers decide what one does, and a seeded bug (the no-swap rule off) is still a
    COUNTEREXAMPLE when its pair is decided in a worker."""
    one = prove_lemma(G, 1999.9, Relation("same-phase"), names=("0>0", "0>4", "1>3"))
    two = prove_lemma(G, 1999.9, Relation("same-phase"), names=("0>0", "0>4", "1>3"),
                      workers=2)
    assert one.pairs == two.pairs > 2 and one.decided == two.decided
    assert two.verdict.value == "PROVED"
    bad = prove_lemma(G, 1.0, Relation("no-rules", 0.0, rules=False), names=("0>0", "3>3"),
                      workers=2)
    assert bad.verdict.value == "COUNTEREXAMPLE" and bad.counterexample is not None


@pytest.mark.parametrize("eng", [lemma_arb, lemma_z3])
def test_seeded_edge_rule_off_is_found(eng) -> None:
    """Without the no-swap rule two aircraft cross one edge in opposite directions at once:
    both at its midpoint, distance 0."""
    pairs = [p for p in _pairs(("0>0", "3>3"), Relation("no-rules", 0.0, rules=False))
             if p.a.name == "0>0" and p.b.name == "3>3"]
    assert [eng.decide_pair(p, G, 1.0).verdict for p in pairs] == ["COUNTEREXAMPLE"]
    assert [eng.decide_pair(p, G, 1.0).verdict
            for p in _pairs(("0>0", "3>3"), Relation("same-phase"))
            if p.a.name == "0>0" and p.b.name == "3>3"] == []  # the rule excludes the swap


@pytest.mark.parametrize("eng", [lemma_arb, lemma_z3])
def test_seeded_half_slot_shift_is_found(eng) -> None:
    """Schedules exclusive slot by slot, B flown half a cell time early: A on its corner at
    its centroid time while B is at the edge midpoint (a float sweep found 1,844.7 m for 2>5
    against 0>3)."""
    pairs = [p for p in _pairs(("2>5", "0>3"), Relation("half", 2000.0, ruled_at=0.0))
             if p.a.name == "2>5" and p.b.name == "0>3"]
    assert pairs
    assert any(eng.decide_pair(p, G, 1999.9, 2000.0).verdict == "COUNTEREXAMPLE"
               for p in pairs)


@pytest.mark.parametrize("eng", [lemma_arb, lemma_z3])
def test_seeded_wider_corner_is_found(eng) -> None:
    """A guidance law with a 1.3 times wider turn radius: the reversal's light bulb reaches
    out toward the neighbour's (2>5 against 0>3)."""
    g = geometry_of(4000.0, V, W / 1.3, 1.0)
    pairs = [p for p in _pairs(("2>5", "0>3"), Relation("same-phase"), g)
             if p.a.name == "2>5" and p.b.name == "0>3"]
    if eng is lemma_arb:
        assert any(eng.decide_pair(p, g, 1999.9).verdict == "COUNTEREXAMPLE" for p in pairs)
    else:  # Z3's nlsat does not settle the near case in seconds: it must at least not prove it
        assert all(eng.decide_pair(p, g, 1999.9, timeout_ms=2000).verdict != "PROVED"
                   for p in pairs)


@pytest.mark.parametrize("eng", [lemma_arb, lemma_z3])
def test_seeded_spacing_leaves_the_cell(eng) -> None:
    """Cells 2,400 m apart with the paper's turn radius: the reversal's corner (a = 1,433 m)
    leaves the 1,200 m inscribed disc, so the far-cells argument must fail."""
    g = geometry_of(2400.0, V, W, 1.0)
    rev = next(s for s in all_shapes(g) if s.name == "0>3")
    straight = next(s for s in all_shapes(g) if s.name == "0>0")
    assert eng.contained(straight, g, 1200.001)
    assert not eng.contained(rev, g, 1200.001)


def test_cli_prints_the_parts_and_exits_unknown(capsys) -> None:
    """A small instance proves its parts but never answers for the set: UNKNOWN (exit 3),
    with no D."""
    from aamverify.cli import main

    code = main(["prove", "separation", "--set", "strategic_u", "--limit", "4",
                 "--z3-budget", "20", "--workers", "1"])
    out = capsys.readouterr().out
    assert code == 3
    assert "lemma same-phase: D_ref >= 1999.9 m PROVED" in out  # 4 pairs, both engines
    assert "tube: PROVED (width" in out
    assert "engine arb: bound" in out and "engine acb: bound" in out
    assert "UNKNOWN: small instance: only the first 4 pairs" in out
    assert "D = D_ref" not in out


def test_cli_rejects_a_non_positive_bound(capsys) -> None:
    from aamverify.cli import main

    assert main(["prove", "separation", "--set", "collab_u", "--d-ref", "0"]) == 2
    assert "--d-ref" in capsys.readouterr().err


@pytest.mark.slow
def test_full_same_phase_lemma_both_engines() -> None:
    """Every one of the 2,019 same-phase pairs, both engines, at 1,999.9 m (about a minute)."""
    r = prove_lemma(G, 1999.9, Relation("same-phase"), z3_budget_s=1e9)
    assert r.pairs == 2019 and r.verdict.value == "PROVED"
    assert r.decided == {"arb": 2019, "z3": 2019}


def test_offsets_entering_early_is_found_late_is_proved() -> None:
    """B (North, going South) enters A's cell while A leaves it to the North-East. Entering
    100 m of phase *before* A has left (a relation the rules exclude) puts B at the edge
    midpoint (0, 2000) while A is 1,900 m out on its leg: 1,951 m, for instance. Entering
    100 m after: on the straight legs distance² = 2000² + 2000·δ' + δ'²/4 + 3·(u − δ'/2)² ≥ 2000²
    (δ' = 100 m the lag, u the common progress), and the corners are far from each other."""
    shapes = {s.name: s for s in all_shapes(G)}
    a, b = shapes["0>1"], shapes["3>3"]
    early = lemma_z3.decide_offsets(a, b, G, 1999.9, [100.0])
    assert early.verdict == "COUNTEREXAMPLE" and early.found is not None
    assert early.found < 1999.9  # re-evaluated on the exact pieces (mpmath)
    assert math.hypot(1900 * math.sqrt(3) / 2, 2000 - 950) < 1999.9  # the instance above
    pair = same_phase_pairs((a, b), Relation("x", 100.0, ruled_at=-100.0))
    pair = [p for p in pair if p.a is a and p.b is b]
    assert lemma_arb.decide_pair(pair[0], G, 1999.9, 100.0).verdict == "COUNTEREXAMPLE"
    assert lemma_z3.decide_offsets(a, b, G, 1999.9, [-100.0]).verdict == "PROVED"
    pair = [p for p in same_phase_pairs((a, b), Relation("x", -100.0))
            if p.a is a and p.b is b]
    assert lemma_arb.decide_pair(pair[0], G, 1999.9, -100.0).verdict == "PROVED"


@pytest.mark.slow
def test_full_offset_lemma_both_engines() -> None:
    """collab_rec's intruder: all 144,136 (pair, offset) cases, both engines (about 8 minutes
    of Z3 on a loaded machine)."""
    from aamverify.separation.relations import intruder_offsets

    offs = intruder_offsets(4000.0 / V, V, 30.0, 40.0, 12)
    assert len(offs) == 112
    r = prove_lemma(G, 1999.9, [Relation(f"o{o}", o) for o in offs], z3_budget_s=1e9)
    assert r.pairs == 144136 and r.verdict.value == "PROVED"


def test_same_cell_pairs_only_where_a_delay_allows_them() -> None:
    """Flown at the ruled phase (same phase, the intruder's offsets), the rules leave no pair
    in one cell; flown 10 s late with B's window a slot on, B can still be in A's cell."""
    shapes = all_shapes(G)
    for rel in (Relation("same-phase"), Relation("o", 1000.0), Relation("o", -2500.0)):
        assert not [p for p in same_phase_pairs(shapes, rel) if p.north == 0]
    late = [p for p in same_phase_pairs(shapes, delay_relations(G, V, 10.0)[1])
            if p.north == 0]
    assert len(late) > 100


@pytest.mark.parametrize("eng", [lemma_arb, lemma_z3])
def test_seeded_late_swap_is_found_and_the_shifted_edge_rule_excludes_it(eng) -> None:
    """B, a slot ahead and 1 s late, leaves A's cell by the edge A enters by (a reversal
    against a straight pass): they meet head-on. Ruled a slot apart, the two slot changes are
    one instant, so W-edge excludes it; without the rules both engines find it."""
    rel = delay_relations(G, V, 1.0)[1]
    assert rel.ruled_at == G.spacing
    a, b = (next(s for s in all_shapes(G) if s.name == n) for n in ("0>0", "0>3"))
    assert not allowed(a, b, rel, north=0)
    off = [p for p in _pairs(("0>0", "0>3"), Relation("mutant", rel.offset, rules=False),
                             north=0) if p.a.name == "0>0" and p.b.name == "0>3"]
    assert [eng.decide_pair(p, G, 10.0, rel.offset).verdict for p in off] == ["COUNTEREXAMPLE"]


def test_an_unsettled_offset_group_is_decided_offset_by_offset(monkeypatch) -> None:
    """Z3 leaving a pair's whole offset family UNKNOWN does not leave its offsets undecided:
    each is decided on its own (and a refuted one is still refuted)."""
    from aamverify.separation.lemma_z3 import PairAnswer

    monkeypatch.setattr(lemma_z3, "decide_offsets", lambda *a, **k: PairAnswer("UNKNOWN"))
    rels = delay_relations(G, V, 5.0)
    names = ("0>0", "0>2")
    r = prove_lemma(G, 1800.0, rels, names=names)
    assert r.verdict.value == "PROVED" and r.decided["z3"] == r.pairs > 4
    assert prove_lemma(G, 1950.0, rels, names=names).verdict.value == "COUNTEREXAMPLE"


def test_least_distance_under_a_delay_is_bracketed_and_z3_agrees() -> None:
    """arb's bisection brackets the least distance at a 10 s delay (proved below, met
    above); Z3, sharing no encoding, proves the lower end and refutes past the upper."""
    names = ("0>0", "0>2", "2>0")
    row = least_distance(G, delay_relations(G, V, 10.0), 10.0, names=names)
    assert row.refuted_m is not None and row.proved_m <= row.refuted_m <= row.proved_m + 0.25
    assert row.proved_m < 1999.0  # the lag shows
    rels = delay_relations(G, V, 10.0)
    assert prove_lemma(G, row.proved_m - 1.0, rels, names=names).verdict.value == "PROVED"
    assert (prove_lemma(G, row.refuted_m + 0.5, rels, names=names).verdict.value
            == "COUNTEREXAMPLE")


def test_prove_delay_small_instance() -> None:
    """Delays up to 3 s on three shapes: both engines prove the range at 5 m under arb's
    least distance, D = D_ref − 2w, and 0.66 nmi survives all of it."""
    routes = SetRoutes("t", frozenset({(0.0, (1,)), (0.0, ())}), 2, 2, ())
    tr = Tracker(V, W, 1.0)
    r = prove_delay("strategic_u", G, V, 1.0, 3.0, routes, tr, names=("0>0", "0>2", "2>0"))
    assert [row.delay_s for row in r.rows] == [0.0, 1.0, 2.0, 3.0]
    assert r.verdict.value == "PROVED" and r.d is not None and r.tube.width is not None
    assert r.d == pytest.approx(r.lemma.d - 2 * r.tube.width)
    assert r.lemma.d <= min(row.proved_m for row in r.rows) - SLACK_M
    assert r.survives_s == 3.0 and r.survive_lemma is not None
    with pytest.raises(InputError, match="collab_rec"):
        prove_delay("collab_rec", G, V, 1.0, 3.0, routes, tr)


@pytest.mark.parametrize("spec", ["speed_error_mps=0:1", "decision_period_s=0.5:2",
                                  "delay_s=0:1.5", "delay_s=3:1",
                                  "delay_s=a:b"])
def test_cli_rejects_a_perturbation_it_cannot_prove(capsys, spec) -> None:
    from aamverify.cli import main

    assert main(["prove", "separation", "--set", "strategic_u", "--perturb", spec]) == 2
    err = capsys.readouterr().err
    assert "--perturb" in err and "Traceback" not in err


def test_cli_out_needs_a_delay_and_protocol_a_collaborative_set(capsys, tmp_path) -> None:
    """--out writes a delay proof's crossing: refused without one; --protocol must be a
    Collaborative set's and built on the model file: each refused with one error."""
    from pathlib import Path

    from aamverify.cli import main

    assert main(["prove", "separation", "--set", "collab_u", "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert "--out" in err and "--perturb delay_s" in err and "Traceback" not in err
    models = Path(__file__).resolve().parents[1] / "models"
    assert main(["prove", "separation", "--set", "strategic_u", "--protocol",
                 str(models / "collaborative-safe.toml")]) == 2
    err = capsys.readouterr().err
    assert "--protocol" in err and "collaborative sets" in err
    other = tmp_path / "dt2.toml"
    other.write_text((models / "paper.toml").read_text(encoding="utf-8").replace(
        "decision_period_s = 1.0", "decision_period_s = 2.0"), encoding="utf-8")
    assert main(["prove", "separation", "--set", "collab_u", "--model", str(other),
                 "--protocol", str(models / "collaborative-safe.toml")]) == 2
    err = capsys.readouterr().err
    assert "builds on" in err and "Traceback" not in err
    assert not list(tmp_path.glob("*.json"))


def test_mirror_is_a_symmetry_of_every_case() -> None:
    """Z3 decides one case of each mirror image pair (prove._mirrored): seen from B, a case
    is the case (rot b, rot a, −δ), and both have one distance at every phase (to the
    rotation slack), for neighbour and same-cell pairs, same-phase and offset relations. Its
    image's image is itself, and the rules allow a case iff they allow its image."""
    from aamverify.separation.relations import mirror
    from aamverify.separation.shapes import by_ends, rotation_slack

    shapes = all_shapes(G)
    ends = by_ends(shapes)
    slack = rotation_slack(shapes, G)
    assert 0 < slack < 1e-9
    rels = [Relation("same-phase"), Relation("o", 1337.5), delay_relations(G, V, 7.0)[1]]
    rng = np.random.default_rng(3)
    seen = 0
    for rel in rels:
        pairs = same_phase_pairs(shapes, rel)
        for k in rng.choice(len(pairs), size=min(60, len(pairs)), replace=False):
            p = pairs[int(k)]
            q, back = mirror(p, rel.offset, ends)
            r, again = mirror(q, back, ends)
            assert (r.a, r.b, r.north, again) == (p.a, p.b, p.north, rel.offset)
            assert (q.lo, q.hi) == pytest.approx((p.lo + rel.offset, p.hi + rel.offset))
            image = Relation("image", back, ruled_at=None if rel.ruled_at is None
                             else -rel.ruled_at)
            assert allowed(q.a, q.b, image, north=q.north)
            for s in np.linspace(p.lo, p.hi, 7):
                here = lemma_z3.exact_distance(p, G, float(s), rel.offset)
                there = lemma_z3.exact_distance(q, G, float(s) + rel.offset, back)
                assert abs(here - there) <= 2 * slack + 1e-9
            seen += 1
    assert seen == 180


def test_a_wrong_symmetry_is_refused(monkeypatch) -> None:
    """A rotation by a third of a turn is no symmetry of the pairs (B's cell would not be
    North of A's): the slack check refuses it instead of bounding it."""
    from aamverify.separation import shapes as sh

    monkeypatch.setattr(sh, "rotated", lambda i, o: tuple(
        None if d is None else (d + 2) % 6 for d in (i, o)))
    with pytest.raises(ValueError, match="image"):
        sh.rotation_slack(all_shapes(G), G)


@pytest.mark.parametrize("rel", [Relation("half", 2000.0, ruled_at=0.0),
                                 Relation("no-rules", 0.0, rules=False)])
def test_z3_through_mirror_images_still_finds_the_seeded_bugs(rel) -> None:
    """The half-slot shift and the edge rule off, decided by Z3 alone one case per mirror
    image pair: counterexamples, named as the lemma's own cases, at the lemma's own bound."""
    from aamverify.separation.prove import _decide, _mirrored

    shapes = tuple(s for s in all_shapes(G) if s.name in ("2>5", "0>3", "0>0", "3>3"))
    cases = [(p, rel.offset) for p in same_phase_pairs(shapes, rel)]
    todo, slack = _mirrored(cases, all_shapes(G), G)
    assert len(cases) == sum(len(c.stands_for) for c in todo)
    assert len(todo) < len(cases) or rel.offset != 0.0  # at 0 a case's image is a case
    d = 1999.9 if rel.rules else 1.0
    n, cex = _decide(("z3", [[c] for c in todo], G, d, d + 2 * slack + 1e-9, None))
    assert cex is not None and n < len(cases)
    assert cex[3] < d and any((p.a.name, p.b.name) == cex[:2] for p, _ in cases)
