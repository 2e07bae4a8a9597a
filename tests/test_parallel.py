"""The worker pool: results in order or as they come, errors and dead workers reported, and
nothing left running."""

import contextlib
import os
import signal

import pytest

from aamverify.execution.pool import WorkerError, pool_map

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


def test_signal_to_another_thread_between_fork_and_bookkeeping_leaves_no_worker(monkeypatch):
    """A SIGTERM taken by some other thread (numpy and numba start threads that do not block
    it) just after a worker is forked: the handler's KeyboardInterrupt still reaches the
    caller, and that worker, like the others, is killed and reaped rather than orphaned."""
    import threading

    def interrupt(signum, frame):
        raise KeyboardInterrupt

    idle = threading.Event()
    bystander = threading.Thread(target=idle.wait, daemon=True)  # does not block SIGTERM
    bystander.start()
    forked: list[int] = []
    real_fork = os.fork

    def fork_then_signal():
        pid = real_fork()
        if pid:  # the parent, before multiprocessing has recorded the child
            forked.append(pid)
            signal.pthread_kill(bystander.ident, signal.SIGTERM)
            for _ in range(1000):  # bytecodes: where Python would run the handler
                pass
        return pid

    previous = signal.signal(signal.SIGTERM, interrupt)
    monkeypatch.setattr(os, "fork", fork_then_signal)
    try:
        with pytest.raises(KeyboardInterrupt):
            list(pool_map(_add, range(1000), 2, _init, (0,), chunksize=1))
    finally:
        signal.signal(signal.SIGTERM, previous)
        monkeypatch.undo()
        idle.set()
    assert forked
    for pid in forked:  # reaped, not a zombie nor still running
        with pytest.raises(ChildProcessError):
            os.waitpid(pid, os.WNOHANG)


def test_workers_finish_when_the_parent_dies_without_cleaning_up(tmp_path):
    """A parent killed outright cannot stop its workers; they must see their pipe close and
    exit on their own rather than wait for work for ever (holding the parent's stdout)."""
    import subprocess
    import sys
    import textwrap

    script = tmp_path / "parent.py"
    script.write_text(textwrap.dedent("""
        import os, time
        from aamverify.execution.pool import pool_map
        def nap(x):
            time.sleep(0.05)
            return x
        gen = pool_map(nap, range(10_000), 2, lambda: None, chunksize=1)
        next(gen)
        os._exit(0)  # no finally, no atexit: the workers are on their own
    """))
    proc = subprocess.Popen([sys.executable, str(script)], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, start_new_session=True,
                            env={**os.environ, "PYTHONPATH": os.getcwd()})
    try:  # returns only once every holder of the pipes (each worker) has exited
        proc.communicate(timeout=30)
    finally:
        with contextlib.suppress(ProcessLookupError):
            os.killpg(proc.pid, signal.SIGKILL)
    assert proc.returncode == 0
