"""The `integration` marker's rule (pyproject.toml; README's test command runs every test): a test
that runs a stage script, `dvc`, a server, a notebook's kernel or a browser is an integration test.
tests/conftest.py marks the tests of the tiny project's fixtures, and fails any other test that
starts one of those processes unmarked, with :func:`integration_command` naming what it started."""

from __future__ import annotations

import os
import shlex
from pathlib import Path

# Programs whose start makes a test an integration test (git, ruff and the like do not).
PROGRAMS = {"dvc", "mlflow", "jupyter", "chromium", "chromium-browser", "chromedriver", "google-chrome"}
# `python -m <module>` of these is the same program.
MODULES = {"dvc", "mlflow", "jupyter", "ipykernel", "ipykernel_launcher", "nbconvert", "pytest"}
SHELL_OPERATORS = {"|", "||", "&", "&&", ";", "(", ")"}


def integration_command(args, shell: bool = False) -> str | None:
    """What makes ``args`` (subprocess.Popen's first argument) an integration test's process: a
    stage or other script (``python src/train_encoder.py``), dvc, an MLflow server, a notebook
    kernel or Chromium; None for the rest (``git``, ``ruff``, ``python -c``)."""
    if isinstance(args, (str, bytes, os.PathLike)):
        text = os.fsdecode(args)
        tokens = shlex.split(text) if shell else [text]
    else:
        tokens = [os.fsdecode(a) for a in args]
    if shell:  # each command of the line: `dvc exp show ... | cut -c1-200`
        commands, current = [], []
        for token in tokens:
            if token in SHELL_OPERATORS:
                commands.append(current)
                current = []
            else:
                current.append(token)
        commands.append(current)
        return next((found for c in commands if c and (found := _one(c))), None)
    return _one(tokens) if tokens else None


def _one(tokens: list[str]) -> str | None:
    program = Path(tokens[0]).name
    if program in {"sh", "bash"}:
        if "-c" in tokens[1:-1]:
            return integration_command(tokens[tokens.index("-c") + 1], shell=True)
        return f"a shell script ({' '.join(tokens)})" if len(tokens) > 1 else None
    if program in PROGRAMS:
        return program
    if program.startswith("python"):
        rest = tokens[1:]
        while rest and rest[0].startswith("-") and rest[0] not in ("-m", "-c"):
            rest = rest[2:] if rest[0] in ("-X", "-W") else rest[1:]  # interpreter options: -u, -X dev, -I
        if not rest or rest[0] == "-c":
            return None
        if rest[0] == "-m":
            module = rest[1].split(".")[0] if len(rest) > 1 else ""
            return f"python -m {rest[1]}" if module in MODULES or module == "trajsynth" else None
        return f"the script {rest[0]}"  # src/<stage>.py, scripts/*.py, a notebook's helper
    return None
