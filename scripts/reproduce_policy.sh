#!/usr/bin/env bash
# Retrain the shipped policy's recipe (weights/policy, rolling_jt_v1) from nothing, then its evaluation: the
# demonstrations (plate_stack, then doll_place and bead_pour: 50 each on training seeds 1000-1049), training
# with TrainConfig's defaults (the shipped recipe), and 20 rollouts per task on evaluation seeds 0-19.
# About 3.5 h on 2 CPU cores (collection 55 min, training about 105 min with 2 threads, evaluation 25 min).
# Every step resumes if rerun. It does not overwrite weights/policy. Since physics 2 (scenario.PHYSICS_VERSION:
# plate_stack and doll_place at a 10 ms step) the demonstrations, and so the model, are not the shipped one's.
#   bash scripts/reproduce_policy.sh
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
PY=.venv/bin/python
RUN=runs/rolling_jt_v1
$PY -m rwam_drake.collect --tasks plate_stack --episodes 50 --workers 2 --out datasets/plate_v4
$PY -m rwam_drake.collect --tasks doll_place,bead_pour --episodes 50 --workers 2 --out datasets/doll_bead_v1
# the shipped run used --threads 2 (the thread count changes the arithmetic's order) and --snapshot-every 1500
$PY -m rwam_drake.train --data datasets/plate_v4 datasets/doll_bead_v1 --out "$RUN" --threads 2 --snapshot-every 1500
$PY -m rwam_drake.evaluate --checkpoint "$RUN" --rollouts 20 --workers 2 --video 3 --out "$RUN/eval"
echo "trained $RUN; results: $RUN/eval/results.md"
