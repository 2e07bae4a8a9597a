"""The DAA sets side by side: the stateful DAA (DAIDALUS's hysteresis of alerts, bands and
resolutions, the closed-loop default) against the earlier alert-hysteresis-only loop and the
paper's statements. Reads the committed campaign summaries and prints a Markdown table.

    python reports/daa/compare.py > reports/daa/README-table.md
"""

from __future__ import annotations

import json
from pathlib import Path

HERE = Path(__file__).resolve().parents[1]
FT = 0.3048
ROWS = (
    ("scenarios", lambda s: f"{s['scenarios']:,}"),
    ("HMD mean (nmi)", lambda s: f"{s['hmd_mean_nmi']:.3f}"),
    ("HMD minimum (m)", lambda s: f"{s['hmd_min_m']:.0f} (scenario {s['hmd_min_scenario']})"),
    ("HMD violations (< 0.66 nmi)",
     lambda s: f"{s['hmd_violation']['count']} ({100 * s['hmd_violation']['rate']:.2f} %)"),
    ("scenarios under 2,000 ft", lambda s: f"{s['scenarios_under_2000ft']}"),
    ("scenarios under 500 ft (NMAC)", lambda s: f"{s['scenarios_under_500ft']}"),
    ("excursion rate", lambda s: f"{100 * s['excursion']['rate']:.1f} %"),
    ("timeout rate", lambda s: f"{100 * s['timeout']['rate']:.1f} %"),
    ("timeouts: linear / loop / other", lambda s: _chains(s)),
    ("extra distance, mean (m)", lambda s: f"{s['extra_distance_mean_m']:.0f}"),
    ("extra distance, per-scenario std, mean (m)",
     lambda s: f"{s['extra_distance_std_mean_m']:.0f}"),
    ("CPU s (scenarios per CPU s)",
     lambda s: f"{s['cpu_time_s']:.0f} ({s['scenarios_per_cpu_s']:.1f})"),
)


def _chains(s: dict) -> str:
    """Shares of the timeouts per chain class (aamverify.flight.chains), when the summary has
    them."""
    c = s.get("timeout_chains")
    n = s["timeout"]["count"]
    if not c or not n:
        return ""
    return " / ".join(f"{100 * c[k] / n:.0f} %" for k in ("linear", "loop", "other"))


PAPER = {
    "daa_u1.00nmi": {"HMD violations (< 0.66 nmi)": "4 instances (of 122,415)",
                     "scenarios under 2,000 ft": "1 (1,725 ft)",
                     "excursion rate": "high (Fig. 9)", "timeout rate": "high (Fig. 9)"},
    "daa_u0.66nmi": {"excursion rate": "high (Fig. 9)", "timeout rate": "high (Fig. 9)"},
}


def load(path: Path) -> dict | None:
    return json.loads(path.read_text()) if path.exists() else None


def main() -> None:
    for name in ("daa_u1.00nmi", "daa_u0.66nmi"):
        cols = [("stateful, sample", load(HERE / name / "summary.json")),
                ("alert-only, same sample", load(HERE / name / "summary-alert-only.json")),
                ("stateful, full set", load(HERE / name / "summary-full.json")),
                ("alert-only, full set", load(HERE / name / "summary-full-alert-only.json"))]
        cols = [(label, s) for label, s in cols if s is not None]
        print(f"### {name}\n")
        print("| | " + " | ".join(label for label, _ in cols) + " | paper |")
        print("|---" * (len(cols) + 2) + "|")
        for row, fmt in ROWS:
            cells = [fmt(s) for _, s in cols]
            print(f"| {row} | " + " | ".join(cells) + f" | {PAPER[name].get(row, '')} |")
        print("\n" + "; ".join(f"{label}: {s['coverage']}" for label, s in cols) + ".\n")


if __name__ == "__main__":
    main()
