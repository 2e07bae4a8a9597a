"""Where a result comes from: the code version (a hash of every source file), the libraries the
numbers depend on, and file and id-list hashes — what a campaign manifest, a Dask worker check
and a replay file record, so that rows of two versions of the code are never mixed."""

from __future__ import annotations

import hashlib
import os
import platform
from collections.abc import Sequence
from functools import cache
from importlib.metadata import PackageNotFoundError, version
from pathlib import Path

import numpy as np

import aamverify

__all__ = ["code_version", "file_sha256", "ids_sha256", "libraries", "model_sha256"]


def file_sha256(path: str | os.PathLike) -> str:
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def model_sha256(source: str | os.PathLike, base: str | os.PathLike = "") -> str:
    """A model file's hash: its bytes', and for a file that builds on another (``model =
    "paper.toml"``) of both, so that it changes when the base does. A complete file's hash is
    :func:`file_sha256` of it, as it always was."""
    own = file_sha256(source)
    if not base:
        return own
    return hashlib.sha256(f"{own}:{file_sha256(base)}".encode()).hexdigest()


def ids_sha256(ids: Sequence[int]) -> str:
    return hashlib.sha256(np.asarray(ids, dtype=np.int64).tobytes()).hexdigest()


@cache
def libraries() -> dict[str, str]:
    """Versions of the interpreter and the numeric libraries the rows depend on (recorded in
    the manifest for the reader; a resume compares rows, not these, see :meth:`Store.rows_of`)."""
    out = {"python": platform.python_version()}
    for name in ("numpy", "numba", "llvmlite", "ortools", "z3-solver", "pyarrow"):
        try:
            out[name] = version(name)
        except PackageNotFoundError:
            out[name] = "absent"
    return out


def code_version() -> str:
    """``VERSION+src.HASH``: the package version and a hash of every source file of the
    installed package, so that a resume never mixes rows of two versions of the code."""
    root = Path(aamverify.__file__).parent
    h = hashlib.sha256()
    for p in sorted(root.rglob("*.py")):
        h.update(str(p.relative_to(root)).encode())
        h.update(p.read_bytes())
    return f"{aamverify.__version__}+src.{h.hexdigest()[:12]}"
