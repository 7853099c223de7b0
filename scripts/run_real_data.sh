#!/usr/bin/env bash
# The pipeline on the real Robobarista export (data=dme_npy), into data/real, models/real and
# reports/real, beside the synthetic run. The report stage adds a section for it.
set -euo pipefail
cd "$(dirname "$0")/.."
for stage in download preprocess train_encoder export_contexts tsne train_decoder; do
  python "src/$stage.py" experiment=real_data "$@"
done
