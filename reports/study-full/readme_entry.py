# ruff: noqa: E501  (a one-off helper of finish.sh, removed with this folder)
"""Print (and with --splice, put in place of the sample's) the reports/README.md entry of the
full study, from its summaries. Used by finish.sh."""
import json
import os
import re
import sys
from pathlib import Path

root = Path(sys.argv[1]) if len(sys.argv) > 1 and sys.argv[1] != "--splice" else Path(os.environ.get("MAIN", "/work/main") + "/reports/study")
S = {p.parent.name: json.loads(p.read_text()) for p in root.glob("*/summary.json")}
STUDY_ORDER = ["collab_u", "strategic_u", "daa_u0.66nmi", "daa_u1.00nmi", "collab_rec",
               "daa_rec0.66nmi", "daa_rec1.00nmi"]  # the study's --sets
order0 = ["daa_u0.66nmi", "daa_u1.00nmi", "strategic_u", "daa_rec0.66nmi", "daa_rec1.00nmi",
         "collab_u", "collab_rec"]
order = [s for s in order0 if s in S]
cpu = sum(S[s]["cpu_time_s"] for s in order)
n = sum(S[s]["scenarios"] for s in order)
text = (root / "README.md").read_text()
tally = re.search(r"Of (\d+) statements: (.*)\.", text)
lines = [f"- `study/` — `aamverify study --out reports/study --sets "
         f"{','.join(STUDY_ORDER)} --workers 2`:",
         f"  **the full study, every scenario of all seven sets** ({n:,} simulations, "
         f"{cpu:,.0f} CPU s = {cpu/3600:.1f} CPU h, about {cpu/7200:.1f} h on 2 cores), flown by commit 369303f (code",
         f"  version `{S['collab_u']['code_version']}`) from a detached worktree across several sessions, resumed from the",
         "  committed rows each time (`--resume` refuses other code and re-flies three rows of each set",
         "  bit for bit). `study/README.md` has Figs 8–11 (PNG and tables), the paper's stated figures",
         f"  side by side ({tally.group(1)} statements: {tally.group(2)}), findings (a)–(e) and the explanations;",
         "  `study/analysis.py` (output `analysis.txt`) the figures behind the explanations. Rows:",
         "  `study/<set>/chunks/part-000000.parquet` (every row, zstd; pandas and polars read it as is;",
         "  `study/pack.py` packed them and checked them bit for bit); `study --resume` with the frozen",
         "  code rebuilds `scenarios.parquet` from them (not committed: the same rows).",
         "  | set | HMD mean / min (m) | violations | excursions | timeouts (linear/loop/other) | extra mean / std (m) | CPU s |",
         "  | --- | --- | --- | --- | --- | --- | --- |"]
for s in order:
    d = S[s]
    ch = d.get("timeout_chains", {})
    lines.append(f"  | {s} | {d['hmd_mean_m']:,.1f} / {d['hmd_min_m']:,.1f} | "
                 f"{d['hmd_violation']['count']:,} ({100*d['hmd_violation']['rate']:.2f} %) | "
                 f"{d['excursion']['count']:,} ({100*d['excursion']['rate']:.2f} %) | "
                 f"{d['timeout']['count']:,} ({ch.get('linear',0):,}/{ch.get('loop',0):,}/{ch.get('other',0):,}) | "
                 f"{d['extra_distance_mean_m']:,.1f} / {d['extra_distance_std_mean_m']:,.1f} | {d['cpu_time_s']:,.0f} |")
entry = "\n".join(lines) + "\n"
print(entry)
if "--splice" in sys.argv:
    p = Path(os.environ.get("MAIN", "/work/main") + "/reports/README.md")
    r = p.read_text()
    a = r.index("- `study/` — `aamverify study --out reports/study --sample 500")
    b = r.index("reports/study-full --workers 2`, then replace this folder).") + len(
        "reports/study-full --workers 2`, then replace this folder).\n")
    p.write_text(r[:a] + entry + r[b:])
