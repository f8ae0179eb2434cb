#!/usr/bin/env bash
# Check a dataset with LeRobot itself: load it with LeRobotDataset (LeRobot 0.4.4 in a venv of its own,
# since it pins torch < 2.11) and compare every frame, state, action and task with rwam_drake's reader.
#   bash scripts/check_with_lerobot.sh DIR
set -euo pipefail
cd "$(dirname "$0")/.."
root=$1
venv=${LEROBOT_VENV:-.cache/lerobot-venv}
if [ ! -x "$venv/bin/python" ]; then
  echo "[check] creating $venv with lerobot==0.4.4 (a few GB: it pulls its own torch)"
  python3 -m venv "$venv"
  "$venv/bin/pip" install -q lerobot==0.4.4
fi
dump=$(mktemp --suffix .npz)
HF_HUB_OFFLINE=1 "$venv/bin/python" scripts/lerobot_dump.py --root "$root" --out "$dump"
.venv/bin/python scripts/compare_lerobot_dump.py "$root" "$dump"
