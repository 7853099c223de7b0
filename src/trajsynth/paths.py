"""All project paths derive from here: the repository root found from this file."""

from __future__ import annotations

from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
CONF_DIR = ROOT / "conf"
SHARED_DIR = ROOT.parent / "shared"
DME_EXPORT_DIR = SHARED_DIR / "data" / "robobarista-dme"
PIPELINES = ("dvc.yaml", "pipelines/real/dvc.yaml")  # the DVC pipelines, relative to the root
