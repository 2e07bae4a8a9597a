"""``prove separation`` at other decision periods: D per set at each Δt of a list, beside the
falsifier's range (0.5 … 2 s, no crossing found in it) and the 0.66 nmi target.

    PYTHONPATH=$PWD python benchmarks/prove_separation_dt.py [--dt 0.5 1.5 2] [--sets S ...]

Each Δt is a model file: ``models/paper.toml`` with ``decision_period_s`` changed (and the
safe protocol file built on it, for the Collaborative sets), written to a temporary folder and
proved as ``aamverify prove separation --model FILE [--protocol FILE]`` proves it. The tracker,
the routes' phases, the capture radius and the destination's tail all follow Δt. A list of
values is proved, not the interval between them (docs/separation.md, "Left").
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

from aamverify.flight.kinds import setup_of
from aamverify.model import load_model
from aamverify.separation.delay import TARGET_M
from aamverify.separation.prove import intruder_timing, prove_separation
from aamverify.separation.routes import set_routes
from aamverify.separation.shapes import geometry_of
from aamverify.separation.tube_model import Tracker

ROOT = Path(__file__).resolve().parents[1]


def _files(folder: Path, dt: float) -> tuple[Path, Path]:
    """The paper's model file and the safe protocol file at decision period ``dt``."""
    paper = (ROOT / "models" / "paper.toml").read_text(encoding="utf-8")
    line = "decision_period_s = 1.0"
    if paper.count(line) != 1:
        raise SystemExit(f"models/paper.toml: expected one line {line!r}")
    model = folder / f"paper-dt{dt:g}.toml"
    model.write_text(paper.replace(line, f"decision_period_s = {dt!r}"), encoding="utf-8")
    safe = (ROOT / "models" / "collaborative-safe.toml").read_text(encoding="utf-8")
    proto = folder / f"collaborative-safe-dt{dt:g}.toml"
    proto.write_text(safe.replace('model = "paper.toml"', f'model = "{model.name}"'),
                     encoding="utf-8")
    return model, proto


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--dt", nargs="+", type=float, default=[0.5, 1.5, 2.0])
    ap.add_argument("--sets", nargs="+", default=["strategic_u", "collab_u"])
    ap.add_argument("--workers", type=int, default=2)
    args = ap.parse_args()
    print("set          dt (s)  verdict  D_ref (m)  w (m)     D (m)      D >= 0.66 nmi  wall")
    with tempfile.TemporaryDirectory() as tmp:
        for dt in args.dt:
            model_file, proto = _files(Path(tmp), dt)
            m = load_model(model_file)
            g = geometry_of(m.airspace.cell_spacing_m, m.aircraft.ground_speed_mps,
                            m.aircraft.turn_rate_rad_s, m.simulation.decision_period_s)
            tr = Tracker(m.aircraft.ground_speed_mps, m.aircraft.turn_rate_rad_s,
                         m.simulation.decision_period_s)
            for name in args.sets:
                t0 = time.perf_counter()
                setup = setup_of(m, name, protocol_file=None if name == "strategic_u"
                                 else str(proto))
                routes = set_routes(setup, workers=args.workers)
                r = prove_separation(name, g, 1999.9, routes, tr, 900.0,
                                     intruder=intruder_timing(setup), workers=args.workers)
                wall = time.perf_counter() - t0
                d_ref = min(lem.d for lem in r.lemmas)
                w = "—" if r.tube.width is None else f"{r.tube.width:.3f}"
                d = "—" if r.d is None else f"{r.d:.3f}"
                ok = "—" if r.d is None else ("yes" if r.d >= TARGET_M else "no")
                print(f"{name:12s} {dt:6g}  {r.verdict.value:7s}  {d_ref:9.1f}  {w:8s}  "
                      f"{d:9s}  {ok:13s}  {wall:.1f} s", flush=True)
                for u in r.unknown:
                    print(f"    UNKNOWN: {u}")


if __name__ == "__main__":
    main()
