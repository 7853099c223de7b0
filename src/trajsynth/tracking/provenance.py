"""Which MLflow run produced a stage's outputs: ``<reports>/runs/<stage>.json``, written by the run
itself beside the outputs it wrote (a DVC output of the stage), and read back by the report.

The newest run of a stage in the tracking store is not necessarily the one behind the outputs: an
ad-hoc run or a sweep that wrote elsewhere is newer. The record travels with the outputs instead.
"""

from __future__ import annotations

import json
from collections.abc import Iterable
from pathlib import Path

import pandas as pd

from ..errors import MissingStageOutputError

RECORD_FIELDS = ("stage", "run_id", "experiment", "git_commit", "data_source")


def record_path(reports: str | Path, stage: str) -> Path:
    return Path(reports) / "runs" / f"{stage}.json"


def record_run(
    reports: str | Path, *, stage: str, run_id: str, experiment: str, git_commit: str, data_source: str
) -> Path:
    from ..io import write_json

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


def recorded_runs(folders: Iterable[str | Path], stages: tuple[str, ...]) -> pd.DataFrame:
    """One row per stage of ``stages`` that has a record under a reports folder of ``folders``
    (a pipeline's), in that order."""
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
