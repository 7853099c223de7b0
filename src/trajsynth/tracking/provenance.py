"""Provenance: what a run was made from, and which run made a stage's outputs.

- What it was made from: the git commit (``-dirty`` when sources or configs changed), the hash
  of the input files' bytes, a hash of every config value, and the tags MLflow's UI shows
  (user, source, version).
- Which run made the outputs: ``<reports>/runs/<stage>.json``, written by the run itself beside
  the outputs it wrote (a DVC output of the stage), and read back by the report. It lists the
  sha256 of every file the run wrote under the reports folder, and is sealed itself: a later
  stage's read of a metrics file or a table checks it (:func:`trajsynth.io.check_recorded`). The newest run
  of a stage in the tracking store is not necessarily the one behind the outputs: an ad-hoc run
  or a sweep that wrote elsewhere is newer. The record travels with the outputs instead.
"""

from __future__ import annotations

import getpass
import hashlib
import json
import os
import subprocess
import sys
from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import TYPE_CHECKING

from ..config import Config, flatten
from ..io import RECORD_OUTPUTS, RUNS_FOLDER, read_json, recorded_digests, sealed, write_json

if TYPE_CHECKING:
    import pandas

RECORD_FIELDS = ("stage", "run_id", "experiment", "git_commit", "data_source")


def record_path(reports: str | Path, stage: str) -> Path:
    return Path(reports) / RUNS_FOLDER / f"{stage}.json"


def record_run(
    reports: str | Path,
    *,
    stage: str,
    run_id: str,
    experiment: str,
    git_commit: str,
    data_source: str,
    written_since: int = 0,
) -> Path:
    """Write the run record of ``stage``: the run, and the sha256 of every file it put in place
    under ``reports`` (since :data:`trajsynth.io.WRITTEN` held ``written_since`` entries)."""
    path = record_path(reports, stage)
    record = {
        "stage": stage,
        "run_id": run_id,
        "experiment": experiment,
        "git_commit": git_commit,
        "data_source": data_source,
        RECORD_OUTPUTS: recorded_digests(reports, written_since),
    }
    write_json(path, sealed(record))
    return path


def forget_run(reports: str | Path, stage: str) -> None:
    """Remove the run record of ``stage`` as a new run of it starts: until that run finishes, no
    run vouches for the outputs it is rewriting."""
    record_path(reports, stage).unlink(missing_ok=True)


def recorded_runs(folders: Iterable[str | Path], stages: tuple[str, ...]) -> pandas.DataFrame:
    """One row per stage of ``stages`` that has a record under a reports folder of ``folders``
    (a pipeline's), in that order."""
    import pandas as pd  # lazy: every stage imports this module at start-up, before its config is checked

    rows = []
    for path in (record_path(reports, stage) for reports in folders for stage in stages):
        if not path.exists():
            continue
        record = read_json(path, path.stem, keys=RECORD_FIELDS, seal=True)
        rows.append({k: record[k] for k in RECORD_FIELDS})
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
    """Identifies what a stage computes: every value but tracking, paths and ``rerun_finished``
    (whether a finished sweep job runs again), plus the inputs."""
    values = {
        k: v for k, v in flatten(c).items() if not k.startswith(("tracking.", "paths.")) and k != "rerun_finished"
    }
    blob = json.dumps(values, sort_keys=True, default=str) + data_hash
    return hashlib.sha256(blob.encode()).hexdigest()[:12]


def cluster_tags(env=os.environ) -> dict[str, str]:
    """A run SLURM started: its job id as ``squeue`` and ``sacct`` show it (``<array job>_<task>``
    for a job of a sweep's array) and its node, so a run in the UI leads to the job's log."""
    if "SLURM_JOB_ID" not in env:
        return {}
    array, task = env.get("SLURM_ARRAY_JOB_ID"), env.get("SLURM_ARRAY_TASK_ID")
    job = f"{array}_{task}" if array and task else env["SLURM_JOB_ID"]
    return {"slurm_job_id": job, "slurm_node": env.get("SLURMD_NODENAME", "unknown")}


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
