#!/usr/bin/env bash
# Rebuild the shipped Rolling-WAM from nothing: demonstrations, recovery demonstrations, training,
# the 20-rollout evaluation, then copy the weights into weights/policy. About 2.5 h on 2 CPU cores
# (collection 55 + 14 min, training about 1 h, evaluation 20 min). Every step resumes if rerun.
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
    --lr 1e-3 --smooth-actions 5 --action-width 128 --ema 0.999 --steps 9000 --threads 2
$PY -m rwam_drake.evaluate --tasks all --methods rolling --rollouts 20 --workers 2 --checkpoint "$RUN" \
    --out "$RUN/eval" --video 3
mkdir -p weights/policy
cp "$RUN/model.safetensors" "$RUN/config.json" weights/policy/
echo "shipped $RUN -> weights/policy ($(du -sh weights/policy | cut -f1)); results: $RUN/eval/results.md"
