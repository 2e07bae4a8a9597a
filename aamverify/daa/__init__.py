"""DAIDALUS-compatible Detect-And-Avoid in the horizontal plane (see docs/daa.md).

Modules: ``params`` (the kernels' parameter vector), ``wellclear`` (WCV_TAUMOD and cylinder
detectors), ``alerting`` (levels, hysteresis), ``bands`` (kinematic track bands, recovery,
resolutions), ``kernels`` (the contract a jitted simulator calls), ``conformance`` (DAIDALUS
answer files: read, compute, score); DAIDALUS users' own files: ``daafile`` (``.daa`` traffic
files), ``conf`` (``.conf`` configurations and the shipped presets), ``alerting_csv``
(DaidalusAlerting's CSV: 3-D alerting, write, compare).

numba's on-disk cache (``cache=True``) tracks each function's own source file but not the
functions it calls, so a cached caller could keep running old code after a callee's file
changes. Unless ``NUMBA_CACHE_DIR`` is set, the cache therefore lives in a folder named after a
hash of the sources of every package with jitted code — this one and ``aamverify/flight/``,
whose loops call each other's kernels across files (set here, before any kernel is compiled).

Compiling is minutes of silence the first time (after an install, or an edit of those files):
the first kernel numba compiles rather than loads is logged once per process, at INFO on the
``aamverify`` logger, which the command line shows on a terminal.
"""

from __future__ import annotations

import hashlib
import logging
import os
import tempfile
from pathlib import Path

import numba
from numba.core import event


def _use_versioned_numba_cache() -> None:
    if os.environ.get("NUMBA_CACHE_DIR"):
        return

    here = Path(__file__).parent
    digest = hashlib.sha1()
    for path in sorted([*here.glob("*.py"), *(here.parent / "flight").glob("*.py")]):
        digest.update(f"{path.parent.name}/{path.name}".encode())
        digest.update(path.read_bytes())
    name = f"numba-{digest.hexdigest()[:12]}"
    for base in (here / "__pycache__", Path(tempfile.gettempdir()) / "aamverify-numba"):
        target = base / name
        try:
            target.mkdir(parents=True, exist_ok=True)
            probe = target / ".writable"
            probe.write_bytes(b"")
        except OSError:
            continue
        # numba sets it at run time from NUMBA_CACHE_DIR: not in the module as mypy reads it
        numba.config.CACHE_DIR = str(target)  # type: ignore[attr-defined]
        return


_use_versioned_numba_cache()


def cache_folder() -> str:
    """Where numba keeps the compiled kernels of this process."""
    return str(numba.config.CACHE_DIR)  # type: ignore[attr-defined]


class _FirstCompile(event.Listener):
    """Logs the first compilation of a process (numba's ``numba:compile`` event fires only when
    a kernel is not found in the cache)."""

    def __init__(self) -> None:
        self.said = False

    def on_start(self, ev: event.Event) -> None:
        if not self.said:
            self.said = True
            logging.getLogger("aamverify").info(
                "compiling the DAA and flight kernels for this machine (once after an install "
                "or a change of aamverify/daa or aamverify/flight; some minutes on "
                "2 cores); later runs load them from %s",
                numba.config.CACHE_DIR)  # type: ignore[attr-defined]

    def on_end(self, ev: event.Event) -> None:
        pass


event.register("numba:compile", _FirstCompile())
