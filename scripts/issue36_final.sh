#!/usr/bin/env bash
# Issue 36, item 7: the final table, once the rolling model is chosen on the development seeds. Joint-WAM
# and Fast-WAM are trained with the chosen run's recipe on its data (only --method differs; its precision
# too), then rolling, joint, fast and the scripted expert run ONCE on the test seeds 40-79, 40 per task,
# with the rebuilt codec and frame encoder. Never rerun it to choose: the test seeds choose nothing.
# About 5 h on 2 CPU cores (two trainings of about 55 min each at bf16 + compile on an AVX-512 BF16 CPU,
# 480 rollouts); every step resumes if rerun.
#   bash scripts/issue36_final.sh RUN          (RUN: the chosen rolling run, e.g. runs/v3/rolling)
set -euo pipefail
cd "$(dirname "$0")/.."
PY=.venv/bin/python
source scripts/run_steps.sh  # trained RUN STEPS, precision_of RUN
RUN=${1:?usage: bash scripts/issue36_final.sh RUN  (the rolling run chosen on the development seeds)}
[ -f "$RUN/config.json" ] && [ -f "$RUN/train_config.yaml" ] || { echo "$RUN: not a finished training run" >&2; exit 2; }
grep -q '^init_from:' "$RUN/train_config.yaml" && { echo "$RUN is a fine-tune: the baselines would need its whole lineage; \
train the chosen recipe from scratch first" >&2; exit 2; }
PREC=$(precision_of "$RUN")
STEPS=$(awk '$1 == "steps:" {print $2}' "$RUN/train_config.yaml")
FROZEN=(--codec runs/frozen/codec --vision runs/frozen/vision)
for method in joint fast; do
  out=runs/v3/final_$method
  trained "$out" "$STEPS" || $PY -m rwam_drake.train --config "$RUN/train_config.yaml" --method "$method" \
      --out "$out" --precision "$PREC" --no-progress
done
$PY -m rwam_drake.evaluate --seeds test --rollouts 40 --methods rolling,joint,fast,expert --workers 2 --video 3 \
    --checkpoint rolling="$RUN" --checkpoint joint=runs/v3/final_joint --checkpoint fast=runs/v3/final_fast \
    "${FROZEN[@]}" --out runs/v3/final_test
echo "table: runs/v3/final_test/results.md (test seeds 40-79; goes to the README's headline with its machine)"
