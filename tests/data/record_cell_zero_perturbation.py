"""Record the SHA-256 digests of a few cell-method flights (``collab_rec`` mostly, one each of
``strategic_u`` and ``collab_u``) flown through the cell falsifier
(:func:`aamverify.flight.kinds.fly_case`), for the zero-point regression test of the
perturbations added after them (``tests/test_fuzz_cells_zero.py``). Run from a checkout:
``python tests/data/record_cell_zero_perturbation.py``.

The committed ``cell_zero_perturbation_digests.json`` was recorded from commit d202f5a, before
``collab_rec`` had the intruder's appearance time and the cell sets the decision period as
perturbations: with those at their zero points (the paper's 30 s, 1 s) these cases must fly bit
for bit. Re-record only when the cell flights change on purpose.
"""

from __future__ import annotations

import hashlib
import json
import subprocess
from pathlib import Path

# (set, scenario, values): the paper's scenarios and, to pin the zero point of the new inputs
# under the perturbations that existed before, a late aircraft and a slow aircraft in a wind
CASES = (
    ("collab_rec", 0, {}),
    ("collab_rec", 7, {}),
    ("collab_rec", 12345, {}),
    ("collab_rec", 99991, {}),
    ("collab_rec", 300001, {}),
    ("collab_rec", 5, {"delay_s": (0.0, 20.0, 0.0, 35.5)}),
    ("collab_rec", 777, {"speed_error_mps": (-4.44, 1.0, 0.0, 2.5), "heading_error_deg":
                         (3.0, 0.0, -7.5, 0.0), "wind_speed_mps": 8.0,
                         "wind_from_deg": 200.0}),
    ("strategic_u", 12345, {}),
    ("collab_u", 99991, {"wind_speed_mps": 5.0, "wind_from_deg": 90.0}),
)
OUT = Path(__file__).with_name("cell_zero_perturbation_digests.json")


def key(case: tuple) -> str:
    set_name, sid, values = case
    return f"{set_name}:{sid}:{json.dumps(values, sort_keys=True)}"


def cell_case(case: tuple):
    """The cell :class:`aamverify.flight.kinds.Case` of a row of :data:`CASES`."""
    from aamverify.flight.kinds import Case

    set_name, sid, values = case
    return Case("cells", set_name, sid, None, dict(values))


def digest(status: str, flight, metrics, excess) -> str:
    """SHA-256 over the schedules, every trajectory array, the main metrics and the contract
    excess of a cell flight (``flight``: its :class:`~aamverify.flight.cells.CellFlight`, a
    :class:`~aamverify.flight.kinds.Flight`'s ``cells``)."""
    import numpy as np

    t = flight.trajectory
    h = hashlib.sha256(status.encode())
    for s in flight.schedules:
        h.update(np.array(s.cells, dtype=np.int64).tobytes())
        h.update(np.array(s.times, dtype=np.float64).tobytes())
    for a in (t.state, t.turn, t.turn_time, t.end_step, t.arrived, t.speed):
        h.update(np.ascontiguousarray(a).tobytes())
    h.update(np.array([flight.track_error_m, metrics.hmd_m, metrics.hmd_sampled_m,
                       metrics.max_radius_m, *metrics.flight_time_s, *metrics.extra_m]
                      ).tobytes())
    h.update(np.ascontiguousarray(excess).tobytes())
    return h.hexdigest()


def main() -> None:
    from aamverify.flight.kinds import fly_case
    from aamverify.model import load_model

    model = load_model(None)
    out = {}
    for case in CASES:
        f = fly_case(model, cell_case(case))
        out[key(case)] = digest(f.status, f.cells, f.metrics, f.contract_excess)
    commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True,
                            text=True, check=False).stdout.strip()
    OUT.write_text(json.dumps({"recorded_at_commit": commit, "digests": out}, indent=1) + "\n")
    print(f"wrote {OUT}")


if __name__ == "__main__":
    main()
