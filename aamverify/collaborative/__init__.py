"""Collaborative cell allocation: the protocol of ``docs/protocols/collaborative.md`` and its
proofs. Shared modules (:mod:`.vocabulary`, :mod:`.protocol`, :mod:`.lattice`, :mod:`.timing`,
:mod:`.configs`, :mod:`.result`, :mod:`.rule`) below one subpackage per proof method
(:mod:`.explicit`, :mod:`.lockstep`, :mod:`.bounded`, :mod:`.induction`, :mod:`.reference`; none
imports another), combined by :mod:`.prove` and :mod:`.crosscheck` (``docs/architecture.md``)."""
