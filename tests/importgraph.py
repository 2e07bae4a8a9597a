"""Every module a Python file imports, read with :mod:`ast`: each ``import`` and ``from ...
import`` at any depth (so a function-local import counts too) and ``importlib.import_module``
of a constant or f-string prefix. Shared by the layer tests (``test_layers.py``, the whole
package; ``test_collaborative_layers.py``, inside ``aamverify/collaborative/``)."""

from __future__ import annotations

import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def imports(path: Path, root: Path = ROOT) -> set[str]:
    """Every module ``path`` imports (relative imports resolved against its package under
    ``root``), including ``importlib.import_module`` of a constant or f-string prefix."""
    tree = ast.parse(path.read_text(encoding="utf-8"))
    package = ".".join(path.relative_to(root).with_suffix("").parts[:-1])
    out: set[str] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            out.update(a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                parts = package.split(".")[:len(package.split(".")) - node.level + 1]
                base = ".".join(parts + ([base] if base else []))
            out.add(base)
            out.update(f"{base}.{a.name}" for a in node.names)  # `from pkg import module`
        elif isinstance(node, ast.Call) and getattr(node.func, "attr", "") == "import_module":
            arg = node.args[0] if node.args else None
            if isinstance(arg, ast.Constant) and isinstance(arg.value, str):
                out.add(arg.value)
            elif isinstance(arg, ast.JoinedStr):  # f"aamverify.collaborative.x.{...}"
                head = "".join(v.value for v in arg.values if isinstance(v, ast.Constant))
                out.add(head.rstrip("."))
    return out
