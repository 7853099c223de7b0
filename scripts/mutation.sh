#!/usr/bin/env bash
# Mutation testing of the code that makes published numbers (docs/testing.md "Mutation testing").
# Scope and test selection live in pyproject.toml [tool.mutmut]. From a clean clone:
#   bash scripts/mutation.sh            # set up, run every mutant, print the summary
# The last complete run (3,623 mutants) took 52 min on the project's 2-core machine; the scope now
# holds about 5,500 (docs/testing.md). Results stay in mutants/
# (ignored by git): `mutmut results` lists survivors, `mutmut show <name>` shows one.
set -euo pipefail
cd "$(dirname "$0")/.."
[ -x .venv/bin/python ] || bash scripts/setup.sh
.venv/bin/python -m pip install --quiet --disable-pip-version-check -e '.[dev,mutation]'
source .venv/bin/activate
rm -rf mutants
# One thread per worker: two workers on two cores, no oversubscription.
export OMP_NUM_THREADS=1 NUMBA_NUM_THREADS=1
start=$(date +%s)
mutmut run --max-children "${MUTMUT_CHILDREN:-2}" > mutants.log 2>&1 || true
python scripts/mutation_summary.py
echo "wall time: $(( $(date +%s) - start )) s"
