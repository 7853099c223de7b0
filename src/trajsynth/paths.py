"""All project paths derive from here: the repository root.

The root is the trajsynth project the working directory is in (a folder with dvc.yaml and
src/trajsynth/), so a command run in one clone reads that clone's data and models even when the
active environment's editable install points at another clone; outside any project it is the
clone this package was imported from.
"""

from __future__ import annotations

from pathlib import Path

PACKAGE_ROOT = Path(__file__).resolve().parents[2]  # the clone this code was imported from


def project_root(start: Path) -> Path | None:
    """The trajsynth project holding ``start`` (itself or a parent), or None."""
    start = start.resolve()
    for folder in (start, *start.parents):
        if (folder / "dvc.yaml").is_file() and (folder / "src" / "trajsynth" / "__init__.py").is_file():
            return folder
    return None


def root_notice(root: Path, package_root: Path = PACKAGE_ROOT) -> str | None:
    """One line for a user whose code and project are different clones, else None."""
    if root.resolve() == package_root.resolve():
        return None
    return f"note: using the project at {root} (the working directory's); the trajsynth code is {package_root}'s"


ROOT = project_root(Path.cwd()) or PACKAGE_ROOT
CONF_DIR = ROOT / "conf"
SHARED_DIR = ROOT.parent / "shared"
DME_EXPORT_DIR = SHARED_DIR / "data" / "robobarista-dme"
PIPELINES = ("dvc.yaml", "pipelines/real/dvc.yaml")  # the DVC pipelines, relative to the root
