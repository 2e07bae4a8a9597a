"""Where a set is too large to play in full: a bounded search for counterexamples instead.

Enumeration explodes with the fleet (4,683 weak orders and 3.5 million configurations for six
aircraft on R = 2; 33 billion configurations on R = 3). Above a play budget, ``prove
collaborative`` does not enumerate: it searches a seeded random sample of the configurations
under every timing row and priority order (the explicit kernel, and the CP-SAT / Z3 bounded
searches per timing row when those engines run), and plays Hypothesis-drawn configurations with
real offsets and priority orders, whose violating configurations join the sample so that every
engine sees them. What this finds is a real, replayable counterexample; what it does not find is
not a proof, so every engine's PROVED over the sample is turned into UNKNOWN here, stating what
was searched. The inductions (exclusivity, legality, no stuck state) are not searches: their
``Init ⇒ W`` check is made over the whole family (:func:`family_init_violations`), so they
still prove the whole set.
"""

from __future__ import annotations

import dataclasses
import math
import random
import time
from dataclasses import dataclass

import numpy as np

from aamverify.collaborative.configs import Configs
from aamverify.collaborative.explicit import semantics as sem
from aamverify.collaborative.explicit.engine import play
from aamverify.collaborative.explicit.instance import one_configuration
from aamverify.collaborative.protocol import Protocol
from aamverify.collaborative.result import EngineResult
from aamverify.collaborative.scale_out import LOCAL, Executor
from aamverify.collaborative.timing import weak_order_array
from aamverify.collaborative.vocabulary import PROPERTIES, VIOLATIONS
from aamverify.scenarios import RecoveryFamily, UniformFamily, family_of
from aamverify.verdict import Verdict

__all__ = ["MAX_PLAYS", "Search", "demote", "drawn_violations", "plan", "set_plays"]

#: Plays above which a set is searched, not enumerated (the explicit engine plays about 170,000
#: plays per second on 2 cores at R = 2, N = 4: this is minutes).
MAX_PLAYS = 30_000_000


@dataclass(frozen=True)
class Search:
    """What a bounded search covers: ``sample`` configuration ids of the ``total`` (seeded),
    ``drawn`` Hypothesis plays, and the ids whose drawn plays violated a property."""
    total: int
    sample: np.ndarray
    seed: int
    drawn: int
    found: tuple[int, ...]
    wall_s: float

    def describe(self, configs: Configs) -> str:
        c = configs.coverage()
        found = (f"; configurations {list(self.found)} of drawn violating plays joined the "
                 "sample") if self.found else ""
        return (f"a bounded search, not the set: a random sample (seed {self.seed}) of "
                f"{len(self.sample):,} of its {self.total:,} configurations x {c['timings']:,} "
                f"timings x {c['priority_orders']:,} priority order(s) = {c['plays']:,} plays, "
                f"and {self.drawn:,} Hypothesis-drawn plays (real offsets, random priority "
                f"orders; shrinking included){found}")


def set_plays(protocol: Protocol, set_name: str, priorities: str) -> tuple[int, int, int]:
    """(configurations, timing rows, priority orders) of a whole set, without building it."""
    family = family_of(protocol.model, set_name)
    n = family.n_aircraft
    orders = math.factorial(n) if priorities == "all" else 1
    if isinstance(family, UniformFamily):
        rows = (len(weak_order_array(n)) if protocol.timing.uniform_offsets == "weak-orders"
                else 1)
    else:
        rows = len(protocol.timing.intruder_phases)
    return family.count, rows, orders


