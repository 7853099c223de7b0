"""A stage's entry in the DVC pipelines (dvc.yaml, pipelines/real/dvc.yaml): its command, what it
reads and writes, and the params DVC records for it. `--help` shows it; a stage's MLflow run logs
exactly those params, so the UI and `dvc params diff` speak of the same values."""

from __future__ import annotations

import shlex
from dataclasses import asdict
from pathlib import Path
from typing import Any

import yaml

from ..paths import PIPELINES, ROOT
from .schema import flatten


def stage_entry(stage: str, overrides: list[str] = (), root: Path = ROOT) -> tuple[str, dict] | None:
    """(pipeline file, entry) of ``stage``: of the pipelines that have it, the one whose command's
    overrides (``experiment=real_data``) this run was given, else the first; None for a script that
    is in no pipeline."""
    found = []
    for pipeline in PIPELINES:
        path = root / pipeline
        entry = (yaml.safe_load(path.read_text()) or {}).get("stages", {}).get(stage) if path.exists() else None
        if entry is not None:
            words = set(shlex.split(entry["cmd"])[2:])
            found.append((words <= set(overrides), len(words), pipeline, entry))
    if not found:
        return None
    matched = [f for f in found if f[0]]
    _, _, pipeline, entry = max(matched, key=lambda f: f[1]) if matched else found[0]
    return pipeline, entry


def tracked_keys(entry: dict) -> list[str]:
    """The params.yaml keys an entry's ``params:`` lists (``defaults`` is the data-source choice)."""
    keys = []
    for item in entry.get("params") or []:
        keys += list(next(iter(item.values()))) if isinstance(item, dict) else [item]
    return [k for k in keys if k != "defaults"]


def run_params(c: Any, overrides: list[str] = (), root: Path = ROOT) -> dict[str, Any]:
    """The params a stage's MLflow run logs: the values of the keys DVC tracks for the stage, the data
    source and the ablation, and whatever the command line changed (a sweep's knobs). A script that
    is no pipeline stage logs every value but paths and tracking."""
    values = flatten(asdict(c))
    found = stage_entry(c.stage, overrides, root)
    if found is None:
        return {k: v for k, v in values.items() if not k.startswith(("paths.", "tracking."))}
    keys = [*tracked_keys(found[1]), "data.source", "ablation"]
    keys += [o.split("=", 1)[0].lstrip("+~") for o in overrides if "=" in o]
    return {k: v for k, v in values.items() if any(k == p or k.startswith(p + ".") for p in keys)}
