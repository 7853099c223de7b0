"""Sweep jobs that finished, found again when their sweep is submitted again.

A sweep resubmitted after some of its jobs were killed or failed (``scancel``, a lost node, a time
limit) runs only what it lacks: a killed job resumes from its checkpoint (trajsynth.stage), and a
job that finished is not run again. As it finishes, a job writes a record under
``<paths.logs>/finished_jobs/<stage>-<config hash>.json`` (the key its checkpoints use: every
config value but paths and tracking, plus the inputs' bytes). A later job with that key takes it
over, without training, only where all of this holds:

- the project is at the same commit, and it is clean (a dirty tree may hold other code);
- the run is in this job's tracking store, FINISHED;
- every file the job wrote is still there with the sha256 the record lists.

Then the files are copied into the new job's folder, the run becomes a child of the new sweep's
parent (as a resumed run does), and the job returns the run's objective. Otherwise it runs. A job
whose outputs are the pipeline's (run by DVC, ``outputs=pipeline``) is taken over only where those
are still in place; DVC removes a stage's outputs before it runs the stage, so under DVC it reruns.
"""

from __future__ import annotations

import shutil
from dataclasses import dataclass
from pathlib import Path

from ..io import atomic_path, read_json, recorded_digests, sealed, sha256_file, write_json

FOLDER = "finished_jobs"
FIELDS = ("stage", "run_id", "tracking_uri", "git_commit", "sweep", "base", "files")


def record_path(logs: str | Path, key: str) -> Path:
    """Where the record of the finished job with checkpoint key ``key`` (``<stage>-<hash>``) lives."""
    return Path(logs) / FOLDER / f"{key}.json"


def record_finished(
    path: Path, *, stage: str, run_id: str, tracking_uri: str, git_commit: str, sweep: str, base: Path, since: int
) -> None:
    """Write the record of a finished job: its run, and the sha256 of every file it put in place
    under ``base`` (its job folder, or the project for a job that wrote the pipeline's outputs)
    since :data:`trajsynth.io.WRITTEN` held ``since`` entries."""
    record = {
        "stage": stage,
        "run_id": run_id,
        "tracking_uri": tracking_uri,
        "git_commit": git_commit,
        "sweep": sweep,
        "base": str(Path(base).absolute()),
        "files": recorded_digests(base, since),
    }
    write_json(path, sealed(record))


@dataclass(frozen=True)
class FinishedJob:
    run_id: str
    sweep: str  # the sweep it ran in
    base: Path  # the folder its files are under
    files: dict[str, str]  # relative path -> sha256


def finished_job(path: Path, *, client, tracking_uri: str, git_commit: str) -> tuple[FinishedJob | None, str]:
    """The finished job ``path`` records, where a job of a new sweep may take it over (see the module
    docstring), and why not where it may not: (job, "") or (None, reason)."""
    if not path.exists():
        return None, "no job with this config and these inputs finished before"
    try:
        record = read_json(path, keys=FIELDS, seal=True)
    except Exception as e:  # noqa: BLE001 - a damaged record only costs the rerun it would have saved
        return None, f"its record {path} is unreadable ({e})"
    if git_commit.startswith("unknown") or git_commit.endswith("-dirty"):
        return None, f"the project is at {git_commit}: uncommitted code may compute otherwise"
    if record["git_commit"] != git_commit:
        return None, f"it ran at commit {record['git_commit'][:12]}, the project is at {git_commit[:12]}"
    if record["tracking_uri"] != tracking_uri:
        return None, f"its run is in another tracking store ({record['tracking_uri']})"
    try:
        status = client.get_run(record["run_id"]).info.status
    except Exception:  # noqa: BLE001 - the store was reset: the run is gone
        return None, f"its run {record['run_id']} is not in {tracking_uri}"
    if status != "FINISHED":
        return None, f"its run {record['run_id']} is {status}"
    base = Path(record["base"])
    for rel, digest in record["files"].items():
        f = base / rel
        if not f.is_file() or sha256_file(f) != digest:
            return None, f"its output {f} is gone or changed"
    return FinishedJob(record["run_id"], record["sweep"], base, dict(record["files"])), ""


def take_over(path: Path, job: FinishedJob, base: Path, sweep: str) -> None:
    """Copy the files of ``job`` to the same places under ``base`` (the new job's folder; nothing
    to copy where they are there already: the pipeline's outputs), and point its record there: the
    newest copy is the one a later sweep finds."""
    copy_outputs(job, base)
    record = read_json(path, keys=FIELDS, seal=True)
    write_json(path, sealed({**record, "base": str(Path(base).absolute()), "sweep": sweep}))


def copy_outputs(job: FinishedJob, base: Path) -> None:
    """Copy the files of ``job`` to the same places under ``base`` (a new job's folder); nothing to
    copy where they are there already (the pipeline's outputs)."""
    if Path(base).absolute() == job.base:
        return
    for rel in job.files:
        with atomic_path(Path(base) / rel) as tmp:
            shutil.copy2(job.base / rel, tmp)
