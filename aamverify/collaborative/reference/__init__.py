"""The reference proof method: the plain-Python interpreter written from the document
(:mod:`.interpreter`) and its runs over whole sets (:mod:`.engine`). Imports no other proof
method: the comparison with the kernel is :mod:`aamverify.collaborative.crosscheck`'s."""
