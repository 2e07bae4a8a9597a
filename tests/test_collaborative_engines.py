"""The three engines give the same verdicts, property by property, on every protocol file of
the repo (faithful, safe and each seeded mutant), each on a slice where the explicit engine's
answer is known to be interesting: a violation for the faulty files, none for the safe one."""

from __future__ import annotations

import dataclasses
import glob
from pathlib import Path

import numpy as np
import pytest

from aamverify.collaborative import configs
from aamverify.collaborative.bounded import cpsat_engine, z3_engine
from aamverify.collaborative.explicit import semantics as sem
from aamverify.collaborative.explicit.engine import KIND_CODES, explicit_engine, explore
from aamverify.collaborative.protocol import load_protocol
from aamverify.collaborative.vocabulary import PROPERTIES

#: Minutes per protocol file on the shared 2-core machine: CI runs them, -m "not slow" does not.
pytestmark = pytest.mark.slow

ROOT = Path(__file__).resolve().parents[1]
# non-neighbour (12 candidates per cell) takes the symbolic engines past any CI budget on this
# slice; test_collaborative_z3.py and test_collaborative_cpsat.py catch it on a cheaper one.
FILES = [str(ROOT / "models" / "collaborative.toml"),
         str(ROOT / "models" / "collaborative-safe.toml"),
         *(p for p in sorted(glob.glob(str(ROOT / "models" / "mutants" / "*.toml")))
           if Path(p).stem != "non-neighbour")]
SCAN = {"collab_u": np.arange(0, 2000), "collab_rec": np.arange(0, 400)}


def _slice(protocol):
    """Up to two configurations and one timing row: a violating play if the explicit engine
    finds one in the scan (preferring collab_u), else a clean slice of collab_u."""
    for set_name in ("collab_u", "collab_rec"):
        cfg = configs.build(protocol, set_name, ids=SCAN[set_name])
        ex = explore(protocol, cfg.missions, cfg.attempts, cfg.is_intruder, cfg.ranks, cfg.plans)
        bad = np.argwhere(ex.status != sem.OK)
        if len(bad):
            s, w, _ = (int(x) for x in bad[0])
            ids = SCAN[set_name][[s, (s + 1) % len(SCAN[set_name])]]
            return _restrict(configs.build(protocol, set_name, ids=ids), w)
    return _restrict(configs.build(protocol, "collab_u", ids=SCAN["collab_u"][:2]), 0)


def _restrict(cfg, w):
    return dataclasses.replace(cfg, attempts=cfg.attempts[w:w + 1],
                               timing_names=cfg.timing_names[w:w + 1])


@pytest.mark.parametrize("path", FILES, ids=lambda p: Path(p).stem)
def test_three_engines_agree(path):
    protocol = load_protocol(path)
    cfg = _slice(protocol)
    explicit, ex = explicit_engine(protocol, cfg)
    expected = {p: explicit.verdicts[p] for p in PROPERTIES}
    if "safe" not in Path(path).stem:
        assert any(np.isin(ex.status, KIND_CODES[p]).any() for p in PROPERTIES), "slice too easy"
    for engine in (z3_engine, cpsat_engine):
        got = engine.check(protocol, cfg, time_limit_s=300.0)
        assert got.verdicts == expected, (engine.__name__, got.verdicts, expected, got.detail)
