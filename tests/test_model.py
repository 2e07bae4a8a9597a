"""Tests of aamverify.model: the paper's model file loads with the paper's values, and every kind
of bad input gives one InputError naming the file, the [table] key and what is allowed."""

from __future__ import annotations

import dataclasses
import math
import pickle
from pathlib import Path

import pytest
from hypothesis import given
from hypothesis import strategies as st

from aamverify import model as model_mod
from aamverify.errors import InputError
from aamverify.model import (
    FT_M,
    NMI_M,
    Aircraft,
    Airspace,
    Daa,
    Intruder,
    Model,
    ScenarioSet,
    Simulation,
    default_models_dir,
    load_model,
    parse_model,
)

SET_NAMES = [
    "daa_u0.66nmi",
    "daa_u1.00nmi",
    "strategic_u",
    "daa_rec0.66nmi",
    "daa_rec1.00nmi",
    "collab_u",
    "collab_rec",
]
PAPER_TEXT = (default_models_dir() / "paper.toml").read_text(encoding="utf-8")


def edited(old: str, new: str) -> str:
    """The paper's model text with the one occurrence of ``old`` replaced by ``new``."""
    assert PAPER_TEXT.count(old) == 1, old
    return PAPER_TEXT.replace(old, new)


def load_error(tmp_path: Path, text: str) -> str:
    """Write ``text`` as a model file, load it, and return the InputError's message."""
    path = tmp_path / "x.toml"
    path.write_text(text, encoding="utf-8")
    with pytest.raises(InputError) as info:
        load_model(path)
    message = str(info.value)
    assert message.startswith(f"{path}: "), message
    assert "\n" not in message
    return message


# --------------------------------------------------------------------------------------------
# The paper's model.


def test_default_model_has_the_papers_values() -> None:
    m = load_model()
    assert m == load_model(default_models_dir() / "paper.toml")
    assert m.airspace == Airspace(
        radius=2, cell_spacing_m=4000.0, excursion_factor=2.6, min_mission_distance=4
    )
    assert m.airspace.excursion_radius_m == pytest.approx(10_400.0)
    assert m.aircraft == Aircraft(count=4, ground_speed_mps=44.4, turn_rate_deg_s=6.5)
    assert m.aircraft.turn_radius_m == pytest.approx(391.4, abs=0.1)
    assert m.cell_time_s == pytest.approx(90.09, abs=0.005)
    assert m.simulation == Simulation(sample_period_s=2.0, decision_period_s=1.0, timeout_s=1000.0)
    assert m.intruder == Intruder(appear_time_s=30.0, retry_wait_s=40.0, rule="opposite")

    d = m.daa
    assert d.dthr_nmi == (0.66, 1.0)
    assert d.dthr_m == pytest.approx((1222.32, 1852.0))
    assert (d.tthr_s, d.lookahead_s, d.step_deg) == (35.0, 180.0, 1.0)
    assert (d.alert_time_level2_s, d.alert_time_level3_s) == (55.0, 25.0)
    assert (d.early_alert_time_level2_s, d.early_alert_time_level3_s) == (75.0, 55.0)
    assert (d.recovery_stability_s, d.persistence_s, d.hysteresis_reset_s) == (3.0, 4.0, 5.0)
    assert d.m_of_n == (2, 4)
    assert d.nmac_m == pytest.approx(500 * FT_M)
    assert d.astm_m == pytest.approx(2000 * FT_M)
    assert d.hmd_violation_m == pytest.approx(0.66 * NMI_M)


def test_default_model_has_the_seven_sets() -> None:
    m = load_model()
    assert list(m.sets) == SET_NAMES
    for name, s in m.sets.items():
        assert s.name == name and s.description
        assert (s.dthr_nmi is not None) == (s.method == "daa")
        expected_family = "recovery" if "rec" in name else "uniform"
        assert s.family == expected_family
        if name != "collab_u":  # not run in the paper, so no paper count
            assert s.paper_count == (373_680 if s.family == "recovery" else 122_415)
    assert m.set("daa_u0.66nmi").dthr_nmi == 0.66
    assert m.set("daa_rec1.00nmi").dthr_m == pytest.approx(1852.0)
    assert m.set("strategic_u").method == "strategic"
    assert m.set("collab_rec").method == "collaborative"
    assert m.set("collab_u").paper_count is None


