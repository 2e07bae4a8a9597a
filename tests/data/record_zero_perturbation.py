"""Record the SHA-256 digests of a few DAA trajectories, for the zero-perturbation regression
test (``tests/test_sim_perturb.py``). Run from a checkout:
``python tests/data/record_zero_perturbation.py``.

The committed ``zero_perturbation_digests.json`` was recorded from commit 588a373 (the kernel
before the perturbation inputs, whose DAA had alert hysteresis only); the test flies it with
``[daa] bands_hysteresis = false``, the variant that keeps that behaviour. Re-record it only
when that variant's behaviour changes on purpose (this script records the variant).
"""

from __future__ import annotations

import hashlib
import json
import subprocess
from pathlib import Path

SCENARIOS = {"daa_u0.66nmi": (7, 1234, 45678, 122414), "daa_u1.00nmi": (0, 7, 1234, 45678)}
FIELDS = ("state", "turn", "turn_time", "end_step", "arrived", "alert")
OUT = Path(__file__).with_name("zero_perturbation_digests.json")


def digest(traj) -> str:
    """SHA-256 over the bytes of every trajectory array."""
    h = hashlib.sha256()
    for name in FIELDS:
        h.update(getattr(traj, name).tobytes())
    return h.hexdigest()


def main() -> None:
    from dataclasses import replace

    from aamverify.flight.kinds import fly_scenario, setup_of
    from aamverify.model import load_model

    base = load_model(None)
    model = replace(base, daa=replace(base.daa, bands_hysteresis=False))
    out: dict = {}
    for set_name, ids in SCENARIOS.items():
        setup = setup_of(model, set_name, kinds=("daa",))
        for sid in ids:
            out[f"{set_name}:{sid}"] = digest(fly_scenario(setup, sid).trajectory)
    commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True,
                            text=True, check=False).stdout.strip()
    OUT.write_text(json.dumps({"recorded_at_commit": commit, "digests": out}, indent=1) + "\n")
    print(f"wrote {OUT}")


if __name__ == "__main__":
    main()
