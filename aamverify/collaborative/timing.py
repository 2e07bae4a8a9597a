"""The timing families a Collaborative proof covers, and why they are finite.

Every aircraft holds each cell for one cell time ``T`` and decides only at its own cell
boundaries ``o_i + kT``. Two reservations of length ``T`` starting at ``o_i + aT`` and
``o_j + bT`` overlap exactly when ``a = b``, or ``a = b + 1`` and ``o_i < o_j``, or
``a = b − 1`` and ``o_i > o_j`` (for offsets in ``[0, T)``), and two boundaries coincide exactly
when ``a = b`` and ``o_i = o_j``. So the protocol sees the offsets only through their *weak
order* (which are equal, which smaller): every real offset vector in ``[0, T)^n`` behaves like
the integer vector of its ranks, and the 75 weak orders of four offsets (ordered set
partitions) cover all of them. The representative plays the ranks ``0..m-1`` as ticks, which is
sound only while every rank stays below one cell time ``Q``: so ``Q`` is at least the number of
aircraft (``Timing.q_for``; 4 ticks for up to four aircraft, ``n`` beyond).
``tests/test_collaborative.py`` and ``tests/test_collaborative_sizes.py`` (2..8 aircraft) check
this on random real offsets.
"""

from __future__ import annotations

import math
from functools import cache

import numpy as np


@cache
def weak_orders(n: int) -> tuple[tuple[int, ...], ...]:
    """Every weak order of ``n`` offsets as the rank of each (ranks 0..m-1, all used), in
    lexicographic order (the Fubini numbers: 75 for four aircraft, 545,835 for eight)."""
    return tuple(map(tuple, weak_order_array(n).tolist()))


@cache
def weak_order_array(n: int) -> np.ndarray:
    """:func:`weak_orders` as an ``(W, n)`` array, built by adding the last offset to each
    weak order of the first ``n - 1``: tied with one of their ``m`` ranks, or a new rank
    between (ranks at and above it move up); each weak order arises exactly once."""
    if n < 1:
        return np.zeros((1, 0), dtype=np.int64)
    rows = np.zeros((1, 1), dtype=np.int64)
    for k in range(2, n + 1):
        m = rows.max(axis=1) + 1
        parts = []
        for r in range(k):
            tie = rows[m > r]
            parts.append(np.column_stack([tie, np.full(len(tie), r)]))
            new = rows[m >= r]
            parts.append(np.column_stack([new + (new >= r), np.full(len(new), r)]))
        rows = np.concatenate(parts)
    order = np.lexsort(rows.T[::-1])
    return np.ascontiguousarray(rows[order])


def uniform_offsets(family: str, n: int) -> tuple[tuple[int, ...], ...]:
    """Departure ticks of ``collab_u``: every weak order, or everyone at 0."""
    if family == "synchronous":
        return ((0,) * n,)
    return weak_orders(n)


def attempt_tick(s: float, cell_time_s: float, ticks: int, phase: str) -> int:
    """The tick an entry attempt at real time ``s`` is played at: ``Q·⌊s/T⌋ + 1``
    ("interleaved", strictly between two boundaries), ``Q·⌊s/T⌋`` ("aligned", on the
    boundary), or by the attempt's own class ("as-timed": aligned exactly when ``s`` is a
    multiple of ``T``, as an appearance at t = 0 is; the falsifier's appearance times)."""
    k = math.floor(s / cell_time_s)
    on_boundary = s == k * cell_time_s if phase == "as-timed" else phase == "aligned"
    return ticks * k + (0 if on_boundary else 1)


def intruder_attempts(appear_s: float, wait_s: float, cell_time_s: float, ticks: int,
                      phase: str, horizon_cells: int) -> np.ndarray:
    """Ticks of the intruder's entry attempts up to the horizon.

    The regulars' boundaries are at multiples of ``T``. An attempt at real time ``s`` that is not
    on a boundary sees the same reservations as any other time strictly between the same two
    boundaries, so it is played at tick ``Q·⌊s/T⌋ + 1`` ("interleaved"; the paper's 30 s with
    40 s retries never lands on a boundary). The "aligned" phase plays the attempt on the
    boundary itself (tick ``Q·⌊s/T⌋``), the other class of real appearance times; "as-timed"
    plays each attempt in its own class (:func:`attempt_tick`). Repeated attempts between the
    same two boundaries are identical and kept once.
    """
    return np.array(_attempts(appear_s, wait_s, cell_time_s, ticks, phase, horizon_cells),
                    dtype=np.int64)


@cache
def _attempts(appear_s: float, wait_s: float, cell_time_s: float, ticks: int, phase: str,
              horizon_cells: int) -> tuple[int, ...]:
    """:func:`intruder_attempts` as a tuple, kept per timing (every play of a set asks)."""
    ticks_out: list[int] = []
    s = appear_s
    limit = horizon_cells * cell_time_s
    while s <= limit:
        tick = attempt_tick(s, cell_time_s, ticks, phase)
        if not ticks_out or ticks_out[-1] != tick:
            ticks_out.append(tick)
        if wait_s <= 0:
            break
        s += wait_s
    return tuple(ticks_out)


def describe_uniform(family: str, n: int) -> str:
    if family == "synchronous":
        return "all departures at t = 0"
    return (f"every real departure-offset vector in [0, T)^{n}: its {len(weak_orders(n))} weak "
            "orders (ties included), which is all the protocol can distinguish")


def describe_intruder(phases: tuple[str, ...], appear_s: float, wait_s: float) -> str:
    names = {"interleaved": f"the paper's timing (regulars at 0, intruder at {appear_s:g} s, "
                            f"retry every {wait_s:g} s) = every attempt time off a cell boundary",
             "aligned": "attempts on cell boundaries"}
    return "; ".join(names[p] for p in phases)
