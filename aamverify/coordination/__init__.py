"""Coordination on top of DAA (``docs/coordination.md``): the discrete abstraction of arrival
sequencing and priority-ordered resolutions, and its proofs. Shared modules
(:mod:`.vocabulary`, :mod:`.abstraction`, :mod:`.result`, :mod:`.rule`, :mod:`.mapping`) below
one module per method (:mod:`.explicit`, :mod:`.z3_engine`, :mod:`.cpsat_engine`; none imports
another), combined by :mod:`.prove`."""
