#!/usr/bin/env bash
# Issue 36's final table from nothing, when runs/ and datasets/ were lost with the machine: only what the
# table needs, with the choice already made on the development seeds (scripts/issue36_choose.py chose the
# more-layouts run, with the no-video ablation beside it; docs/results.md). The frozen parts and the three
# demonstration sets are rebuilt (scripts/rebuild_frozen.sh and plate_more's 200 layouts), the two recipes
# retrained from scratch (rolling_more: B's recipe on plate_v5 + plate_more + doll_bead_v2; rolling_novideo:
# the same recipe, --no-video, on plate_v5 + doll_bead_v2, as first trained), each scored on development
# seeds 0-19 to check that the rebuild reproduces its record (a check, not a new choice), and then
# scripts/issue36_final.sh runs the test seeds once. Retrained models are new models: their rounding (the
# CPU, fp32 where it has no bf16 units) is recorded in their train_config.yaml, and they are collected and
# evaluated at physics 2 (plate_stack and doll_place at 10 ms; the choice was made at physics 1). About 12 h on
# 2 AVX2 cores; every step resumes or is skipped if rerun.
#   bash scripts/issue36_rebuild.sh
set -euo pipefail
cd "$(dirname "$0")/.."
PY=.venv/bin/python
source scripts/run_steps.sh  # trained RUN STEPS, precision_of RUN
bash scripts/rebuild_frozen.sh
FROZEN=(--codec runs/frozen/codec --vision runs/frozen/vision)
$PY -m rwam_drake.collect --tasks plate_stack --episodes 200 --seed-start 1100 --workers 2 --codec runs/frozen/codec \
    --plan-labels --out datasets/plate_more
MORE=runs/v3/rolling_more
NOVIDEO=runs/v3/rolling_novideo
PREC=$(precision_of "$MORE")  # the ablation takes the chosen run's rounding, whichever CPU resumes it
trained "$MORE" 9000 || $PY -m rwam_drake.train --data datasets/plate_v5 datasets/plate_more datasets/doll_bead_v2 \
    --vision runs/frozen/vision --out "$MORE" --threads 2 --snapshot-every 1500 --compile --precision "$PREC" --no-progress
[ -f "$MORE/eval_dev/results.json" ] || $PY -m rwam_drake.evaluate --checkpoint "$MORE" "${FROZEN[@]}" \
    --rollouts 20 --workers 2 --out "$MORE/eval_dev"
trained "$NOVIDEO" 9000 || $PY -m rwam_drake.train --data datasets/plate_v5 datasets/doll_bead_v2 \
    --vision runs/frozen/vision --no-video --out "$NOVIDEO" --threads 2 --snapshot-every 1500 --compile \
    --precision "$PREC" --no-progress
[ -f "$NOVIDEO/eval_dev/results.json" ] || $PY -m rwam_drake.evaluate --checkpoint "$NOVIDEO" "${FROZEN[@]}" \
    --rollouts 20 --workers 2 --out "$NOVIDEO/eval_dev"
bash scripts/issue36_final.sh "$MORE" "$NOVIDEO"
