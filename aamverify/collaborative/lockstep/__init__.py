"""The lockstep proof method: a data-parallel interpreter written from the document alone
(:mod:`.semantics`: all configurations of a timing row stepped together with numpy) and its
runs over whole sets (:mod:`.engine`). Imports no other proof method."""
