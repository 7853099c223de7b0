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
# Debian packages the tests need, installed where a command is missing (root, else sudo); the
# package lists are refreshed only when the first try fails. apt_install WHAT COMMANDS PACKAGES
apt_install() {
  local what=$1 commands=$2 packages=$3 sudo="" missing=""
  for c in $commands; do command -v "$c" >/dev/null || missing=1; done
  [ -n "$missing" ] || return 0
  [ "$(id -u)" = 0 ] || sudo="sudo"
  $sudo env DEBIAN_FRONTEND=noninteractive apt-get install -y -q $packages >/dev/null \
    || { $sudo env DEBIAN_FRONTEND=noninteractive apt-get update -q >/dev/null && $sudo env DEBIAN_FRONTEND=noninteractive apt-get install -y -q $packages >/dev/null; } \
    || echo "warning: could not install $packages; the $what tests will fail" >&2
}
# The page tests open HTML in a real headless browser: Debian's Chromium and its driver.
apt_install page "chromium chromedriver" "chromium chromium-driver"
# The cluster tests submit sweeps to a one-node SLURM on this machine (scripts/slurm_local.sh):
# Debian's slurm-wlm and munge.
apt_install cluster "slurmctld munged" "slurm-wlm munge"
.venv/bin/python -c "import torch, hydra, mlflow, dvc, numba; print('trajsynth environment ready: torch', torch.__version__)"
