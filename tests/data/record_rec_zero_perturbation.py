"""Record the SHA-256 digests of a few DAA recovery flights (``daa_rec*``), for the
zero-perturbation regression test of the recovery kernel's perturbation inputs
(``tests/test_sim_rec_perturb.py``). Run from a checkout:
``python tests/data/record_rec_zero_perturbation.py``.

The committed ``rec_zero_perturbation_digests.json`` was recorded from commit 344c910, the
recovery kernel before it had departure delay, speed and heading errors, wind and sensor noise:
with all of them zero it must still fly these cases bit for bit. Re-record only when the
recovery loop changes on purpose.
"""

from __future__ import annotations

import hashlib
import json
import subprocess
from pathlib import Path

# (set, scenario, regulars, appearance time or None, decision period or None): the paper's
# scenarios (a deviation-free one, timeout chains, an excursion), fewer regulars, and the two
# perturbations the kernel had before (appearance time, decision period)
CASES = (
    ("daa_rec1.00nmi", 0, (0, 1, 2), None, None),
    ("daa_rec1.00nmi", 5, (0, 1, 2), None, None),
    ("daa_rec1.00nmi", 5867, (0, 1, 2), None, None),
    ("daa_rec1.00nmi", 27487, (0, 1), None, None),
    ("daa_rec1.00nmi", 123456, (0, 1, 2), 71.3, 1.0),
    ("daa_rec1.00nmi", 0, (0,), 241.0, None),
    ("daa_rec0.66nmi", 0, (0, 1, 2), None, None),
    ("daa_rec0.66nmi", 9, (2,), None, None),
    ("daa_rec0.66nmi", 289022, (0, 1, 2), 0.0, 2.0),
    ("daa_rec0.66nmi", 373679, (0, 1, 2), 45.2, 0.5),
)
OUT = Path(__file__).with_name("rec_zero_perturbation_digests.json")


def key(case: tuple) -> str:
    set_name, sid, regs, appear, dt = case
    return f"{set_name}:{sid}:{','.join(map(str, regs))}:{appear}:{dt}"


def rec_case(case: tuple):
    """The recovery :class:`aamverify.flight.kinds.Case` of a row of :data:`CASES`."""
    from aamverify.flight.kinds import Case

    set_name, sid, regs, appear, dt = case
    values = {}
    if appear is not None:
        values["appear_time_s"] = appear
    if dt is not None:
        values["decision_period_s"] = dt
    return Case("daa-recovery", set_name, sid, regs, values)


def digest(flight, metrics) -> str:
    """SHA-256 over the bytes of every array of a recovery flight (``flight``: its
    :class:`~aamverify.flight.recovery.RecoveryFlight`, a
    :class:`~aamverify.flight.kinds.Flight`'s ``recovery``) and its main metrics."""
    import numpy as np

    t = flight.trajectory
    h = hashlib.sha256()
    for a in (t.state, t.turn, t.turn_time, t.end_step, t.arrived, t.alert, flight.mode,
              flight.obey, flight.deviated, flight.resumes):
        h.update(np.ascontiguousarray(a).tobytes())
    h.update(np.array([flight.track_error_m, metrics.hmd_m, metrics.hmd_sampled_m,
                       metrics.max_radius_m, *metrics.flight_time_s, *metrics.extra_m]
                      ).tobytes())
    return h.hexdigest()


def main() -> None:
    from aamverify.flight.kinds import fly_case
    from aamverify.model import load_model

    model = load_model(None)
    out = {}
    for case in CASES:
        f = fly_case(model, rec_case(case))
        out[key(case)] = digest(f.recovery, f.metrics)
    commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True,
                            text=True, check=False).stdout.strip()
    OUT.write_text(json.dumps({"recorded_at_commit": commit, "digests": out}, indent=1) + "\n")
    print(f"wrote {OUT}")


if __name__ == "__main__":
    main()
