#!/usr/bin/env bash
# Rebuild the best Rolling-WAM trained so far (rolling_v4, docs/results.md) from nothing: demonstrations,
# recovery demonstrations, training, the 20-rollout evaluation. About 2.5 h on 2 CPU cores (collection
# 55 + 14 min, training about 1 h, evaluation 20 min). Every step resumes if rerun. It does not ship the
# result: weights/policy takes a policy only once it meets the success target (issue 11).
# --recorded-labels: rolling_v4 trained on the recovery set's recorded labels (before on-plan actions existed).
# Usage: bash scripts/reproduce_policy.sh [RUN_DIR]   (default runs/rolling)
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
RUN=${1:-runs/rolling}
PY=.venv/bin/python
$PY -m rwam_drake.collect --tasks all --episodes 50 --workers 2 --out datasets/g1_demos
$PY -m rwam_drake.collect --tasks all --episodes 15 --seed-start 1050 --perturb 0,0.015,0.005 --workers 2 \
    --out datasets/g1_demos_dart
$PY -m rwam_drake.train --data datasets/g1_demos datasets/g1_demos_dart --method rolling --out "$RUN" \
    --lr 1e-3 --smooth-actions 5 --action-width 128 --ema 0.999 --steps 9000 --recorded-labels --threads 2
$PY -m rwam_drake.evaluate --tasks all --methods rolling --rollouts 20 --workers 2 --checkpoint "$RUN" \
    --out "$RUN/eval" --video 3
echo "trained $RUN; results: $RUN/eval/results.md"
