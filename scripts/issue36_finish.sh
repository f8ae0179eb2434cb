#!/usr/bin/env bash
# Issue 36 to its end, unattended: the last video candidate (200 more plate layouts, scored on the 40
# development seeds beside B), then the choice by the rule fixed beforehand (scripts/issue36_choose.py), then
# the final table on the test seeds with the chosen no-video run beside it (scripts/issue36_final.sh). About
# 7 h on 2 CPU cores from an empty runs/v3/rolling_more; every step resumes if rerun.
#   bash scripts/issue36_finish.sh
set -euo pipefail
cd "$(dirname "$0")/.."
PY=.venv/bin/python
bash scripts/issue36_more_layouts.sh
CHOSEN=$($PY scripts/issue36_choose.py)
echo "chosen on development seeds 0-39: $CHOSEN"
# shellcheck disable=SC2086  # two run paths, word-split on purpose
bash scripts/issue36_final.sh $CHOSEN
