#!/usr/bin/env bash
# Issue 36, item 5: does the imagination earn its place? After scripts/issue36_shift.sh's B (trained and
# evaluated on development seeds 0-19):
#   1. B in closed loop with each cycle's carried video replaced by the still world (evaluate --imagination
#      still), on the same seeds, compared paired with B's own evaluation;
#   2. one lever, a 3000-step fine-tune of B at lr 5e-4 with half of the rolling samples' action chunks
#      noised at the level two chunks on (train --action-lag-p 0.5 --action-lag 2: the video beside them is
#      the cleaner, so worth reading), evaluated carried and still alike.
# The goal: a model whose success drops by 10 points or more with the still world, at or above B's own.
# About 2 h on 2 CPU cores; every step resumes if rerun.
#   bash scripts/issue36_imagination.sh
set -euo pipefail
cd "$(dirname "$0")/.."
PY=.venv/bin/python
source scripts/run_steps.sh  # trained RUN STEPS, precision_of RUN, require_eval_dev RUN
B=runs/v3/rolling
require_eval_dev "$B"
PREC=$(precision_of "$B")
FROZEN=(--codec runs/frozen/codec --vision runs/frozen/vision)
still() {  # RUN: its development seeds with the still world
  $PY -m rwam_drake.evaluate --checkpoint "$1" "${FROZEN[@]}" --rollouts 20 --workers 2 --imagination still \
      --out "$1/eval_dev_still"
}
still "$B"
$PY -m rwam_drake.experiments.compare --run carried="$B/eval_dev" --run still="$B/eval_dev_still" --methods rolling \
    --out "$B/compare_still"

RUN=runs/v3/ft_lag
trained "$RUN" 3000 || $PY -m rwam_drake.train --data datasets/plate_v5 datasets/doll_bead_v2 --init-from "$B" \
    --vision runs/frozen/vision --lr 5e-4 --steps 3000 --action-lag-p 0.5 --action-lag 2 --threads 2 --compile \
    --precision "$PREC" --out "$RUN"
$PY -m rwam_drake.evaluate --checkpoint "$RUN" "${FROZEN[@]}" --rollouts 20 --workers 2 --out "$RUN/eval_dev"
still "$RUN"
$PY -m rwam_drake.experiments.compare --run lag="$RUN/eval_dev" --run lag_still="$RUN/eval_dev_still" --run B="$B/eval_dev" \
    --methods rolling --out "$RUN/compare_still"
echo "done: $B/compare_still/compare.md, $RUN/compare_still/compare.md"
