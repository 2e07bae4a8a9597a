"""The worker pool: results in order or as they come, errors and dead workers reported, and
nothing left running."""

import os
import signal

import pytest

from aamverify.parallel import WorkerError, pool_map

_STATE: dict = {}


def _init(offset: int) -> None:
    _STATE["offset"] = offset


def _add(x: int) -> int:
    return x + _STATE["offset"]


def _fail_on_7(x: int) -> int:
    if x == 7:
        raise ValueError("seven")
    return x


def _die_on_5(x: int) -> int:
    if x == 5:
        os.kill(os.getpid(), signal.SIGKILL)
    return x


@pytest.mark.parametrize("workers", [1, 2, 3])
def test_results_in_order(workers):
    assert list(pool_map(_add, range(50), workers, _init, (100,), chunksize=4)) == [
        x + 100 for x in range(50)]


def test_unordered_results_are_all_there():
    out = list(pool_map(_add, range(50), 2, _init, (1,), chunksize=3, ordered=False))
    assert sorted(out) == [x + 1 for x in range(50)]


def test_empty_input():
    assert list(pool_map(_add, [], 2, _init, (0,))) == []


def test_worker_exception_is_raised_in_the_parent():
    with pytest.raises(ValueError, match="seven") as info:
        list(pool_map(_fail_on_7, range(20), 2, _init, (0,), chunksize=2))
    assert any("in a worker process" in note for note in info.value.__notes__)


def test_dead_worker_is_an_error_not_a_hang():
    with pytest.raises(WorkerError, match="died"):
        list(pool_map(_die_on_5, range(20), 2, _init, (0,), chunksize=2))


def test_stopping_early_reaps_the_workers():
    import multiprocessing as mp

    gen = pool_map(_add, range(10_000), 2, _init, (0,), chunksize=10)
    assert next(gen) == 0
    gen.close()
    assert mp.active_children() == []
