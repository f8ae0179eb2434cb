#!/usr/bin/env bash
# Issue 36: each run's evaluation on all 40 development seeds (0-39), so that choices between candidates rest on
# 40 seeds per task rather than 20 (flips of 3-4 seeds in 20 happen with no change to the model). A run's
# eval_dev (seeds 0-19) is copied into eval_dev40, whose rerun with --rollouts 40 runs only seeds 20-39
# (evaluate resumes per rollout, checking each record's settings), then every run is compared paired with the
# first. About 15 min per run on 2 CPU cores; every step resumes if rerun.
#   bash scripts/issue36_dev40.sh RUN [RUN ...]     (e.g. runs/v3/rolling runs/v3/rolling_novideo)
set -euo pipefail
cd "$(dirname "$0")/.."
PY=.venv/bin/python
[ $# -gt 0 ] || { echo "usage: bash scripts/issue36_dev40.sh RUN [RUN ...]" >&2; exit 2; }
source scripts/run_steps.sh  # require_eval_dev RUN
compare_args=()
names=()
for run in "$@"; do
  require_eval_dev "$run"
  out="$run/eval_dev40"
  name=$(basename "$run")
  if [ ! -d "$out/rollouts" ]; then  # seeds 0-19's records, copied whole before any is added
    rm -rf "$out.tmp" && mkdir -p "$out.tmp" && cp -r "$run/eval_dev/rollouts" "$out.tmp/" && mv "$out.tmp" "$out"
  fi
  $PY -m rwam_drake.evaluate --checkpoint "$run" --codec runs/frozen/codec --vision runs/frozen/vision \
      --seeds dev --rollouts 40 --workers 2 --out "$out"
  compare_args+=(--run "$name=$out")
  names+=("$name")
done
[ $# -lt 2 ] || $PY -m rwam_drake.experiments.compare "${compare_args[@]}" --methods rolling \
    --out "runs/v3/compare_dev40_$(IFS=-; echo "${names[*]}")"
echo "done: ${compare_args[*]}"
