"""``check collaborative``: the reference interpreter and the kernel, play by play.

Each play (configuration, timing row, priority row) of a set is played by the reference
interpreter (:mod:`aamverify.collaborative.reference`) and by the numba kernel
(:mod:`aamverify.collaborative.explicit`); the two must give the same events and the same
outcome. Like :mod:`.prove`, this module sits above the proof methods: it is the one place
where the two semantics meet — it converts the kernel's log rows to the trace vocabulary and
hands them to the reference's set run as the semantics to compare with.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from aamverify.collaborative.configs import Configs, Play, build
from aamverify.collaborative.explicit import semantics as sem
from aamverify.collaborative.explicit.engine import play
from aamverify.collaborative.explicit.instance import instance_of
from aamverify.collaborative.protocol import Protocol
from aamverify.collaborative.reference.engine import Disagreement, SetRun, run_set
from aamverify.collaborative.reference.interpreter import Outcome
from aamverify.errors import InputError
from aamverify.scenarios import family_of

__all__ = ["CrossCheck", "Disagreement", "crosscheck", "kernel_outcome", "select", "summary"]

#: The result of a comparison (the reference's set run, compared).
CrossCheck = SetRun


def kernel_outcome(protocol: Protocol, configs: Configs, s: int, w: int, r: int) -> Outcome:
    """The kernel's events and outcome for play (s, w, r), in the trace vocabulary."""
    status, log = play(protocol, instance_of(protocol, configs, Play(s, w, r)))
    names = sem.EVENT_NAMES
    events = tuple((t, a, names[k], c, o) for t, a, k, c, o in log.tolist())
    return Outcome(events, "ok" if status == sem.OK else sem.EVENT_NAMES[status])


def crosscheck(protocol: Protocol, configs: Configs, workers: int = 1,
               progress: Callable[[int], object] | None = None,
               ids: np.ndarray | None = None) -> CrossCheck:
    """Play every play of ``configs`` with the reference interpreter and the kernel and
    compare them; ``progress`` is called with the number of plays done."""
    return run_set(protocol, configs, kernel_outcome, workers, progress, ids)


def select(protocol: Protocol, set_name: str, sample: int | None = None, seed: int = 0,
           priorities: str = "file") -> tuple[Configs, np.ndarray | None]:
    """The configurations to check: the whole set, or ``sample`` of them drawn with ``seed``
    (sorted ids)."""
    ids = None
    if sample is not None:
        protocol.model.set(set_name)  # an unknown set is reported by the model
        count = family_of(protocol.model, set_name).count
        if not 1 <= sample <= count:
            raise InputError(f"--sample {sample}: allowed 1..{count} (the size of {set_name})")
        rng = np.random.default_rng(seed)
        ids = np.sort(rng.choice(count, size=sample, replace=False)).astype(np.int64)
    return build(protocol, set_name, priorities, ids), ids


def summary(protocol: Protocol, check: CrossCheck, context: int = 3) -> dict:
    """Plain data for printing or JSON: coverage, outcome counts, agreement, the first
    disagreement with the events around it."""
    c = check.configs
    out: dict = {
        "protocol": protocol.name, "protocol_file": protocol.source, "set": c.set_name,
        "verdict": str(check.verdict),
        "property": "the reference interpreter and the kernel give the same events and outcome "
                    "on every play",
        "coverage": {**c.coverage(), "whole_set": check.ids is None},
        "plays": check.plays, "outcomes": dict(sorted(check.outcomes.items())),
        "agreeing_plays": check.plays - check.disagreements if check.compared else None,
        "disagreeing_plays": check.disagreements if check.compared else None,
        "wall_s": round(check.wall_s, 2), "workers": check.workers,
        "plays_per_s": round(check.plays / check.wall_s, 1) if check.wall_s > 0 else None,
    }
    d = check.first_disagreement
    if d is not None:
        k = d.index
        lo = max(0, k - context)
        out["first_disagreement"] = {
            "scenario": check.scenario_id(d.config), "timing": c.timing_names[d.timing],
            "priority_ranks": [int(x) for x in c.ranks[d.priority]], "event_index": k,
            "kernel": {"status": d.kernel.status,
                       "events": [list(e) for e in d.kernel.events[lo:k + context]]},
            "reference": {"status": d.reference.status,
                          "events": [list(e) for e in d.reference.events[lo:k + context]]},
        }
    return out