def test_unknown_set_lists_the_known_names() -> None:
    with pytest.raises(InputError) as info:
        load_model().set("daa_u2nmi")
    message = str(info.value)
    assert '"daa_u2nmi"' in message
    assert all(name in message for name in SET_NAMES)


def test_model_is_immutable_hashable_and_picklable() -> None:
    m = load_model()
    with pytest.raises(dataclasses.FrozenInstanceError):
        m.aircraft.count = 5  # type: ignore[misc]
    with pytest.raises(TypeError):
        m.sets["new"] = m.set("collab_u")  # type: ignore[index]
    copy = pickle.loads(pickle.dumps(m))
    assert copy == m and hash(copy) == hash(m)
    assert copy.set("collab_rec") == m.set("collab_rec")


def test_every_field_states_its_rule() -> None:
    for cls in (Airspace, Aircraft, Simulation, Daa, Intruder, ScenarioSet):
        for f in dataclasses.fields(cls):
            if f.name == "name":
                continue
            assert "unit" in f.metadata, (cls.__name__, f.name)
            assert ({"min", "choices"} & set(f.metadata) or f.name == "description"
                    or f.type in (bool, "bool")), (cls.__name__, f.name)


def test_int_is_accepted_where_a_float_is_expected(tmp_path: Path) -> None:
    path = tmp_path / "x.toml"
    path.write_text(edited("ground_speed_mps = 44.4", "ground_speed_mps = 44"), encoding="utf-8")
    speed = load_model(path).aircraft.ground_speed_mps
    assert speed == 44.0 and isinstance(speed, float)


