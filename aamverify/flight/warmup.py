"""Every numba kernel compiled ahead of use (``aamverify compile``): the first closed-loop
flight after an install otherwise spends a minute and a half compiling before it flies.

Numba compiles a kernel the first time it is called with argument types it has not seen, and
writes it to its on-disk cache (see :mod:`aamverify.daa`). This module calls each entry kernel
once with the types the commands use, by doing the smallest real piece of each command's work:
one scenario of the first set of each kind of flight (the DAA closed loop, the recovery loop,
the cell flights), one ``.daa`` file through DaidalusAlerting's computation, one stateless
band computation. The parts run on forked workers, two at a time: the recovery loop shares
the DAA loop's band kernels, so the two loops are one part and are compiled in order.
"""

from __future__ import annotations

import tempfile
import time
from collections.abc import Callable, Iterator
from contextlib import closing
from pathlib import Path

import numpy as np

from aamverify.daa.alerting_csv import alerting_files
from aamverify.daa.bands import direction_bands
from aamverify.daa.conf import load_conf
from aamverify.daa.params import params_array
from aamverify.execution.pool import pool_map
from aamverify.flight.kinds import scenario_row, sets_of, setup_of
from aamverify.model import Model

__all__ = ["PARTS", "compile_parts"]


def _closed_loops(model: Model) -> None:
    for kind in ("daa", "daa-recovery"):
        sets = sets_of(model, (kind,))
        if sets:
            scenario_row(setup_of(model, sets[0]), 0)


def _cell_flights(model: Model) -> None:
    for name in sets_of(model, ("cells",)):
        scenario_row(setup_of(model, name), 0)


_ENCOUNTER = """NAME sx sy sz trk gs vs time
[none] [m] [m] [m] [deg] [m/s] [m/s] [s]
own 0 0 300 90 50 0 0
intruder 4000 100 300 270 50 0 0
own 50 0 300 90 50 0 1
intruder 3950 100 300 270 50 0 1
"""


def _daa_files(model: Model) -> None:
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "encounter.daa"
        path.write_text(_ENCOUNTER)
        alerting_files([str(path)], [load_conf(None, "paper-1.00nmi")])
    daa = model.daa
    p = params_array(daa, daa.dthr_nmi[0], model.aircraft.ground_speed_mps,
                     model.aircraft.turn_rate_deg_s)
    own = np.array([0.0, 0.0, 50.0, 0.0])
    direction_bands(own, np.array([[4000.0, 100.0, -50.0, 0.0]]), p)


PARTS: tuple[tuple[str, Callable[[Model], None]], ...] = (
    ("the DAA and recovery closed loops", _closed_loops),
    ("the cell flights", _cell_flights),
    ("DaidalusAlerting and the stateless bands", _daa_files),
)
"""The parts of :func:`compile_parts`, the longest first (about 90 % of the time)."""


_MODEL: list[Model] = []
"""The model of the running :func:`compile_parts` (its forked workers inherit it)."""


def _remember(model: Model) -> None:
    _MODEL[:] = [model]


def _part(index: int) -> tuple[int, float]:
    start = time.perf_counter()
    PARTS[index][1](_MODEL[0])
    return index, time.perf_counter() - start


def compile_parts(model: Model, workers: int = 2) -> Iterator[tuple[str, float]]:
    """Compile (or load from numba's cache) every kernel of :data:`PARTS` for ``model``;
    yields each part's name and seconds as it finishes."""
    done = pool_map(_part, range(len(PARTS)), max(1, min(workers, len(PARTS))), _remember,
                    (model,), chunksize=1, ordered=False)
    with closing(done):
        for index, seconds in done:
            yield PARTS[index][0], seconds
