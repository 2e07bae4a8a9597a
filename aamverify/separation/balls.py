"""What the ball-arithmetic tube engines share (python-flint): a working precision, and a
comparison decided on the balls or refused."""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager

from flint import arb, ctx

__all__ = ["less", "precision"]


@contextmanager
def precision(bits: int) -> Iterator[None]:
    """FLINT's working precision set to ``bits`` for the block."""
    old = ctx.prec
    ctx.prec = bits
    try:
        yield
    finally:
        ctx.prec = old


def less(a: arb, b: arb | float, undecided: type[Exception]) -> bool:
    """``a < b`` decided on the balls; raises ``undecided`` where they overlap."""
    if a < b:
        return True
    if a >= b:
        return False
    raise undecided(f"cannot decide {a} < {b}")
