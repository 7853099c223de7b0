#!/usr/bin/env bash
# Set up the project from scratch: a virtual environment at .venv with every dependency
# (pinned in pyproject.toml; torch==2.13.0 is a CPU wheel), the package installed editable.
set -euo pipefail
cd "$(dirname "$0")/.."
PY=${PYTHON:-$(command -v python3.11 || command -v python3)}
[ -x .venv/bin/python ] || "$PY" -m venv .venv
.venv/bin/python -m pip install --quiet --disable-pip-version-check -e '.[dev]'
.venv/bin/python -c "import torch, hydra, mlflow, dvc, numba; print('trajsynth environment ready: torch', torch.__version__)"
