"""The habits of a maintained project, checked: ruff's lint and format are clean, and the
pre-commit hooks do what they say (fix Python, strip notebook outputs)."""

from __future__ import annotations

import json
import os
import subprocess

from tests.helpers.project import VENV_BIN
from trajsynth.paths import ROOT


def ruff(*args: str, cwd=ROOT) -> subprocess.CompletedProcess:
    return subprocess.run([str(VENV_BIN / "ruff"), *args], cwd=cwd, capture_output=True, text=True, timeout=120)


def test_ruff_check_is_clean():
    result = ruff("check", "--no-cache", ".")
    assert result.returncode == 0, result.stdout[-3000:]


def test_ruff_format_is_clean():
    result = ruff("format", "--check", "--no-cache", ".")
    assert result.returncode == 0, result.stdout[-3000:]


def test_pre_commit_hooks_fix_python_and_strip_notebook_outputs(tmp_path):
    repo = tmp_path / "repo"
    repo.mkdir()
    for name in (".pre-commit-config.yaml", "pyproject.toml"):
        (repo / name).write_text((ROOT / name).read_text())
    (repo / "messy.py").write_text("import sys,os\nx = {  'a':1 }\nprint(x)\n")
    notebook = {
        "cells": [
            {
                "cell_type": "code",
                "execution_count": 3,
                "metadata": {},
                "source": ["print(1)\n"],
                "outputs": [{"output_type": "stream", "name": "stdout", "text": ["1\n"]}],
            }
        ],
        "metadata": {},
        "nbformat": 4,
        "nbformat_minor": 5,
    }
    (repo / "1.0-example.ipynb").write_text(json.dumps(notebook))
    env = {
        **os.environ,
        "PATH": f"{VENV_BIN}{os.pathsep}{os.environ['PATH']}",
        "PRE_COMMIT_HOME": str(tmp_path / "cache"),
    }
    git = ["git", "-c", "user.name=t", "-c", "user.email=t@t.invalid"]
    subprocess.run(["git", "init", "-q"], cwd=repo, check=True)
    subprocess.run([*git, "add", "-A"], cwd=repo, check=True)
    first = subprocess.run(
        [str(VENV_BIN / "pre-commit"), "run", "--all-files"],
        cwd=repo,
        env=env,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert first.returncode != 0  # the hooks changed files: the commit stops so they can be looked at
    assert (repo / "messy.py").read_text() == 'x = {"a": 1}\nprint(x)\n'  # unused imports gone, formatted
    cell = json.loads((repo / "1.0-example.ipynb").read_text())["cells"][0]
    assert cell["outputs"] == [] and cell["execution_count"] is None
    subprocess.run([*git, "add", "-A"], cwd=repo, check=True)
    second = subprocess.run(
        [str(VENV_BIN / "pre-commit"), "run", "--all-files"],
        cwd=repo,
        env=env,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert second.returncode == 0, second.stdout  # fixed files pass
