"""A resubmitted sweep takes over a job that finished before only where nothing it depends on moved:
the commit (clean), the tracking store, the run's status and every file the job wrote."""

from __future__ import annotations

from pathlib import Path
from types import SimpleNamespace

import pytest

from trajsynth import io
from trajsynth.tracking.finished_jobs import finished_job, record_finished, record_path, take_over

COMMIT = "a" * 40
URI = "sqlite:///project/mlflow.db"


class Store:
    """The one call finished_job makes of an MLflow client."""

    def __init__(self, runs: dict[str, str]):
        self.runs = runs  # run id -> status

    def get_run(self, run_id: str):
        if run_id not in self.runs:
            raise KeyError(run_id)  # as MlflowClient raises for a run the store lacks
        return SimpleNamespace(info=SimpleNamespace(status=self.runs[run_id]))


@pytest.fixture
def finished(tmp_path) -> tuple[Path, Path]:
    """A job folder holding what a job wrote (a model, a metrics file) and the job's record."""
    job = tmp_path / "sweep1" / "0"
    since = len(io.WRITTEN)
    io.write_json(job / "reports" / "metrics" / "decoder.json", {"val/loss": 1.5})
    with io.atomic_path(job / "models" / "decoder" / "full.pt") as tmp:
        tmp.write_bytes(b"weights")
    io.write_json(tmp_path / "elsewhere.json", {})  # not under the job's folder: not the job's
    path = record_path(tmp_path / "logs", "train_decoder-0123456789ab")
    record_finished(
        path, stage="train_decoder", run_id="r1", tracking_uri=URI, git_commit=COMMIT, sweep="s1", base=job, since=since
    )
    return path, job


def test_a_finished_job_records_each_file_it_wrote_under_its_folder(finished):
    path, job = finished
    record = io.read_json(path, seal=True)
    assert record["base"] == str(job.absolute())
    assert sorted(record["files"]) == ["models/decoder/full.pt", "reports/metrics/decoder.json"]
    assert record["files"]["models/decoder/full.pt"] == io.sha256_file(job / "models/decoder/full.pt")


def test_a_job_with_nothing_moved_is_taken_over_and_its_files_copied_to_the_new_folder(finished, tmp_path):
    path, job = finished
    found, why = finished_job(path, client=Store({"r1": "FINISHED"}), tracking_uri=URI, git_commit=COMMIT)
    assert found is not None and why == "" and found.run_id == "r1" and found.sweep == "s1"
    new = tmp_path / "sweep2" / "0"
    take_over(path, found, new, "s2")
    for rel in ("models/decoder/full.pt", "reports/metrics/decoder.json"):
        assert (new / rel).read_bytes() == (job / rel).read_bytes()
    assert not (new / "elsewhere.json").exists()
    record = io.read_json(path, seal=True)  # the newest copy is the one a later sweep finds
    assert record["base"] == str(new.absolute()) and record["sweep"] == "s2"
    assert finished_job(path, client=Store({"r1": "FINISHED"}), tracking_uri=URI, git_commit=COMMIT)[0] is not None


@pytest.mark.parametrize(
    "change, reason",
    [
        ("commit", "it ran at commit aaaaaaaaaaaa, the project is at bbbbbbbbbbbb"),
        ("dirty", "uncommitted code may compute otherwise"),
        ("unknown", "uncommitted code may compute otherwise"),
        ("store", "its run is in another tracking store"),
        ("gone_run", "its run r1 is not in"),
        ("killed_run", "its run r1 is KILLED"),
        ("changed_file", "full.pt is gone or changed"),
        ("removed_file", "decoder.json is gone or changed"),
        ("damaged_record", "is unreadable"),
    ],
)
def test_a_job_whose_commit_store_run_or_files_moved_runs_again(finished, change, reason):
    path, job = finished
    commit, uri, runs = COMMIT, URI, {"r1": "FINISHED"}
    if change == "commit":
        commit = "b" * 40
    elif change == "dirty":
        commit = COMMIT + "-dirty"
    elif change == "unknown":
        commit = "unknown"
    elif change == "store":
        uri = "http://127.0.0.1:5000"
    elif change == "gone_run":
        runs = {}
    elif change == "killed_run":
        runs = {"r1": "KILLED"}
    elif change == "changed_file":
        (job / "models/decoder/full.pt").write_bytes(b"weightz")
    elif change == "removed_file":
        (job / "reports/metrics/decoder.json").unlink()
    elif change == "damaged_record":
        path.write_text(path.read_text().replace('"r1"', '"r2"'))
    found, why = finished_job(path, client=Store(runs), tracking_uri=uri, git_commit=commit)
    assert found is None and reason in why, why


def test_a_job_that_never_finished_has_no_record_and_runs(tmp_path):
    found, why = finished_job(
        record_path(tmp_path, "train_decoder-x"), client=Store({}), tracking_uri=URI, git_commit=COMMIT
    )
    assert found is None and "no job with this config" in why