def test_env_var_names_the_models_folder(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    (tmp_path / "paper.toml").write_text(edited("count = 4", "count = 3"), encoding="utf-8")
    monkeypatch.setenv(model_mod.MODELS_ENV, str(tmp_path))
    assert default_models_dir() == tmp_path
    assert load_model().aircraft.count == 3
    monkeypatch.setenv(model_mod.MODELS_ENV, str(tmp_path / "nowhere"))
    with pytest.raises(InputError, match="AAMVERIFY_MODELS"):
        default_models_dir()


# --------------------------------------------------------------------------------------------
# Bad input: one InputError naming file, [table] key, value and what is allowed.


def test_unknown_key(tmp_path: Path) -> None:
    msg = load_error(tmp_path, edited("ground_speed_mps = 44.4", "speed = 44.4"))
    assert "[aircraft] unknown key speed" in msg
    assert "count, ground_speed_mps, turn_rate_deg_s" in msg


def test_unknown_table(tmp_path: Path) -> None:
    msg = load_error(tmp_path, edited("\n[intruder]\n", "\n[intruders]\n"))
    assert "unknown table [intruders]" in msg and "[intruder]" in msg and "[sets]" in msg


def test_wrong_type(tmp_path: Path) -> None:
    msg = load_error(tmp_path, edited("ground_speed_mps = 44.4", 'ground_speed_mps = "fast"'))
    assert '[aircraft] ground_speed_mps = "fast" has the wrong type' in msg
    assert "expected a number" in msg and "> 0 and <= 200 (m/s)" in msg and "a string" in msg


def test_float_for_int(tmp_path: Path) -> None:
    msg = load_error(tmp_path, edited("radius = 2", "radius = 2.0"))
    assert "[airspace] radius = 2.0 has the wrong type: expected an integer" in msg
    assert ">= 1 and <= 6 (rings)" in msg


def test_bool_for_int(tmp_path: Path) -> None:
    msg = load_error(tmp_path, edited("count = 4", "count = true"))
    assert "[aircraft] count = true has the wrong type: expected an integer" in msg
    assert "got a boolean" in msg


def test_bool_for_float(tmp_path: Path) -> None:
    msg = load_error(tmp_path, edited("timeout_s = 1000.0", "timeout_s = false"))
    assert "[simulation] timeout_s = false has the wrong type" in msg and "a boolean" in msg


def test_negative_speed(tmp_path: Path) -> None:
    msg = load_error(tmp_path, edited("ground_speed_mps = 44.4", "ground_speed_mps = -3.0"))
    assert msg.endswith(
        "[aircraft] ground_speed_mps = -3.0 is out of range: allowed > 0 and <= 200 (m/s)"
    )


def test_radius_zero(tmp_path: Path) -> None:
    msg = load_error(tmp_path, edited("radius = 2", "radius = 0"))
    assert msg.endswith("[airspace] radius = 0 is out of range: allowed >= 1 and <= 6 (rings)")


def test_not_finite(tmp_path: Path) -> None:
    msg = load_error(tmp_path, edited("cell_spacing_m = 4000.0", "cell_spacing_m = inf"))
    assert "[airspace] cell_spacing_m = inf is not a finite number: allowed > 0 (m)" in msg


def test_list_element_out_of_range(tmp_path: Path) -> None:
    msg = load_error(tmp_path, edited("dthr_nmi = [0.66, 1.0]", "dthr_nmi = [0.66, 7.0]"))
    assert "[daa] dthr_nmi[1] = 7.0 is out of range: allowed > 0 and <= 5 (nmi)" in msg


def test_list_wrong_length(tmp_path: Path) -> None:
    msg = load_error(tmp_path, edited("m_of_n = [2, 4]", "m_of_n = [2]"))
    assert "[daa] m_of_n = [2] has the wrong length: expected a list of 2 integers" in msg


def test_bad_choice(tmp_path: Path) -> None:
    msg = load_error(tmp_path, edited('rule = "opposite"', 'rule = "nearest"'))
    assert '[intruder] rule = "nearest" is not one of the allowed choices' in msg
    assert '"opposite", "any-other-origin"' in msg


def test_bad_set_method(tmp_path: Path) -> None:
    msg = load_error(tmp_path, edited('method = "strategic"', 'method = "planner"'))
    assert '[sets.strategic_u] method = "planner" is not one of the allowed choices' in msg
    assert '"daa", "strategic", "collaborative"' in msg


def test_dthr_not_in_list(tmp_path: Path) -> None:
    text = edited("dthr_nmi = 0.66\npaper_count = 373680", "dthr_nmi = 0.5\npaper_count = 373680")
    msg = load_error(tmp_path, text)
    assert '[sets."daa_rec0.66nmi"] dthr_nmi = 0.5 is not one of the allowed choices' in msg
    assert "[daa] dthr_nmi = [0.66, 1.0]" in msg


def test_dthr_on_a_non_daa_set(tmp_path: Path) -> None:
    text = edited('method = "strategic"', 'method = "strategic"\ndthr_nmi = 1.0')
    msg = load_error(tmp_path, text)
    assert "[sets.strategic_u] dthr_nmi = 1.0 is not allowed" in msg and '"daa"' in msg


def test_daa_set_without_dthr(tmp_path: Path) -> None:
    text = edited("dthr_nmi = 1.0\npaper_count = 122415", "paper_count = 122415")
    msg = load_error(tmp_path, text)
    assert '[sets."daa_u1.00nmi"] missing key dthr_nmi' in msg and "[0.66, 1.0]" in msg


def test_missing_key(tmp_path: Path) -> None:
    msg = load_error(tmp_path, edited("turn_rate_deg_s = 6.5\n", ""))
    assert "[aircraft] missing key turn_rate_deg_s" in msg and "> 0 and <= 90 (deg/s)" in msg


def test_missing_table(tmp_path: Path) -> None:
    start = PAPER_TEXT.index("[intruder]")
    end = PAPER_TEXT.index("# One table per scenario set")
    msg = load_error(tmp_path, PAPER_TEXT[:start] + PAPER_TEXT[end:])
    assert "missing table [intruder]" in msg


@pytest.mark.parametrize(
    ("old", "new", "expected"),
    [
        (
            "min_mission_distance = 4",
            "min_mission_distance = 5",
            "[airspace] min_mission_distance = 5 is out of range: allowed >= 1 and <= 2 * radius",
        ),
        (
            "excursion_factor = 2.6",
            "excursion_factor = 1.9",
            "[airspace] excursion_factor = 1.9 is out of range: allowed > radius = 2",
        ),
        (
            "alert_time_level3_s = 25.0",
            "alert_time_level3_s = 60.0",
            "[daa] alert_time_level3_s = 60.0 is out of range: allowed > 0 and <= "
            "alert_time_level2_s = 55.0 (s)",
        ),
        (
            "m_of_n = [2, 4]",
            "m_of_n = [4, 2]",
            "[daa] m_of_n = [4, 2] is out of range",
        ),
        (
            "appear_time_s = 30.0",
            "appear_time_s = 1000.0",
            "[intruder] appear_time_s = 1000.0 is out of range",
        ),
    ],
)
def test_cross_field_rules(tmp_path: Path, old: str, new: str, expected: str) -> None:
    assert expected in load_error(tmp_path, edited(old, new))


def test_toml_syntax_error_names_the_line(tmp_path: Path) -> None:
    text = edited("count = 4", "count = 4 aircraft")
    line = text.splitlines().index("count = 4 aircraft") + 1
    msg = load_error(tmp_path, text)
    assert "TOML syntax error" in msg and f"line {line}" in msg


def test_missing_file(tmp_path: Path) -> None:
    path = tmp_path / "nope.toml"
    with pytest.raises(InputError) as info:
        load_model(path)
    assert str(info.value) == f"{path}: no such model file"


def test_folder_and_non_utf8_file(tmp_path: Path) -> None:
    with pytest.raises(InputError, match="is a folder"):
        load_model(tmp_path)
    path = tmp_path / "latin1.toml"
    path.write_bytes(b'[airspace]\nname = "\xe9"\n')
    with pytest.raises(InputError, match="not UTF-8"):
        load_model(path)


def test_parse_model_names_its_source() -> None:
    with pytest.raises(InputError, match=r"^edited: \[aircraft\] count = 0 is out of range"):
        parse_model(edited("count = 4", "count = 0"), "edited")
    assert isinstance(parse_model(PAPER_TEXT), Model)


@given(speed=st.floats(allow_nan=True, allow_infinity=True))
def test_any_float_speed_loads_exactly_or_is_an_input_error(
    tmp_path_factory: pytest.TempPathFactory, speed: float
) -> None:
    path = tmp_path_factory.mktemp("speed") / "x.toml"
    path.write_text(
        edited("ground_speed_mps = 44.4", f"ground_speed_mps = {speed!r}"), encoding="utf-8"
    )
    try:
        loaded = load_model(path).aircraft.ground_speed_mps
    except InputError as exc:
        assert "[aircraft] ground_speed_mps" in str(exc)
        assert "> 0 and <= 200 (m/s)" in str(exc)
        assert not (math.isfinite(speed) and 0 < speed <= 200)
    else:
        assert loaded == speed
        assert 0 < speed <= 200


def test_geodetic_anchor_is_optional_with_the_documented_default(tmp_path: Path) -> None:
    m = load_model()
    assert m.airspace.anchor == model_mod.DEFAULT_ANCHOR
    text = edited("anchor_lat_deg = 47.6\n", "")
    text = text.replace("anchor_lon_deg = -122.3\n", "")
    path = tmp_path / "no-anchor.toml"
    path.write_text(text, encoding="utf-8")
    assert load_model(path).airspace == m.airspace


@pytest.mark.parametrize("old, new, expected", [
    ("anchor_lat_deg = 47.6", "anchor_lat_deg = 95.0",
     "[airspace] anchor_lat_deg = 95.0 is out of range"),
    ("anchor_lon_deg = -122.3", "anchor_lon_deg = -190",
     "[airspace] anchor_lon_deg = -190 is out of range"),
    ("anchor_lat_deg = 47.6", 'anchor_lat_deg = "47.6N"',
     "[airspace] anchor_lat_deg = \"47.6N\" has the wrong type"),
])
def test_bad_geodetic_anchor(tmp_path: Path, old: str, new: str, expected: str) -> None:
    assert expected in load_error(tmp_path, edited(old, new))
