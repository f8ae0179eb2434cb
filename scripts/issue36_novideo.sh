#!/usr/bin/env bash
# Issue 36's decisive ablation: the shipped recipe with the video branch off (no video tokens, no video
# loss; `train --no-video`), trained on the rebuilt data like scripts/issue36_shift.sh's baseline B and
# evaluated alike on development seeds 0-19, then compared with B on the same seeds. About 90 min on 2
# CPU cores after scripts/rebuild_frozen.sh; every step resumes if rerun. An optional training seed (default 0)
# trains a twin in runs/v3/rolling_novideo_s<SEED>, to tell the gap to B from training-seed chance.
#   bash scripts/issue36_novideo.sh [SEED]
set -euo pipefail
cd "$(dirname "$0")/.."
PY=.venv/bin/python
bash scripts/rebuild_frozen.sh
source scripts/run_steps.sh  # precision_of RUN
PREC=$(precision_of runs/v3/rolling)  # B's rounding: the ablation must differ from it in the video only
SEED=${1:-0}
SUFFIX=""; [ "$SEED" = 0 ] || SUFFIX=_s$SEED  # seed 0 keeps the first run's names
RUN=runs/v3/rolling_novideo$SUFFIX
$PY -m rwam_drake.train --data datasets/plate_v5 datasets/doll_bead_v2 --vision runs/frozen/vision --no-video \
    --seed "$SEED" --out "$RUN" --threads 2 --snapshot-every 1500 --compile --precision "$PREC"
$PY -m rwam_drake.evaluate --checkpoint "$RUN" --codec runs/frozen/codec --vision runs/frozen/vision \
    --rollouts 20 --workers 2 --out "$RUN/eval_dev"
[ -d runs/v3/rolling/eval_dev ] && $PY -m rwam_drake.experiments.compare --run rolling=runs/v3/rolling/eval_dev \
    --run no_video="$RUN/eval_dev" --methods rolling --out "runs/v3/compare_novideo$SUFFIX"
echo "done: $RUN/eval_dev"
