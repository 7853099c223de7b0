#!/usr/bin/env bash
# Set up the project from scratch: a virtual environment at .venv with every dependency
# (pinned in pyproject.toml; torch==2.13.0 is a CPU wheel), the package installed editable.
set -euo pipefail
cd "$(dirname "$0")/.."
PY=${PYTHON:-$(command -v python3.11 || command -v python3)}
[ -x .venv/bin/python ] || "$PY" -m venv .venv
# pip compiles every installed file to bytecode one at a time (1 min 47 s of its 3 min 57 s here):
# skip that, then compile on every core at once (about 1 min; a file that does not compile, such as a
# package's Python-2 test fixture, is skipped, as pip skips it)
.venv/bin/python -m pip install --quiet --disable-pip-version-check --no-compile -e '.[dev]'
.venv/bin/python -m compileall -q -j 0 .venv/lib >/dev/null 2>&1 || true
# ruff and nbstripout at every commit (.pre-commit-config.yaml: local hooks, nothing downloaded)
if [ -d .git ]; then .venv/bin/pre-commit install >/dev/null; fi
# The page tests open HTML in a real headless browser: Debian's Chromium and its driver.
if ! command -v chromium >/dev/null || ! command -v chromedriver >/dev/null; then
  if [ "$(id -u)" = 0 ]; then SUDO=""; else SUDO="sudo"; fi
  $SUDO env DEBIAN_FRONTEND=noninteractive apt-get install -y -q chromium chromium-driver >/dev/null \
    || { $SUDO env DEBIAN_FRONTEND=noninteractive apt-get update -q >/dev/null && $SUDO env DEBIAN_FRONTEND=noninteractive apt-get install -y -q chromium chromium-driver >/dev/null; } \
    || echo "warning: could not install chromium and chromium-driver; the page tests will fail" >&2
fi
# The cluster tests submit sweeps to a one-node SLURM on this machine (scripts/slurm_local.sh):
# Debian's slurm-wlm and munge.
if ! command -v slurmctld >/dev/null || ! command -v munged >/dev/null; then
  if [ "$(id -u)" = 0 ]; then SUDO=""; else SUDO="sudo"; fi
  $SUDO env DEBIAN_FRONTEND=noninteractive apt-get install -y -q slurm-wlm munge >/dev/null \
    || { $SUDO env DEBIAN_FRONTEND=noninteractive apt-get update -q >/dev/null && $SUDO env DEBIAN_FRONTEND=noninteractive apt-get install -y -q slurm-wlm munge >/dev/null; } \
    || echo "warning: could not install slurm-wlm and munge; the cluster tests will fail" >&2
fi
.venv/bin/python -c "import torch, hydra, mlflow, dvc, numba; print('trajsynth environment ready: torch', torch.__version__)"
