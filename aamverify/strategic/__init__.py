"""The Strategic method: central cell-allocation plans, checked and proven optimal.

Semantics shared by every engine here (explicit search, plain-Python checker, CP-SAT, Z3):
time is in slots of one cell time; aircraft ``i`` is at its origin in slot 0 and moves to a
neighbouring cell every slot (no waiting in the air) until the slot ``F_i`` in which it reaches its
destination, after which it has left. No two present aircraft share a cell in a slot, and no two
swap cells across an edge between consecutive slots. Objective: minimum ``Σ F_i``.
"""

from aamverify.strategic.plan import Plan, Violation, check_plan, lower_bound

__all__ = ["Plan", "Violation", "check_plan", "lower_bound"]
