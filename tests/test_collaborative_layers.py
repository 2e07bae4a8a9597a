"""The layout of ``aamverify/collaborative/``: one subpackage per proof method, none importing
another; the shared modules below them import none; every semantics labels the document's
rules R1–R11 (the vocabulary's; a semantics that does not encode the progress variant's R10 and
R11 says so by name) and reads the timing view instead of the protocol's raw ticks.

Imports are read by ``tests/importgraph.py``; the layers of the whole package are
``tests/test_layers.py``'s."""

from __future__ import annotations

import re
from pathlib import Path

import pytest
from importgraph import imports as _imports

from aamverify.collaborative.vocabulary import RULES

ROOT = Path(__file__).resolve().parents[1]
PKG = ROOT / "aamverify" / "collaborative"
NAME = "aamverify.collaborative"
METHODS = ("explicit", "bounded", "induction", "reference", "lockstep")
#: Above the methods: they combine them (and may import any): the verdict, the cross-check,
#: the bounded fallback past the play budget, its Dask split, the ranking measurements.
COMBINERS = ("prove", "crosscheck", "bounded_fallback", "scale_out", "ranking")
#: Every encoding of the protocol's rules.
SEMANTICS = ("explicit/semantics.py", "bounded/z3_engine.py", "bounded/cpsat_engine.py",
             "induction/z3_step.py", "induction/cpsat_step.py", "reference/interpreter.py",
             "lockstep/semantics.py")


def _layer(module: str) -> str | None:
    """The part of the package a module name belongs to: a method, a combiner, "shared"."""
    if not module.startswith(NAME + "."):
        return None
    first = module[len(NAME) + 1:].split(".")[0]
    if first in METHODS or first in COMBINERS:
        return first
    return "shared"


def _modules() -> list[Path]:
    return sorted(p for p in PKG.rglob("*.py") if "__pycache__" not in p.parts)


def test_the_layout_is_one_subpackage_per_method():
    assert {p.name for p in PKG.iterdir() if p.is_dir() and p.name != "__pycache__"} \
        == set(METHODS)
    for m in METHODS:
        assert (PKG / m / "__init__.py").exists()


@pytest.mark.parametrize("path", _modules(), ids=lambda p: str(p.relative_to(PKG)))
def test_no_method_imports_another_and_shared_modules_import_none(path):
    here = _layer(".".join(path.relative_to(ROOT).with_suffix("").parts))
    if here in COMBINERS:
        return
    bad = sorted(m for m in _imports(path)
                 if _layer(m) not in (None, "shared", here))
    assert not bad, f"{path.relative_to(ROOT)} ({here}) imports {bad}"


def test_the_layering_check_sees_each_form_of_import(tmp_path):
    """A probe module in ``bounded/`` importing three other methods, each a different way: the
    parser finds all three (so the test above can fail)."""
    probe = tmp_path / "aamverify" / "collaborative" / "bounded" / "probe.py"
    probe.parent.mkdir(parents=True)
    probe.write_text("import aamverify.collaborative.explicit.semantics\n"
                     "def f(x):\n"
                     "    from ..induction.invariant import by_induction\n"
                     "    importlib.import_module(f'aamverify.collaborative.reference.{x}')\n")
    assert {_layer(m) for m in _imports(probe, tmp_path)} >= {"explicit", "induction",
                                                              "reference"}


@pytest.mark.parametrize("name", SEMANTICS)
def test_every_semantics_labels_every_rule(name):
    text = (PKG / name).read_text(encoding="utf-8")
    labels = set(re.findall(r"\bR(\d+)\b", text))
    rules = {k[1:] for k in RULES}
    assert labels >= rules, f"{name} lacks {sorted(rules - labels, key=int)}"
    assert labels <= rules, f"{name} has rule labels the document does not: {labels - rules}"


def test_the_vocabulary_has_the_documents_rules():
    doc = (ROOT / "docs" / "protocols" / "collaborative.md").read_text(encoding="utf-8")
    assert list(RULES) == [f"R{k}" for k in range(1, 12)]
    for label in RULES:
        assert f"**{label} (" in doc, f"{label} is not a rule of the document"


@pytest.mark.parametrize("path", _modules(), ids=lambda p: str(p.relative_to(PKG)))
def test_ticks_are_read_through_the_timing_view(path):
    """Q is read from the protocol once (``Protocol.ticks``); only the loader reads the raw key."""
    if path.name == "protocol.py":
        return
    assert ".ticks_per_cell" not in path.read_text(encoding="utf-8")


def test_the_vocabulary_has_the_documents_violations_and_events():
    """Each violation kind is named in the bullet of the property it breaks (the document's
    "Properties"), and every event kind is one of the document's "Events"."""
    from aamverify.collaborative.vocabulary import EVENTS, VIOLATIONS

    doc = (ROOT / "docs" / "protocols" / "collaborative.md").read_text(encoding="utf-8")
    props = doc[doc.index("## Properties"):doc.index("## Timing families")]
    bullets = {m.group(1).lower(): m.group(2)
               for m in re.finditer(r"- \*\*(\w+)\*\*:(.*?)(?=\n- |\n\n)", props, re.S)}
    for kind, prop in VIOLATIONS.items():
        assert f"`{kind}`" in bullets[prop], (kind, prop)
    events = doc[doc.index("## Events"):doc.index("### Precisions")]
    assert [k for k in EVENTS if f"`{k}`" not in events] == []
    assert len(set(EVENTS)) == len(EVENTS) and set(VIOLATIONS) < set(EVENTS)
