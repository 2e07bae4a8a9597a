"""The bounded proof method: two independent searches of every configuration of a set to the
horizon H — Z3 over bit-vectors (:mod:`.z3_engine`) and CP-SAT over one-hot state
(:mod:`.cpsat_engine`). Each decides the properties it is asked for; which ones the inductions
already proved is :mod:`aamverify.collaborative.prove`'s business. Imports no other proof
method."""
