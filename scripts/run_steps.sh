# Sourced by the multi-step experiment scripts: tests that let a rerun skip what is finished.
trained() {  # RUN STEPS: has RUN finished STEPS steps?
  $PY - "$1" "$2" <<'PYEOF'
import json, sys
from pathlib import Path
cfg = Path(sys.argv[1]) / "config.json"
done = cfg.is_file() and json.loads(cfg.read_text())["extra"].get("trained_steps") == int(sys.argv[2])
sys.exit(0 if done else 1)
PYEOF
}
fastest_precision() {  # bf16 where this CPU has bf16 units (train --precision bf16 refuses it elsewhere), else fp32
  $PY -c "import torch; from rwam_drake.wam.optim import bf16_supported; print('bf16' if bf16_supported(torch.device('cpu')) else 'fp32')"
}
precision_of() {  # RUN: the precision RUN trains at (its train_config.yaml's; fp32 before the field existed),
  # or this CPU's fastest for a run not yet started. Runs compared with RUN take RUN's, whatever the CPU.
  if [ -f "$1/train_config.yaml" ]; then
    awk '$1 == "precision:" {print $2; found = 1} END {if (!found) print "fp32"}' "$1/train_config.yaml"
  else
    fastest_precision
  fi
}
require_eval_dev() {  # RUN: refuse to go on before RUN and its development-seed evaluation exist
  [ -f "$1/eval_dev/results.json" ] || { echo "run scripts/issue36_shift.sh first ($1 and its eval_dev)" >&2; exit 1; }
}
trained_alike() {  # RUN OTHER: refuse OTHER (a baseline trained with RUN's recipe) before it reaches the test
  # seeds unless it read RUN's data and frame encoder and its loss stayed finite and fell: a collapsed or
  # mis-fed baseline would otherwise show only as a bad row of a table that cannot be rerun
  $PY - "$1" "$2" <<'PYEOF'
import json, math, sys
from pathlib import Path
run, other = Path(sys.argv[1]), Path(sys.argv[2])
a, b = (json.loads((p / "train_inputs.json").read_text()) for p in (run, other))
for key in ("data_sha256", "vision_sha256"):
    if a.get(key) != b.get(key):
        sys.exit(f"{other}/train_inputs.json: {key} differs from {run}'s: not trained alike")
loss = [json.loads(line)["loss"] for line in (other / "train_log.jsonl").read_text().splitlines() if line.strip()]
if len(loss) < 20 or not all(math.isfinite(v) for v in loss):
    sys.exit(f"{other}/train_log.jsonl: {len(loss)} entries, non-finite: {sum(not math.isfinite(v) for v in loss)}")
n = max(1, len(loss) // 10)
first, last = sum(loss[:n]) / n, sum(loss[-n:]) / n
if not last < 0.5 * first:
    sys.exit(f"{other}/train_log.jsonl: the loss went from {first:.4f} (first tenth) to {last:.4f} (last): not trained")
PYEOF
}
