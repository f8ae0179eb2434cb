#!/usr/bin/env bash
# Issue 36's first lever for plate_stack: many more layouts (the expert is free). 200 more plate_stack
# demonstrations (seeds 1100-1299, beside plate_v5's 1000-1099; clean plan labels, the rebuilt codec), then
# B's recipe from scratch on the three sets (only the data differs from B: plate_stack frames go from 62% to
# about 83% of the windows), evaluated on development seeds 0-19 and compared paired with B, then on all 40
# development seeds beside B (scripts/issue36_dev40.sh). About 2.5 h on 2 CPU cores after
# scripts/issue36_shift.sh's B; every step resumes if rerun.
#   bash scripts/issue36_more_layouts.sh
set -euo pipefail
cd "$(dirname "$0")/.."
PY=.venv/bin/python
source scripts/run_steps.sh  # trained RUN STEPS, precision_of RUN, require_eval_dev RUN
B=runs/v3/rolling
require_eval_dev "$B"
PREC=$(precision_of "$B")
FROZEN=(--codec runs/frozen/codec --vision runs/frozen/vision)
$PY -m rwam_drake.collect --tasks plate_stack --episodes 200 --seed-start 1100 --workers 2 --codec runs/frozen/codec \
    --plan-labels --out datasets/plate_more
RUN=runs/v3/rolling_more
trained "$RUN" 9000 || $PY -m rwam_drake.train --data datasets/plate_v5 datasets/plate_more datasets/doll_bead_v2 \
    --vision runs/frozen/vision --out "$RUN" --threads 2 --snapshot-every 1500 --compile --precision "$PREC"
$PY -m rwam_drake.evaluate --checkpoint "$RUN" "${FROZEN[@]}" --rollouts 20 --workers 2 --out "$RUN/eval_dev"
$PY -m rwam_drake.experiments.compare --run B="$B/eval_dev" --run more="$RUN/eval_dev" --methods rolling \
    --out runs/v3/compare_more
bash scripts/issue36_dev40.sh "$B" "$RUN"
echo "done: $RUN/eval_dev, runs/v3/compare_more/compare.md, runs/v3/compare_dev40_rolling-rolling_more/compare.md"
