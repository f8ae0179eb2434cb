#!/usr/bin/env bash
# Record the final-state and action digests of fixed rollouts (simulate --json), to check that a change
# of structure left behaviour bitwise unchanged: run it before and after, then compare the two files.
#   bash scripts/behaviour_digests.sh OUT.json
# The shipped policy on every task (seeds 0, 1; 4 s), the two experts (seed 0; 6 s), the untrained
# baselines (seed 0; 2 s) and one latency-aware run. About 6 min on 2 cores.
set -euo pipefail
cd "$(dirname "$0")/.."
out=$1
tmp=$(mktemp -d)
PY=${PY:-.venv/bin/python}
SIM="$PY -m rwam_drake.simulate"
run() {  # name, simulate args...
  local name=$1; shift
  $SIM "$@" --no-progress --json "$tmp/$name.json" > /dev/null 2>&1 || { echo "failed: $name $*" >&2; exit 1; }
  echo "[digests] $name" >&2
}
for task in plate_stack doll_place bead_pour; do
  for seed in 0 1; do run "${task}_${seed}_shipped" --task "$task" --seed "$seed" --policy rolling --duration 4; done
  run "${task}_0_expert" --task "$task" --seed 0 --policy expert --duration 6
  run "${task}_0_expert_latent" --task "$task" --seed 0 --policy expert_latent --duration 6
  for m in joint fast; do run "${task}_0_${m}_untrained" --task "$task" --seed 0 --policy "$m" --untrained --duration 2; done
done
run plate_stack_2_shipped_latency --task plate_stack --seed 2 --policy rolling --latency 215 --async-align --duration 4
$PY - "$tmp" "$out" <<'PY'
import json, sys
from pathlib import Path
tmp, out = Path(sys.argv[1]), sys.argv[2]
rows = {}
for f in sorted(tmp.glob("*.json")):
    d = json.loads(f.read_text())
    rows[f.stem] = {k: d.get(k) for k in ("success", "reason", "sim_s", "final_state_sha256", "actions_sha256")}
Path(out).write_text(json.dumps(rows, indent=1, sort_keys=True) + "\n")
print(f"[digests] {len(rows)} runs -> {out}")
PY
rm -rf "$tmp"
