"""One way to fan work out over worker processes, shared by every batch job.

Workers are forked, so the parent's lattice tables and compiled kernels are inherited rather
than rebuilt, and each worker runs ``initializer(*initargs)`` once to set its per-process
state. Each worker has a pipe of its own: the parent hands it the next chunk of items when it
returns the previous one, so no lock or queue is shared between processes and stopping is
simple. When anything interrupts the parent while the workers run (an exception, Ctrl-C, a
SIGTERM handler raising ``KeyboardInterrupt``) every worker is killed and reaped before the
exception goes on: nothing hangs in a pool's teardown and no worker is left behind. Forking
and reaping are critical sections in which SIGINT/SIGTERM handlers are held back and run
after (see :func:`_signals_held`). Workers ignore SIGINT (Ctrl-C reaches the whole process
group; the parent handles it) and die at once on SIGTERM. With one worker the same code runs
in-process, which keeps tests (and their monkeypatches) simple.
"""

from __future__ import annotations

import itertools
import multiprocessing as mp
import pickle
import signal
import threading
import traceback
from collections.abc import Callable, Generator, Iterable, Iterator
from contextlib import contextmanager
from multiprocessing.connection import Connection, wait
from typing import Any, TypeVar, cast

__all__ = ["WorkerError", "pool_map"]

_T = TypeVar("_T")
_R = TypeVar("_R")
_STOP_SIGNALS = {signal.SIGINT, signal.SIGTERM}


class WorkerError(RuntimeError):
    """A worker process died without returning its chunk."""


def pool_map(fn: Callable[[_T], _R], items: Iterable[_T], workers: int,
             initializer: Callable[..., None] | None = None, initargs: tuple[Any, ...] = (),
             chunksize: int = 16, ordered: bool = True) -> Generator[_R, None, None]:
    """Yield ``fn(item)`` for each item: in input order, or as they finish if not ``ordered``
    (``initializer``, if any, run once per process first).

    An exception raised by ``fn`` in a worker is raised here (with the worker's traceback as a
    note); the other workers are then stopped. Consume it under ``contextlib.closing`` so that
    an exception in the consuming loop stops the workers there and then, not when the
    generator is collected."""
    if workers <= 1:
        if initializer is not None:
            initializer(*initargs)
        yield from map(fn, items)
        return
    chunks = enumerate(_chunked(items, max(1, chunksize)))
    ctx = mp.get_context("fork")
    procs: list[Any] = []
    conns: list[Connection] = []
    try:
        with _signals_held():  # no interruption between a fork and its bookkeeping
            for _ in range(workers):
                mine, theirs = ctx.Pipe()
                proc = ctx.Process(target=_worker, daemon=True,
                                   args=(theirs, [*conns, mine], fn, initializer, initargs))
                proc.start()
                procs.append(proc)
                conns.append(mine)
                theirs.close()
        busy: dict[Connection, Any] = {}
        for conn, proc in zip(conns, procs, strict=True):
            _hand_out(conn, proc, chunks, busy)
        done: dict[int, list[_R]] = {}
        next_index = 0
        while busy:
            for ready in wait(list(busy)):
                conn = cast(Connection, ready)
                proc = busy.pop(conn)
                index, results, error = _receive(conn, proc)
                if error is not None:
                    raise error
                _hand_out(conn, proc, chunks, busy)
                if not ordered:
                    yield from results
                    continue
                done[index] = results
                while next_index in done:
                    yield from done.pop(next_index)
                    next_index += 1
    finally:
        _stop(procs, conns)


def _chunked(items: Iterable[_T], size: int) -> Iterator[list[_T]]:
    it = iter(items)
    while chunk := list(itertools.islice(it, size)):
        yield chunk


def _hand_out(conn: Connection, proc: Any, chunks: Iterator[tuple[int, list]],
              busy: dict[Connection, Any]) -> None:
    """Send the worker its next chunk and mark it busy, or tell it to finish."""
    task = next(chunks, None)
    conn.send(task)
    if task is not None:
        busy[conn] = proc


def _receive(conn: Connection, proc: Any) -> tuple[int, list, BaseException | None]:
    try:
        return conn.recv()
    except EOFError:
        proc.join(1.0)
        raise WorkerError(f"worker process {proc.pid} died (exit code {proc.exitcode}) "
                          "before returning its chunk") from None


@contextmanager
def _signals_held() -> Iterator[None]:
    """Run the body uninterrupted by SIGINT/SIGTERM; a handler due meanwhile runs after it.

    Two layers, because neither is enough alone. The thread mask is inherited by a forked
    child, so a worker cannot be signalled before it installs its own handlers. But it covers
    only this thread: numpy's and numba's threads leave the signals unblocked, the kernel
    delivers to them, and Python then runs the handler in the main thread anyway, between a
    fork and its bookkeeping (which orphaned a worker). So the Python handlers are swapped for
    a recorder too, where that is possible (the main thread only)."""
    caught: list[int] = []
    previous = {}
    if threading.current_thread() is threading.main_thread():
        previous = {s: h for s in _STOP_SIGNALS if (h := signal.getsignal(s)) is not None}
        for signum in previous:
            signal.signal(signum, lambda got, _frame: caught.append(got))
    old_mask = signal.pthread_sigmask(signal.SIG_BLOCK, _STOP_SIGNALS)
    try:
        yield
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, old_mask)
        for signum, handler in previous.items():
            signal.signal(signum, handler)
        if caught:  # now the real handler (or the default action) takes it
            signal.raise_signal(caught[0])


def _stop(procs: list[Any], conns: list[Connection]) -> None:
    """Kill the workers still running and reap them all, uninterrupted."""
    with _signals_held():
        for proc in procs:
            if proc.exitcode is None:
                proc.kill()
        for proc in procs:
            proc.join()
        for conn in conns:
            conn.close()


def _worker(conn: Connection, parent_ends: list[Connection], fn: Callable,
            initializer: Callable[..., None] | None, initargs: tuple[Any, ...]) -> None:
    """A worker's loop: chunks in, results out, until told to finish or the parent is gone.

    The fork copied the parent's ends of the pipes made so far, this worker's own among them;
    they are closed first, or the worker would hold its own pipe open and never see the
    parent go."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    signal.pthread_sigmask(signal.SIG_UNBLOCK, _STOP_SIGNALS)
    for end in parent_ends:
        end.close()
    try:
        if initializer is not None:
            initializer(*initargs)
        while (task := conn.recv()) is not None:
            index, chunk = task
            reply: tuple[int, list | None, BaseException | None]
            try:
                reply = (index, [fn(item) for item in chunk], None)
            except Exception as exc:  # noqa: BLE001 - handed to the parent, which raises it
                reply = (index, None, _portable(exc))
            conn.send(reply)
    except (EOFError, BrokenPipeError):  # the parent has gone: nothing to report to
        pass
    finally:
        conn.close()


def _portable(exc: Exception) -> BaseException:
    """``exc`` with the worker's traceback as a note, or a RuntimeError carrying it when the
    exception does not pickle."""
    text = "".join(traceback.format_exception(exc))
    try:
        exc.add_note(f"in a worker process:\n{text}")
        pickle.dumps(exc)
        return exc
    except Exception:  # noqa: BLE001 - any pickling failure
        return RuntimeError(f"a worker raised an exception that does not pickle:\n{text}")
