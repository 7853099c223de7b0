"""A stage's entry in the DVC pipelines (dvc.yaml, pipelines/real/dvc.yaml): its command, what it
reads and writes, and the params DVC records for it. `--help` shows it; a stage's MLflow run logs
exactly those params, so the UI and `dvc params diff` speak of the same values."""

from __future__ import annotations

import shlex
from collections.abc import Sequence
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


# The config's path keys a stage may write under (none inside another); the keys under paths.models
# and paths.reports (bundle, figures, metrics) follow those two by interpolation.
OUTPUT_KEYS = ("raw", "processed", "dtw", "contexts", "models", "reports")


def entry_paths(items: list | None) -> list[str]:
    """The paths of a dvc.yaml ``deps``/``outs``/``metrics``/``plots`` list (an item may carry options)."""
    return [str(next(iter(i))) if isinstance(i, dict) else str(i) for i in items or []]


def _under(path: Path, base: Path) -> bool:
    return path == base or base in path.parents


def run_folder_paths(
    paths: dict[str, str], entry: dict, run_dir: Path, fixed: Sequence[str] = ()
) -> tuple[dict[str, str], list[str]]:
    """Where an ad-hoc run of a pipeline stage writes instead of the pipeline's folders: every
    ``paths`` key (of OUTPUT_KEYS) holding one of the stage's DVC outputs moves to the same place
    under ``run_dir``, so the run leaves every DVC output as it was. Returns the keys' new values
    and the stage's deps under a moved key, relative to the root (the run must read them from its
    own folder: the caller copies them there). Keys in ``fixed`` stay where they are."""
    root = Path(paths["root"])
    outs = [root / p for key in ("outs", "metrics", "plots") for p in entry_paths(entry.get(key))]
    deps = [root / p for p in entry_paths(entry.get("deps"))]
    moved: dict[str, str] = {}
    for key in OUTPUT_KEYS:
        base = Path(paths[key])
        if key not in fixed and any(_under(o, base) for o in outs):
            moved[key] = str(run_dir / base.relative_to(root))
    bases = [Path(paths[k]) for k in moved]
    copies = [str(d.relative_to(root)) for d in deps if d.exists() and any(_under(d, b) for b in bases)]
    return moved, copies
