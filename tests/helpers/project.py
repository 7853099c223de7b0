"""Helpers shared by the tests (kept out of conftest.py, which holds only fixtures): the real
config composed and shrunk, a temporary copy of the project, running commands in it."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
from hydra import compose, initialize_config_dir
from hydra.core.global_hydra import GlobalHydra

from trajsynth.config import register
from trajsynth.config.profile import apply_profile
from trajsynth.paths import CONF_DIR, DME_EXPORT_DIR, ROOT

register()
VENV_BIN = Path(sys.executable).parent
needs_real_data = pytest.mark.skipif(not DME_EXPORT_DIR.exists(), reason="../shared/data/robobarista-dme absent")


def compose_config(stage: str, overrides: list[str] = (), conf_dir: Path = CONF_DIR):
    GlobalHydra.instance().clear()
    with initialize_config_dir(config_dir=str(conf_dir), version_base="1.3"):
        return compose(config_name=stage, overrides=list(overrides))


def tiny_overrides(root: Path) -> list[str]:
    return ["profile=tiny", f"paths.root={root}", f"tracking.uri=sqlite:///{root}/mlflow.db"]


PROJECT_FILES = ("src", "conf", "params.yaml", "dvc.yaml", ".dvc", ".dvcignore", "pyproject.toml", "notebooks")


def make_project_copy(dest: Path, profile: str = "tiny") -> Path:
    """A copy of the project (its tracked inputs, no data, no store) using ``profile``."""
    dest.mkdir(parents=True, exist_ok=True)
    for name in PROJECT_FILES:
        src = ROOT / name
        if src.is_dir():
            shutil.copytree(
                src, dest / name, symlinks=True, ignore=shutil.ignore_patterns("__pycache__", "tmp", "cache")
            )
        elif src.exists():
            shutil.copy2(src, dest / name)
    apply_profile(dest / "params.yaml", profile, dest / "conf" / "profile")  # as users do: DVC records it
    git = ["git", "-c", "user.name=trajsynth-tests", "-c", "user.email=tests@trajsynth.invalid"]
    subprocess.run(["git", "init", "-q"], cwd=dest, check=True)
    subprocess.run([*git, "add", "-A"], cwd=dest, check=True)
    subprocess.run([*git, "commit", "-qm", "project copy for a test"], cwd=dest, check=True)
    return dest


def project_env(root: Path) -> dict:
    env = dict(os.environ)
    env["PATH"] = f"{VENV_BIN}{os.pathsep}{env.get('PATH', '')}"  # `python` in dvc.yaml is the venv's
    env.pop("MLFLOW_TRACKING_URI", None)
    env["PYTHONHASHSEED"] = "0"
    return env


def run_in(root: Path, *cmd: str, timeout: float = 600, check: bool = True) -> subprocess.CompletedProcess:
    proc = subprocess.run(list(cmd), cwd=root, env=project_env(root), capture_output=True, text=True, timeout=timeout)
    if check and proc.returncode != 0:
        raise AssertionError(
            f"{' '.join(cmd)} failed ({proc.returncode}):\n{proc.stdout[-3000:]}\n{proc.stderr[-3000:]}"
        )
    return proc


def seed_store(root: Path, template: Path) -> None:
    root.mkdir(parents=True, exist_ok=True)
    if not (root / "mlflow.db").exists():
        shutil.copy2(template, root / "mlflow.db")


def clone(prepared: Path, dest: Path) -> Path:
    shutil.copytree(prepared, dest, symlinks=True)
    return dest
