#!/usr/bin/env bash
# Set up (idempotent) and run one plate-stacking episode of the shipped policy (weights/policy); extra
# arguments go to simulate, e.g. --policy expert for the scripted expert, --video out.mp4, --seed 3.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
.venv/bin/python -m rwam_drake.simulate --task plate_stack "$@"
