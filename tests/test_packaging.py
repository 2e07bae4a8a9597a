"""The installed package is the source tree: every subpackage is listed for setuptools, and a
wheel built from the tree holds every module and data file (three subpackages missing from the
list broke ``aamverify compile`` and ``prove coordination`` after ``pip install .``)."""

from __future__ import annotations

import shutil
import subprocess
import sys
import tomllib
import zipfile
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def _source_packages() -> set[str]:
    return {".".join(p.parent.relative_to(ROOT).parts)
            for p in (ROOT / "aamverify").rglob("__init__.py") if "__pycache__" not in p.parts}


def test_every_subpackage_is_listed_for_setuptools():
    listed = set(tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]
                 ["packages"])
    assert _source_packages() - listed == set()
    assert listed - _source_packages() == {"aamverify._models"}


@pytest.mark.slow
def test_the_wheel_holds_every_module_and_the_data_files(tmp_path):
    # from a copy without build/: setuptools would pack a stale build/lib's modules too
    src = tmp_path / "src"
    shutil.copytree(ROOT, src, ignore=shutil.ignore_patterns(
        "build", ".git", "reports", "__pycache__", "tests", "properties", "benchmarks",
        "*.egg-info"))
    done = subprocess.run([sys.executable, "-m", "pip", "wheel", "--no-deps", "-w",
                           str(tmp_path), str(src)], capture_output=True, text=True, check=False)
    assert done.returncode == 0, done.stderr[-2000:]
    wheel = next(tmp_path.glob("aamverify-*.whl"))
    names = set(zipfile.ZipFile(wheel).namelist())
    modules = {str(p.relative_to(ROOT)) for p in (ROOT / "aamverify").rglob("*.py")
               if "__pycache__" not in p.parts}
    assert modules - names == set()
    assert {"aamverify/_models/paper.toml", "aamverify/_models/coordination.toml",
            "aamverify/daa/configs/paper-1.00nmi.conf",
            "aamverify/study/paper_figures.toml", "aamverify/strategic/plans/r2-n4-d4.npz",
            "aamverify/strategic/plans/r2-n3-d4.npz"} <= names
