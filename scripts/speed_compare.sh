#!/usr/bin/env bash
# The speed record of issue 34, side by side: the same commands from two checkouts, alternated, in one run.
#   bash scripts/speed_compare.sh OLD_CHECKOUT NEW_CHECKOUT OUT_DIR
# Each checkout runs with its own code (PYTHONPATH) and this checkout's .venv. For each: the shipped
# policy's whole seed-0 episode of every task (simulate --threads 2: one process, 2 threads, camera on),
# then the speed benchmark (closed loop of each commander on doll_place, a training step, the cycles).
# About 25 min on 2 cores.
set -euo pipefail
cd "$(dirname "$0")/.."
old=$(realpath "$1"); new=$(realpath "$2"); out=$(realpath -m "$3")
PY=${PY:-$PWD/.venv/bin/python}  # not realpath: the venv is a symlink to the base interpreter
mkdir -p "$out"
for task in plate_stack doll_place bead_pour; do
  for side in old new; do
    tree=$old; [ "$side" = new ] && tree=$new
    (cd "$tree" && PYTHONPATH="$tree" "$PY" -m rwam_drake.simulate --task "$task" --seed 0 --policy rolling \
        --threads 2 --no-progress --json "$out/episode_${task}_${side}.json" > /dev/null 2>&1)
    echo "[speed_compare] $task $side" >&2
  done
done
for side in old new; do
  tree=$old; [ "$side" = new ] && tree=$new
  (cd "$tree" && PYTHONPATH="$tree" "$PY" -m rwam_drake.experiments.speed --threads 2 --out "$out/speed_$side" > "$out/speed_$side.log" 2>&1)
  echo "[speed_compare] speed $side" >&2
done
