"""The [coordination] table of a model file: optional, defaults to the paper's DAA (every file
without it loads and hashes as before), validated like every other table, and files that build
on a complete model file."""

from __future__ import annotations

import dataclasses
import pickle
from pathlib import Path

import pytest

from aamverify.errors import InputError
from aamverify.model import Coordination, default_models_dir, load_model, parse_model

MODELS = default_models_dir()
PAPER_TEXT = (MODELS / "paper.toml").read_text(encoding="utf-8")
FILES = sorted(MODELS.glob("coordination*.toml")) + sorted((MODELS / "mutants" / "coordination")
                                                            .glob("*.toml"))


def _old_hash(m) -> int:
    """The model hash as computed before the table existed."""
    return hash((m.airspace, m.aircraft, m.simulation, m.daa, m.intruder, tuple(m.sets.items())))


def test_a_file_without_the_table_is_the_papers_daa_and_hashes_as_before() -> None:
    m = load_model()
    assert m.coordination == Coordination() and not m.coordination.enabled
    assert hash(m) == _old_hash(m)
    empty = parse_model(PAPER_TEXT + "\n[coordination]\n")
    assert empty == m and hash(empty) == hash(m)


def test_a_table_changes_the_model_and_its_hash() -> None:
    m = load_model()
    seq = parse_model(PAPER_TEXT + '\n[coordination]\nsequencing = "priority"\n')
    assert seq != m and seq.coordination.sequencing == "priority" and seq.coordination.enabled
    assert hash(seq) != _old_hash(seq)
    copy = pickle.loads(pickle.dumps(seq))
    assert copy == seq and copy.coordination == seq.coordination


@pytest.mark.parametrize("path", FILES, ids=lambda p: p.name)
def test_each_variant_file_is_the_paper_model_with_its_table(path: Path) -> None:
    m = load_model(path)
    assert m.source == str(path)
    assert dataclasses.replace(m, coordination=Coordination()) == load_model()
    assert m.coordination.enabled


@pytest.mark.parametrize("text, says", [
    ('[coordination]\nsequencing = "fifo"\n', 'sequencing = "fifo" is not one of the allowed'),
    ("[coordination]\nleader_stalls = -1\n", "leader_stalls = -1 is out of range"),
    ("[coordination]\nhold_radius_cells = 0\n", "hold_radius_cells = 0 is out of range"),
    ("[coordination]\nspeed = 1\n", "unknown key speed"),
    ("[coordination]\nreach_cells = 2.5\n", "reach_cells = 2.5 has the wrong type"),
])
def test_bad_values_are_one_error_naming_the_key(text: str, says: str) -> None:
    with pytest.raises(InputError, match="x.toml: \\[coordination\\]") as info:
        parse_model(PAPER_TEXT + "\n" + text, "x.toml")
    assert says in str(info.value)


def test_a_derived_file_takes_only_model_and_coordination(tmp_path: Path) -> None:
    (tmp_path / "paper.toml").write_text(PAPER_TEXT, encoding="utf-8")
    bad = tmp_path / "bad.toml"
    bad.write_text('model = "paper.toml"\n[aircraft]\ncount = 3\n', encoding="utf-8")
    with pytest.raises(InputError, match="unknown key aircraft at the top level of a file"):
        load_model(bad)
    chain = tmp_path / "chain.toml"
    chain.write_text('model = "bad.toml"\n', encoding="utf-8")
    with pytest.raises(InputError, match="builds on another file itself"):
        load_model(chain)
    missing = tmp_path / "missing.toml"
    missing.write_text('model = "nowhere.toml"\n', encoding="utf-8")
    with pytest.raises(InputError, match="nowhere.toml: no such model file"):
        load_model(missing)
    good = tmp_path / "good.toml"
    good.write_text('model = "paper.toml"\n[coordination]\nresolutions = "priority"\n',
                    encoding="utf-8")
    assert load_model(good).coordination == Coordination(resolutions="priority")


def test_every_coordination_field_states_its_rule_and_default() -> None:
    for f in dataclasses.fields(Coordination):
        assert "unit" in f.metadata and ({"min", "choices"} & set(f.metadata)), f.name
        assert f.default is not dataclasses.MISSING, f.name
        if "choices" in f.metadata:
            assert f.default == f.metadata["choices"][0], f.name  # the paper's is listed first


def test_a_derived_files_hash_covers_its_base(tmp_path) -> None:
    from aamverify.execution.provenance import file_sha256, model_sha256
    from aamverify.model import load_model as _load

    root = Path(__file__).resolve().parents[1] / "models"
    base = tmp_path / "paper.toml"
    base.write_text((root / "paper.toml").read_text())
    derived = tmp_path / "c.toml"
    derived.write_text('model = "paper.toml"\n\n[coordination]\nresolutions = "priority"\n')
    m = _load(derived)
    assert Path(m.base_source) == base
    before = model_sha256(m.source, m.base_source)
    assert model_sha256(base) == file_sha256(base)  # a complete file's hash as it always was
    base.write_text(base.read_text() + "\n# a comment changes the base's bytes\n")
    assert model_sha256(m.source, m.base_source) != before
