#!/usr/bin/env bash
# The training ablations of the paper's Sec. IV-D, as fine-tunes of one Rolling-WAM run: a control with the
# default objective and one run per variant, each STEPS more steps on the same data and recipe
# (lr 3e-4, a fresh optimizer and schedule, EMA 0.999), all started at once with one torch thread each.
# On 2 CPU cores five 1500-step runs take about 75 min together. Each resumes if rerun.
# Then: python -m rwam_drake.experiments.ablate --variant control=PREFIX_control --variant a2a=PREFIX_a2a ... --out DIR
# and:  python -m rwam_drake.experiments.ablate_window --checkpoint PREFIX_windows --windows 1-8 --budget 16 --out DIR
# Usage: bash scripts/train_ablations.sh [BASE_RUN] [PREFIX] [STEPS] [VARIANTS]
#        (default runs/rolling_jt_v1, runs/abl, 1500, control,windows,a2a,const05,rand05; also const02, rand02:
#        the paper's p = 0.2; BASE_RUN's own data and recipe are the shipped ones)
set -euo pipefail
cd "$(dirname "$0")/.."
BASE=${1:-runs/rolling_jt_v1}
PREFIX=${2:-runs/abl}
STEPS=${3:-1500}
VARIANTS=${4:-control,windows,a2a,const05,rand05}
# the shipped recipe (TrainConfig's defaults) but the fine-tune's learning rate and steps
common=(--data datasets/plate_v4 datasets/doll_bead_v1 --init-from "$BASE" --lr 3e-4 --steps "$STEPS"
        --threads 1 --no-progress)
declare -A variant=(
  [control]=""
  [windows]="--windows 1-8"
  [a2a]="--a2a"
  [const05]="--noise-mix constant --noise-mix-p 0.5"
  [rand05]="--noise-mix random --noise-mix-p 0.5"
  [const02]="--noise-mix constant --noise-mix-p 0.2"
  [rand02]="--noise-mix random --noise-mix-p 0.2"
)
IFS=, read -ra chosen <<< "$VARIANTS"
for v in "${chosen[@]}"; do
  [[ -v "variant[$v]" ]] || { echo "unknown variant '$v'; choose from: ${!variant[*]}" >&2; exit 2; }
done
for v in "${chosen[@]}"; do
  # shellcheck disable=SC2086  # the variant's flags are words
  .venv/bin/python -m rwam_drake.train "${common[@]}" ${variant[$v]} --out "${PREFIX}_$v" >> "${PREFIX}_$v.log" 2>&1 &
done
wait
echo "trained ${PREFIX}_{${VARIANTS}}"
