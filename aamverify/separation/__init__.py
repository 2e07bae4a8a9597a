"""Separation of the flown cell methods: the local reference shapes, the geometric lemma (decided
by Z3 and by arb interval branch-and-bound), the tracking tube and the prover combining them
(docs/separation.md)."""
