"""Timeout chains of the DAA sets, stateful DAA against the earlier loop, on the committed
sample (``--sample 4000 --seed 0``): how many timeouts, and how many of them are linear, loop
or other (``aamverify.flight.chains``, the paper's Appendix A).

    python reports/daa/chains.py [--sample 4000] [--seed 0]
"""

from __future__ import annotations

import argparse
import dataclasses
import random
from collections import Counter

from aamverify.flight.chains import classify_chain
from aamverify.flight.kinds import fly_scenario, setup_of
from aamverify.model import load_model


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sample", type=int, default=4000)
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()
    base = load_model(None)
    variants = {"stateful": base,
                "alert-only": dataclasses.replace(
                    base, daa=dataclasses.replace(base.daa, bands_hysteresis=False))}
    radius = base.airspace.excursion_factor * base.airspace.cell_spacing_m
    print("| set | DAA | scenarios | timeouts | linear | loop | other |")
    print("|---|---|---|---|---|---|---|")
    for set_name in ("daa_u1.00nmi", "daa_u0.66nmi"):
        for label, model in variants.items():
            setup = setup_of(model, set_name, kinds=("daa",))
            count = setup.family.count
            ids = sorted(random.Random(args.seed).sample(range(count), args.sample))
            kinds = Counter(classify_chain(fly_scenario(setup, i).trajectory, radius)
                            for i in ids)
            t = sum(v for k, v in kinds.items() if k != "none")
            share = {k: f"{kinds[k]} ({100 * kinds[k] / t:.0f} %)" if t else "0"
                     for k in ("linear", "loop", "other")}
            print(f"| {set_name} | {label} | {len(ids)} | {t} ({100 * t / len(ids):.1f} %) | "
                  f"{share['linear']} | {share['loop']} | {share['other']} |", flush=True)


if __name__ == "__main__":
    main()
