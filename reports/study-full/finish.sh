#!/bin/bash
# Run once the study in /work/runs/study-full has finished daa_rec1.00nmi (worktree of 369303f
# at /work/wt-study): packs the last set, writes reports/study/ by the frozen code from the
# packed rows, removes this folder and stages everything for one commit. DRY=1 MAIN=CLONE: a
# dry run on a clone with the six complete sets.
set -euo pipefail
DONE="collab_u strategic_u daa_u0.66nmi daa_u1.00nmi collab_rec daa_rec0.66nmi"  # packed here
ALL="$DONE daa_rec1.00nmi"
MAIN=${MAIN:-/work/main}; RUNS=${RUNS:-/work/runs/study-full}; DRY=${DRY:-0}
if [ "$DRY" = 1 ]; then SETS=$DONE; else SETS=$ALL; fi
cd ${MAIN}
cp reports/study-full/readme_entry.py /tmp/readme_entry.py
[ "$DRY" = 1 ] || test -f ${RUNS}/daa_rec1.00nmi/summary.json
for s in $ALL; do rm -rf reports/study/$s; done
rm -f reports/study/*.png reports/study/study.json reports/study/README.md
mkdir -p /tmp/src7 && ln -sfn ${RUNS}/daa_rec1.00nmi /tmp/src7/daa_rec1.00nmi
[ "$DRY" = 1 ] || python reports/study-full/pack.py /tmp/src7 --into reports/study | tee /tmp/pack.txt
for s in $DONE; do
  mkdir -p reports/study/$s/chunks
  cp reports/study-full/$s/campaign.json reports/study/$s/
  cp reports/study-full/$s/chunks/part-000000.parquet reports/study/$s/chunks/
done
cp aamverify/paper_figures.toml /work/wt-study/aamverify/paper_figures.toml
rm -rf /work/wt-study/reports/study && ln -s ${MAIN}/reports/study /work/wt-study/reports/study
cd /work/wt-study && PYTHONPATH=/work/wt-study python -m aamverify study --out reports/study --resume --workers 2 \
  --sets $SETS 2>&1 | tail -9 | tee /tmp/report.txt
cd ${MAIN} && python reports/study/analysis.py reports/study | tee reports/study/analysis.txt
git mv reports/study-full/pack.py reports/study/pack.py
git rm -q -r reports/study-full
ls reports/study reports/study/*/
sed -i 's#reports/study-full#reports/study#g' reports/study/pack.py
python - <<'PY'
from pathlib import Path
p = Path(".gitignore"); s = p.read_text()
s = s.replace("# study folders: the per-scenario rows are rebuilt by the command in their README\nreports/study/*/chunks/\nreports/study/*/scenarios.parquet\n",
              "# study folders: the packed chunks hold every row; a --resume rebuilds the table from them\nreports/study/*/scenarios.parquet\n")
p.write_text(s)
PY
MAIN=${MAIN} python /tmp/readme_entry.py --splice > /dev/null
git add -A reports .gitignore
git status --short | head -40
