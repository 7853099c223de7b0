#!/usr/bin/env bash
# The pipeline on the real Robobarista export (data=dme_npy) into data/real, models/real and
# reports/real: a DVC pipeline of its own (pipelines/real/dvc.yaml, with its own dvc.lock),
# including the cross-validated evaluation (crossval, headline) and its report.
set -euo pipefail
cd "$(dirname "$0")/.."
dvc repro pipelines/real/dvc.yaml "$@"
