#!/usr/bin/env bash
# Set up (idempotent) and run one plate-stacking episode under the scripted expert.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
.venv/bin/python -m rwam_drake.simulate --task plate_stack "$@"
