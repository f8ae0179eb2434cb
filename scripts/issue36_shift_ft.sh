#!/usr/bin/env bash
# Issue 36's layout-shift lever, measured in one session from an empty machine (about 2 h on 2 CPU cores):
# the shipped policy fine-tuned on plate_stack demonstrations of 30 training layouts (seeds 1000-1029),
# once as recorded (the control, labelled with the decoder's commands as the shipped policy was), once as
# recorded but labelled with the plan's own joint targets (collect --plan-labels: the clean-label control)
# and once with the body's plan drawn for objects shifted by up to 15 mm (the recovery set; labels stay the
# true plan's). The fine-tunes are alike but for the data (1500 steps, lr 5e-4, the shipped codec and frame
# encoder, so the shipped weights are their starting point), and all four policies run plate_stack on
# development seeds 0-19, compared paired on the same seeds, then by the teacher-forced layout gain on 12
# held-out layouts (GAIN=0 skips that step).
# Resumable: rerun it after an interruption; finished steps are skipped.
#   bash scripts/issue36_shift_ft.sh
set -euo pipefail
cd "$(dirname "$0")/.."
PY=.venv/bin/python
OUT=${OUT:-runs/v3ft}
N=${EPISODES:-30}
STEPS=${STEPS:-1500}
ROLLOUTS=${ROLLOUTS:-20}
GAIN=${GAIN:-1}

source scripts/run_steps.sh  # trained RUN STEPS
evaluated() {  # DIR: has DIR all $ROLLOUTS rollouts and their results.json? (a shorter run resumes)
  [ -f "$1/results.json" ] && [ "$(ls "$1/rollouts" | wc -l)" -ge "$ROLLOUTS" ]
}

$PY -m rwam_drake.collect --tasks plate_stack --episodes "$N" --workers 2 --out datasets/plate_ctrl$N
$PY -m rwam_drake.collect --tasks plate_stack --episodes "$N" --layout-shift 0.015 --workers 2 \
    --out datasets/plate_shift$N
$PY -m rwam_drake.collect --tasks plate_stack --episodes "$N" --plan-labels --workers 2 --out datasets/plate_clean$N

tune=(--init-from weights/policy --lr 5e-4 --steps "$STEPS" --threads 2 --compile)
trained $OUT/ft_control "$STEPS" || $PY -m rwam_drake.train --data datasets/plate_ctrl$N "${tune[@]}" --out $OUT/ft_control
trained $OUT/ft_shift "$STEPS" || $PY -m rwam_drake.train --data datasets/plate_shift$N "${tune[@]}" --out $OUT/ft_shift
trained $OUT/ft_clean "$STEPS" || $PY -m rwam_drake.train --data datasets/plate_clean$N "${tune[@]}" --out $OUT/ft_clean

evaluated $OUT/shipped_eval || $PY -m rwam_drake.evaluate --tasks plate_stack --rollouts "$ROLLOUTS" --workers 2 \
    --out $OUT/shipped_eval
for run in $OUT/ft_clean $OUT/ft_control $OUT/ft_shift; do
  evaluated "$run/eval_dev_plate" || $PY -m rwam_drake.evaluate --checkpoint "$run" --tasks plate_stack \
      --rollouts "$ROLLOUTS" --workers 2 --out "$run/eval_dev_plate"
done
$PY -m rwam_drake.experiments.compare --run shipped=$OUT/shipped_eval --run control=$OUT/ft_control/eval_dev_plate \
    --run clean=$OUT/ft_clean/eval_dev_plate --run shift=$OUT/ft_shift/eval_dev_plate --methods rolling \
    --out $OUT/compare_shift
[ "$GAIN" = 1 ] || exit 0
# the mechanism, teacher-forced on 12 layouts none of the four saw (seeds 3000-3011): does the frame or the
# state steer the palms at the first grasp (offline_eval --layout-gain --swap-states)?
$PY -m rwam_drake.collect --tasks plate_stack --episodes 12 --seed-start 3000 --workers 2 --out datasets/plate_val12
for run in weights/policy $OUT/ft_control $OUT/ft_clean $OUT/ft_shift; do
  name=$(basename "$run"); [ "$name" = policy ] && name=shipped
  for swap in "" --swap-states; do
    json="$OUT/layout_gain_${name}${swap:+_swap}.json"
    [ -f "$json" ] || $PY -m rwam_drake.experiments.offline_eval --checkpoint "$run" --data datasets/plate_val12 --every 1 \
        --layout-gain 7.8 $swap --json "$json"
  done
done
echo "done: $OUT/compare_shift/compare.md, $OUT/layout_gain_*.json"
