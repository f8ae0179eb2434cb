#!/usr/bin/env bash
# One-shot, idempotent set-up: system libraries for headless rendering, .venv at the repo root,
# the package in editable mode with its test extras, pinned to the CPU torch build.
set -euo pipefail
cd "$(dirname "$0")/.."

need_libs=()
for pkg in libegl1 libegl-mesa0 libgl1-mesa-dri libopengl0 graphviz; do  # graphviz: dot for draw_diagrams
  dpkg -s "$pkg" >/dev/null 2>&1 || need_libs+=("$pkg")
done
if [ ${#need_libs[@]} -gt 0 ]; then
  echo "[setup] installing system libraries for headless rendering: ${need_libs[*]}"
  SUDO=""; [ "$(id -u)" -ne 0 ] && SUDO="sudo"
  $SUDO apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq "${need_libs[@]}"
fi

PY=${PYTHON:-python3}
if [ ! -x .venv/bin/python ]; then
  echo "[setup] creating .venv"
  "$PY" -m venv .venv
fi
stamp=.venv/.rwam_setup_stamp
want="$(cat pyproject.toml constraints-cpu.txt | sha256sum | cut -d' ' -f1)"
if [ -f "$stamp" ] && [ "$(cat "$stamp")" = "$want" ]; then
  echo "[setup] .venv is up to date"
else
  echo "[setup] installing rwam_drake and its dependencies into .venv"
  .venv/bin/python -m pip install -q --upgrade pip
  .venv/bin/python -m pip install -q -c constraints-cpu.txt -e ".[test]"
  echo "$want" > "$stamp"
fi
