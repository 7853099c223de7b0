"""Provenance: what a run was made from, and which run made a stage's outputs.

- What it was made from: the git commit (``-dirty`` when sources or configs changed), the hash
  of the input files' bytes, a hash of every config value, and the tags MLflow's UI shows
  (user, source, version).
- Which run made the outputs: ``<reports>/runs/<stage>.json``, written by the run itself beside
  the outputs it wrote (a DVC output of the stage), and read back by the report. The newest run
  of a stage in the tracking store is not necessarily the one behind the outputs: an ad-hoc run
  or a sweep that wrote elsewhere is newer. The record travels with the outputs instead.
"""

from __future__ import annotations

import getpass
import hashlib
import json
import subprocess
import sys
from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import TYPE_CHECKING

from ..config import Config, flatten
from ..errors import MissingStageOutputError
from ..io import write_json

if TYPE_CHECKING:
    import pandas

RECORD_FIELDS = ("stage", "run_id", "experiment", "git_commit", "data_source")


def record_path(reports: str | Path, stage: str) -> Path:
    return Path(reports) / "runs" / f"{stage}.json"


def record_run(
    reports: str | Path, *, stage: str, run_id: str, experiment: str, git_commit: str, data_source: str
) -> Path:
    path = record_path(reports, stage)
    write_json(
        path,
        {
            "stage": stage,
            "run_id": run_id,
            "experiment": experiment,
            "git_commit": git_commit,
            "data_source": data_source,
        },
    )
    return path


def recorded_runs(folders: Iterable[str | Path], stages: tuple[str, ...]) -> pandas.DataFrame:
    """One row per stage of ``stages`` that has a record under a reports folder of ``folders``
    (a pipeline's), in that order."""
    import pandas as pd  # lazy: every stage imports this module at start-up, before its config is checked

    rows = []
    for path in (record_path(reports, stage) for reports in folders for stage in stages):
        if not path.exists():
            continue
        try:
            record = json.loads(path.read_text())
            rows.append({k: record[k] for k in RECORD_FIELDS})
        except (ValueError, KeyError, TypeError) as e:
            raise MissingStageOutputError(f"{path}: not a run record ({e!r}); rerun the {path.stem} stage") from None
    return pd.DataFrame(rows, columns=list(RECORD_FIELDS))


def hash_inputs(paths: Sequence[str | Path]) -> str:
    """sha256 over the relative names and bytes of every file under ``paths``."""
    h = hashlib.sha256()
    for base in map(Path, paths):
        files = sorted(p for p in base.rglob("*") if p.is_file()) if base.is_dir() else [base]
        for f in files:
            if not f.exists():
                continue
            h.update(str(f.relative_to(base.parent)).encode())
            with open(f, "rb") as fh:
                for chunk in iter(lambda: fh.read(1 << 20), b""):
                    h.update(chunk)
    return h.hexdigest()


DIRTY_IGNORED = ("dvc.lock", "**/dvc.lock", "reports/**")  # written by the pipeline itself


def git_commit(root: str | Path) -> str:
    try:
        head = subprocess.run(["git", "rev-parse", "HEAD"], cwd=root, capture_output=True, text=True, timeout=10)
        sha = head.stdout.strip() if head.returncode == 0 else ""
        # the pipeline's own outputs (dvc.lock files, reports/) change as it runs: only changed
        # sources and configs make a commit dirty
        dirty = subprocess.run(
            [
                "git",
                "status",
                "--porcelain",
                "--untracked-files=no",
                "--",
                ".",
                *(f":(exclude,glob){p}" for p in DIRTY_IGNORED),
            ],
            cwd=root,
            capture_output=True,
            text=True,
            timeout=10,
        ).stdout.strip()
    except (OSError, subprocess.SubprocessError):
        return "unknown"
    return (sha or "unknown") + ("-dirty" if dirty else "")


def config_hash(c: Config, data_hash: str) -> str:
    """Identifies what a stage computes: every value but tracking and paths, plus the inputs."""
    values = {k: v for k, v in flatten(c).items() if not k.startswith(("tracking.", "paths."))}
    blob = json.dumps(values, sort_keys=True, default=str) + data_hash
    return hashlib.sha256(blob.encode()).hexdigest()[:12]


def mlflow_system_tags(root: str | Path, commit: str) -> dict[str, str]:
    """The tags MLflow's fluent API sets and its UI shows (user, source, version): a run made with
    ``MlflowClient.create_run`` gets none of them by itself."""
    script = Path(sys.argv[0]).resolve() if sys.argv and sys.argv[0] else None
    try:
        source = str(script.relative_to(Path(root).resolve())) if script else "unknown"
    except ValueError:
        source = str(script)
    tags = {"mlflow.user": getpass.getuser(), "mlflow.source.name": source, "mlflow.source.type": "LOCAL"}
    if commit and not commit.startswith("unknown"):
        tags["mlflow.source.git.commit"] = commit.removesuffix("-dirty")
    return tags
