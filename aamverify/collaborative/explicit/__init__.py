"""The explicit proof method: the numba kernel (:mod:`.semantics`, the executable semantics),
its instances (:mod:`.instance`), the exhaustive engine (:mod:`.engine`) and the kernel's
discrete traces (:mod:`.trace`). Imports no other proof method."""
