#!/usr/bin/env bash
# Rebuild the paper-shaped G1 table (docs/results/table_jt): Joint-WAM and Fast-WAM trained on the shipped
# policy's data and recipe (only --method differs), then rolling, joint, fast and the scripted expert,
# 20 rollouts per task on evaluation seeds 0-19. Rolling is the shipped weights/policy unless ROLLING=DIR.
# About 3 h on 2 CPU cores after the demonstrations (scripts/reproduce_policy.sh makes them): the two
# trainings side by side with one thread each (about 1.5 h), the 240 rollouts about 1.5 h. Resumable.
#   bash scripts/reproduce_table.sh
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
PY=.venv/bin/python
ROLLING=${ROLLING:-weights/policy}
DATA="datasets/plate_v4 datasets/doll_bead_v1"
for d in $DATA; do
  [ -f "$d/meta/info.json" ] || { echo "missing $d: run scripts/reproduce_policy.sh first (its collect steps)" >&2; exit 2; }
done
$PY -m rwam_drake.train --data $DATA --method joint --out runs/joint_jt_v1 --no-progress &
$PY -m rwam_drake.train --data $DATA --method fast --out runs/fast_jt_v1 --no-progress &
wait
$PY -m rwam_drake.evaluate --methods rolling,joint,fast,expert --rollouts 20 --workers 2 --video 3 \
  --checkpoint rolling="$ROLLING" --checkpoint joint=runs/joint_jt_v1 --checkpoint fast=runs/fast_jt_v1 --out runs/table_jt
echo "table: runs/table_jt/results.md"
