"""The induction proof method: what the unbounded proofs state and the ``Init ⇒ W`` check
(:mod:`.invariant`), the inductive step encoded twice — in Z3 (:mod:`.z3_step`) and in CP-SAT
(:mod:`.cpsat_step`) — and the harnesses that replay kernel plays as steps of the encodings
(:mod:`.cpsat_harness`; Z3's :class:`.z3_step.Replayer`). Imports no other proof method."""
