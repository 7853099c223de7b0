# Hooks run at each `git commit` after `pre-commit install` (once per clone; scripts/setup.sh
# installs the tools). They are local: they run the pinned tools of the project's venv, so
# nothing is downloaded and the hooks check exactly what `tests/test_lint.py` checks.
repos:
  - repo: local
    hooks:
      - id: ruff-check
        name: ruff check (lint, imports sorted)
        entry: ruff check --fix --exit-non-zero-on-fix
        language: system
        types_or: [python, jupyter]
      - id: ruff-format
        name: ruff format
        entry: ruff format
        language: system
        types_or: [python, jupyter]
      - id: nbstripout
        name: nbstripout (notebooks are committed without outputs)
        entry: nbstripout
        language: system
        types: [jupyter]
