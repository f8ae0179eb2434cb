#!/usr/bin/env bash
# Issue 36, item 7: the final table, once the rolling model is chosen on the development seeds. Joint-WAM
# and Fast-WAM are trained with the chosen run's recipe on its data (only --method differs; its precision
# too), then rolling, joint, fast and the scripted expert run ONCE on the test seeds 40-79, 40 per task,
# with the rebuilt codec and frame encoder. Never rerun it to choose: the test seeds choose nothing.
# About 5 h on 2 CPU cores (two trainings of about 55 min each at bf16 + compile on an AVX-512 BF16 CPU,
# 480 rollouts); every step resumes if rerun. Each ALSO run (a rolling model fixed on the development seeds
# before this is run, such as the no-video ablation) is evaluated once on the same test seeds beside it and
# compared paired with RUN: reported, never chosen between afterwards.
#   bash scripts/issue36_final.sh RUN [ALSO ...]   (RUN: the chosen rolling run, e.g. runs/v3/rolling)
#   bash scripts/issue36_final.sh $(.venv/bin/python scripts/issue36_choose.py)   (the rule of docs/results.md)
set -euo pipefail
cd "$(dirname "$0")/.."
PY=.venv/bin/python
source scripts/run_steps.sh  # trained RUN STEPS, precision_of RUN, trained_alike RUN OTHER
RUN=${1:?usage: bash scripts/issue36_final.sh RUN [ALSO ...]  (the rolling run chosen on the development seeds)}
shift
for also in "$@"; do require_eval_dev "$also"; done  # a row added beside RUN was scored on dev seeds first
[ -f "$RUN/config.json" ] && [ -f "$RUN/train_config.yaml" ] || { echo "$RUN: not a finished training run" >&2; exit 2; }
# the baselines take RUN's recipe where it is theirs too; a rolling-only knob (or a fine-tune's lineage) is refused
STEPS=$($PY - "$RUN/train_config.yaml" <<'PYEOF'
import sys, yaml
cfg = yaml.safe_load(open(sys.argv[1]))
rolling_only = {"init_from": None, "windows": None, "a2a": False, "noise_mix": "none", "action_lag_p": 0.0,
                "future_video": True}
bad = {k: cfg[k] for k, off in rolling_only.items() if cfg.get(k, off) != off}
if bad:
    sys.exit(f"{sys.argv[1]}: {bad}: rolling-only (or a fine-tune's lineage); the baselines cannot be trained alike")
print(cfg["steps"])
PYEOF
)
PREC=$(precision_of "$RUN")
NAME=$(basename "$RUN")
FROZEN=(--codec runs/frozen/codec --vision runs/frozen/vision)
for method in joint fast; do
  out=runs/v3/final_${NAME}_$method  # named after RUN: a baseline of another run is never reused
  trained "$out" "$STEPS" || $PY -m rwam_drake.train --config "$RUN/train_config.yaml" --method "$method" \
      --out "$out" --precision "$PREC" --no-progress
  trained_alike "$RUN" "$out"
done
$PY -m rwam_drake.evaluate --seeds test --rollouts 40 --methods rolling,joint,fast,expert --workers 2 --video 3 \
    --checkpoint rolling="$RUN" --checkpoint joint="runs/v3/final_${NAME}_joint" \
    --checkpoint fast="runs/v3/final_${NAME}_fast" "${FROZEN[@]}" --out "runs/v3/final_${NAME}_test"
compare_args=(--run "rolling=runs/v3/final_${NAME}_test")
for also in "$@"; do
  out="runs/v3/final_${NAME}_test_$(basename "$also")"
  $PY -m rwam_drake.evaluate --seeds test --rollouts 40 --methods rolling --workers 2 --video 3 \
      --checkpoint "$also" "${FROZEN[@]}" --out "$out"
  compare_args+=(--run "$(basename "$also")=$out")
done
[ $# -eq 0 ] || $PY -m rwam_drake.experiments.compare "${compare_args[@]}" --methods rolling \
    --out "runs/v3/final_${NAME}_test_compare"
echo "table: runs/v3/final_${NAME}_test/results.md (test seeds 40-79; goes to the README's headline with its machine)"