def plan(protocol: Protocol, set_name: str, priorities: str, max_plays: int = MAX_PLAYS,
         seed: int = 0) -> np.ndarray | None:
    """The sample of configuration ids to search when the set has more than ``max_plays``
    plays (about ``max_plays`` plays of it, every timing row and priority order each), or None
    when it is small enough to play in full."""
    count, rows, orders = set_plays(protocol, set_name, priorities)
    if count * rows * orders <= max_plays:
        return None
    k = max(1, min(count, max_plays // (rows * orders)))
    rng = np.random.default_rng(seed)
    ids = np.unique(rng.integers(0, count, size=k, dtype=np.int64))
    return ids


def drawn_violations(protocol: Protocol, set_name: str, examples: int, seed: int = 0,
                     executor: Executor = LOCAL) -> tuple[int, tuple[int, ...]]:
    """Hypothesis draws ``examples`` plays of the set — a configuration id, each regular's real
    departure offset in ``[0, T)`` (ties drawn too), a priority order, the intruder's phase —
    and plays them with the kernel; returns the plays drawn and the configuration ids of the
    violations found, one per property, each shrunk by Hypothesis. One search per property
    (one task each on a Dask ``executor``), each seeded from ``seed`` and its index."""
    per = max(1, examples // len(PROPERTIES))
    out = sorted(executor.map(_draw_for, (protocol, set_name, per, seed),
                              range(len(PROPERTIES))))
    found = [sid for _, _, sid in out if sid is not None]
    return sum(d for _, d, _ in out), tuple(dict.fromkeys(found))


def _draw_for(shared: tuple[Protocol, str, int, int], k: int) -> tuple[int, int, int | None]:
    """``(k, plays drawn, violating configuration id or None)`` of property ``k``'s search."""
    # Hypothesis is loaded only when a set outgrows the play budget: every other proof skips it
    from hypothesis import HealthCheck, find, settings
    from hypothesis import strategies as st
    from hypothesis.errors import NoSuchExample

    protocol, set_name, per, seed = shared
    family = family_of(protocol.model, set_name)
    n = family.n_aircraft
    recovery = isinstance(family, RecoveryFamily)
    regular = n - 1 if recovery else n
    cell = protocol.model.cell_time_s
    drawn = [0]

    @st.composite
    def plays(draw):
        sid = draw(st.integers(0, family.count - 1))
        pool = draw(st.lists(st.floats(0.0, cell, exclude_max=True, allow_nan=False),
                             min_size=1, max_size=max(1, regular), unique=True))
        offs = [pool[draw(st.integers(0, len(pool) - 1))] for _ in range(regular)]
        order = draw(st.permutations(range(n)))
        phase = draw(st.sampled_from(protocol.timing.intruder_phases))
        return sid, (None if recovery else offs), list(order), phase

    def status(case) -> int:
        sid, offs, order, phase = case
        drawn[0] += 1
        _, inst = one_configuration(protocol, set_name, sid, offs, order, phase)
        return play(protocol, inst)[0]

    prop = PROPERTIES[k]
    kinds = {sem.EVENT_NAMES.index(v) for v, p in VIOLATIONS.items() if p == prop}
    try:
        case = find(plays(), lambda c: status(c) in kinds,
                    settings=settings(max_examples=per, database=None, deadline=None,
                                      suppress_health_check=list(HealthCheck)),
                    random=random.Random(seed * 31 + k))
    except NoSuchExample:
        return k, drawn[0], None
    return k, drawn[0], int(case[0])


def demote(result: EngineResult, search: Search, configs: Configs,
           keep: frozenset[str] = frozenset()) -> EngineResult:
    """``result`` over a sample as a search: every PROVED not in ``keep`` (properties or parts
    the engine proved for the whole set, by induction) is UNKNOWN; counterexamples stand."""
    def down(key: str, v: Verdict) -> Verdict:
        return Verdict.UNKNOWN if v == Verdict.PROVED and key not in keep else v

    verdicts = {p: down(p, v) for p, v in result.verdicts.items()}
    parts = {q: down(q, v) for q, v in result.parts.items()}
    searched = [p for p in PROPERTIES if result.verdicts[p] == Verdict.PROVED and p not in keep]
    note = (f"; no violation of {', '.join(searched)} in {search.describe(configs)}: UNKNOWN, "
            "not a proof") if searched else ""
    return dataclasses.replace(result, verdicts=verdicts, parts=parts,
                               detail=result.detail + note)


def timed_search(protocol: Protocol, set_name: str, priorities: str, max_plays: int,
                 seed: int, examples: int, executor: Executor = LOCAL) -> Search | None:
    """The search plan of a set (None when it is small enough to play in full)."""
    start = time.perf_counter()
    ids = plan(protocol, set_name, priorities, max_plays, seed)
    if ids is None:
        return None
    drawn, found = (drawn_violations(protocol, set_name, examples, seed, executor) if examples
                    else (0, ()))
    if found:
        ids = np.unique(np.concatenate([ids, np.array(found, dtype=np.int64)]))
    count = set_plays(protocol, set_name, priorities)[0]
    return Search(count, ids, seed, drawn, found, time.perf_counter() - start)
