"""Hypothesis profiles of the property suites, chosen by ``HYPOTHESIS_PROFILE`` (default ``ci``).

- ``ci``: bounded and deterministic (``derandomize=True``: the same examples on every run, so CI
  cannot flake; Hypothesis pairs it with no database, so CI replays the ``@example``
  counterexamples kept in the tests, then searches). About a minute on 2 cores.
- ``long``: 2,000 examples per property, random, reading and writing the committed database
  ``properties/hypothesis-db`` so every counterexample found is replayed first next time.
- ``dev``: 200 examples with the committed database (for a local look).

``load_profile`` is global to the pytest run, so in the full suite the Hypothesis tests under
``tests/`` get the selected profile too (with ``ci``: their own ``max_examples``, deterministic,
no deadline).
"""

from __future__ import annotations

import os
from pathlib import Path

from hypothesis import HealthCheck, settings
from hypothesis.database import DirectoryBasedExampleDatabase

DB = DirectoryBasedExampleDatabase(str(Path(__file__).parent / "hypothesis-db"))
COMMON = {"deadline": None, "suppress_health_check": [HealthCheck.too_slow,
                                                      HealthCheck.data_too_large],
          "print_blob": True}

settings.register_profile("ci", max_examples=100, derandomize=True, **COMMON)
settings.register_profile("long", max_examples=2000, database=DB, **COMMON)
settings.register_profile("dev", max_examples=200, database=DB, **COMMON)
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "ci"))
