"""The layers of the whole package, written once: :data:`LAYERS`, bottom first. A module may
import the modules of its own part and of the parts of lower layers, never a higher layer nor
another part of its own layer; no two modules import each other, directly or round a circle;
and an import inside a function (which hides a dependency from the file's top) is the CLI's
(each command loads the library it uses, so that ``aamverify --help`` and every other command
start without it) or says why, on its line or above its block of imports.
``aamverify/collaborative/`` has its finer layers in ``test_collaborative_layers.py``;
``docs/architecture.md`` draws these."""

from __future__ import annotations

import ast
from pathlib import Path

import networkx as nx
import pytest
from importgraph import ROOT, imports

PKG = ROOT / "aamverify"
#: Bottom first: ``(layer, its parts)``; a part is a top-level module or subpackage.
LAYERS: tuple[tuple[str, tuple[str, ...]], ...] = (
    ("foundations", ("__init__", "errors", "verdict")),
    ("execution: worker pool, Dask, provenance", ("execution",)),
    ("model files", ("model",)),
    ("airspace", ("airspace",)),
    ("scenario families", ("scenarios",)),
    ("methods", ("strategic", "daa")),
    ("the Collaborative protocol (its regulars fly Strategic plans)", ("collaborative",)),
    ("the coordination variants' abstraction (its flights are checked against it)",
     ("coordination",)),
    ("flights", ("flight",)),
    ("campaigns and exchange", ("campaign", "exchange")),
    ("falsification, the study, separation proofs", ("falsify", "study", "separation")),
    ("command line", ("cli",)),
    ("entry point", ("__main__",)),
)
RANK = {part: k for k, (_, parts) in enumerate(LAYERS) for part in parts}


def _part(module: str) -> str | None:
    """The part of :data:`LAYERS` an ``aamverify`` module belongs to (``None``: not ours)."""
    if module == "aamverify":
        return "__init__"
    if not module.startswith("aamverify."):
        return None
    return module.split(".")[1]


def _name(path: Path, root: Path = ROOT) -> str:
    parts = path.relative_to(root).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _modules(pkg: Path = PKG) -> list[Path]:
    return sorted(p for p in pkg.rglob("*.py") if "__pycache__" not in p.parts)


def violations(paths: list[Path], root: Path = ROOT) -> list[str]:
    """Every import against the layers, as ``module imports module (why)``."""
    out = []
    for path in paths:
        name = _name(path, root)
        here = _part(name) if name != "aamverify" else "__init__"
        for target in sorted(imports(path, root)):
            there = _part(target)
            if there is None or there == here or there not in RANK or here not in RANK:
                continue
            if RANK[there] > RANK[here]:
                out.append(f"{name} imports {target} (a higher layer)")
            elif RANK[there] == RANK[here]:
                out.append(f"{name} imports {target} (another part of its layer)")
    return out


def cycles(paths: list[Path], root: Path = ROOT) -> list[list[str]]:
    """The circles of module imports (each a strongly connected set of two or more modules)."""
    names = {_name(p, root): p for p in paths}
    g = nx.DiGraph()
    for name, path in names.items():
        for target in imports(path, root):
            # `from pkg import module` names a module; `from module import name` does not
            hit = target if target in names else target.rsplit(".", 1)[0]
            if hit in names and hit != name:
                g.add_edge(name, hit)
    return [sorted(c) for c in nx.strongly_connected_components(g) if len(c) > 1]


def unexplained_local_imports(paths: list[Path], root: Path = ROOT) -> list[str]:
    """Function-local imports outside the CLI without a comment: on their line, or on the
    line above their block of imports."""
    out = []
    for path in paths:
        if _part(_name(path, root)) == "cli":
            continue
        lines = path.read_text(encoding="utf-8").split("\n")
        for fn in ast.walk(ast.parse("\n".join(lines))):
            if not isinstance(fn, (ast.FunctionDef, ast.AsyncFunctionDef)):
                continue
            for node in ast.walk(fn):
                if isinstance(node, (ast.Import, ast.ImportFrom)):
                    k = node.lineno - 1
                    above = k - 1
                    while lines[above].strip().startswith(("import ", "from ")):
                        above -= 1
                    if "#" not in lines[k] and "#" not in lines[above]:
                        out.append(f"{path.relative_to(root)}:{node.lineno}: "
                                   f"{lines[k].strip()}")
    return out


def test_every_part_of_the_package_has_its_layer():
    parts = {p.stem if p.is_file() else p.name for p in PKG.iterdir()
             if (p.suffix == ".py" or (p / "__init__.py").exists()) and p.name != "__pycache__"}
    assert parts - set(RANK) == set(), "new parts need a place in LAYERS"
    assert set(RANK) - parts == set(), "LAYERS names parts the package has not"


@pytest.mark.parametrize("path", _modules(), ids=lambda p: str(p.relative_to(PKG)))
def test_imports_point_down_the_layers(path):
    assert violations([path]) == []


def test_no_module_imports_round_a_circle():
    assert cycles(_modules()) == []


def test_function_local_imports_say_why():
    assert unexplained_local_imports(_modules()) == []


def test_the_checks_find_an_upward_import_a_circle_and_a_silent_local_import(tmp_path):
    """A fabricated package with each fault: every check reports it (so the tests above can
    fail)."""
    pkg = tmp_path / "aamverify"
    (pkg / "flight").mkdir(parents=True)
    (pkg / "__init__.py").write_text("")
    (pkg / "flight" / "__init__.py").write_text("")
    (pkg / "model.py").write_text("from aamverify.flight import loop\n")  # upward
    (pkg / "flight" / "loop.py").write_text("import aamverify.flight.kin\n")
    (pkg / "flight" / "kin.py").write_text(  # a circle, hidden in a function, no reason
        "def f():\n    from aamverify.flight import loop\n")
    (pkg / "strategic.py").write_text("import aamverify.daa\n")  # same layer, other part
    (pkg / "daa.py").write_text("")
    mods = _modules(pkg)
    found = violations(mods, tmp_path)
    assert "aamverify.model imports aamverify.flight (a higher layer)" in found
    assert "aamverify.strategic imports aamverify.daa (another part of its layer)" in found
    assert cycles(mods, tmp_path) == [["aamverify.flight.kin", "aamverify.flight.loop"]]
    assert unexplained_local_imports(mods, tmp_path) == [
        "aamverify/flight/kin.py:2: from aamverify.flight import loop"]
