#!/usr/bin/env bash
# Rebuild issue 36's frozen parts and demonstrations, on training seeds only, from nothing: the motion
# codec (runs/frozen/codec), 100 plate_stack and 50 + 50 doll_place / bead_pour demonstrations through it
# (datasets/plate_v5, datasets/doll_bead_v2), and the frame autoencoder on those demonstrations
# (runs/frozen/vision). About 2.3 h on 2 CPU cores; every step resumes or is skipped if rerun.
# The demonstrations record the plan's joint targets (--plan-labels): the labels joint targets then learn
# from, free of the codec's reconstruction error, as the layout-shift set's are (so that issue 36's control
# and shift arms differ in the body's motion only; the first build, without them, is the records' below).
# Records of the first build: docs/results/issue36_frozen_parts/.
#   bash scripts/rebuild_frozen.sh
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
PY=.venv/bin/python
[ -f runs/frozen/codec/config.json ] || $PY -m rwam_drake.tools.train_codec --out runs/frozen/codec
$PY -m rwam_drake.collect --tasks plate_stack --episodes 100 --workers 2 --codec runs/frozen/codec --plan-labels \
    --out datasets/plate_v5
$PY -m rwam_drake.collect --tasks doll_place,bead_pour --episodes 50 --workers 2 --codec runs/frozen/codec --plan-labels \
    --out datasets/doll_bead_v2
[ -f runs/frozen/vision/config.json ] || $PY -m rwam_drake.tools.train_vision \
    --data datasets/plate_v5 datasets/doll_bead_v2 --out runs/frozen/vision
echo "rebuilt runs/frozen/{codec,vision}, datasets/plate_v5, datasets/doll_bead_v2"
