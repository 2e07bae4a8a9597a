"""One way to fan work out over worker processes, shared by every batch job.

Workers are forked, so the parent's lattice tables are inherited rather than rebuilt, and each
worker runs ``initializer(*initargs)`` once to set its per-process state. With one worker the
same code runs in-process, which keeps tests (and their monkeypatches) simple.
"""

from __future__ import annotations

import multiprocessing as mp
from collections.abc import Callable, Iterable, Iterator
from typing import Any, TypeVar

_T = TypeVar("_T")
_R = TypeVar("_R")


def pool_map(fn: Callable[[_T], _R], items: Iterable[_T], workers: int,
             initializer: Callable[..., None], initargs: tuple[Any, ...] = (),
             chunksize: int = 16, ordered: bool = True) -> Iterator[_R]:
    """Yield ``fn(item)`` for each item: in input order, or as they finish if not ``ordered``."""
    if workers <= 1:
        initializer(*initargs)
        yield from map(fn, items)
        return
    with mp.get_context("fork").Pool(workers, initializer, initargs) as pool:
        run = pool.imap if ordered else pool.imap_unordered
        yield from run(fn, items, chunksize=chunksize)
