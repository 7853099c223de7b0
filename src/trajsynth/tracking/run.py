"""One MLflow run per stage execution, written through MlflowClient (no global state)."""

from __future__ import annotations

import os
import time
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from mlflow.entities import Metric, Param, RunTag
from mlflow.tracking import MlflowClient

METRIC_BATCH = 900  # MLflow accepts at most 1000 metrics per log_batch call


def logged_steps(client, run_id: str) -> dict[str, int]:
    """The last step logged of each metric of ``run_id``, read once when a killed run is resumed:
    the resumed process repeats the steps between its last checkpoint and the kill (their values
    to the bit), and must not log them a second time."""
    keys = client.get_run(run_id).data.metrics
    return {k: max(m.step for m in client.get_metric_history(run_id, k)) for k in keys}


# The tags a resumed run takes from the process that resumes it (the rest stay as the run began).
RESUMED_TAGS = ("pid", "host", "mlflow.parentRunId", "sweep", "slurm_job_id", "slurm_node")


class StageRun:
    """An open MLflow run: metrics with steps, params, tags, artifacts.

    ``logged``: the last step of each metric an earlier process logged into this run (a resumed
    run, :func:`logged_steps`); a point at or before it is not logged again, so a resumed run's
    history holds each step once."""

    def __init__(self, client, run_id: str, experiment_id: str, logged: Mapping[str, int] | None = None):
        self.client = client
        self.run_id = run_id
        self.experiment_id = experiment_id
        self.logged = dict(logged or {})

    @classmethod
    def start(
        cls, client, experiment_id: str, *, name: str, tags: Mapping[str, str], resume_run_id: str | None = None
    ) -> StageRun:
        """Start a new run, or reopen ``resume_run_id`` (a killed run carries on in place)."""
        if resume_run_id is not None:
            try:
                run = client.get_run(resume_run_id)
                logged = logged_steps(client, resume_run_id)
                client.update_run(resume_run_id, status="RUNNING")
                # where it runs now: its new process, and the sweep (and cluster job) that resumed it
                now = [RunTag(k, str(tags[k])) for k in RESUMED_TAGS if k in tags]
                client.log_batch(resume_run_id, tags=now)
                return cls(client, run.info.run_id, run.info.experiment_id, logged)
            except Exception:  # the store was reset: start afresh
                pass
        run = client.create_run(experiment_id, run_name=name, tags=dict(tags))
        return cls(client, run.info.run_id, experiment_id)

    @staticmethod
    def mark_dead_runs_killed(client, experiment_id: str, host: str, keep: str | None = None) -> list[str]:
        """Stage runs left RUNNING on this ``host`` by a process that is gone (killed with
        SIGKILL, or its machine stopped): marked KILLED, as MLflow marks a run it saw killed.
        ``keep``: a run about to be resumed. Returns the ids marked."""
        marked = []
        runs = client.search_runs([experiment_id], filter_string="attributes.status = 'RUNNING'", max_results=500)
        for r in runs:
            pid, run_host = r.data.tags.get("pid"), r.data.tags.get("host")
            if r.info.run_id == keep or run_host != host or not (pid or "").isdigit() or _alive(int(pid)):
                continue
            client.set_terminated(r.info.run_id, status="KILLED")
            marked.append(r.info.run_id)
        return marked

    def log_params(self, params: Mapping[str, Any]) -> None:

        existing = self.client.get_run(self.run_id).data.params
        items = [Param(k, _param_value(v)) for k, v in params.items() if k not in existing]
        for i in range(0, len(items), 100):
            self.client.log_batch(self.run_id, params=items[i : i + 100])

    def set_tags(self, tags: Mapping[str, Any]) -> None:

        self.client.log_batch(self.run_id, tags=[RunTag(k, str(v)) for k, v in tags.items()])

    def log_metrics(self, metrics: Mapping[str, float], step: int | None = None) -> None:

        now, step = int(time.time() * 1000), int(step or 0)
        items = [Metric(k, float(v), now, step) for k, v in metrics.items() if step > self.logged.get(k, -1)]
        for i in range(0, len(items), METRIC_BATCH):
            self.client.log_batch(self.run_id, metrics=items[i : i + METRIC_BATCH])

    def log_artifact(self, path: str | Path, artifact_path: str | None = None) -> None:
        path = Path(path)
        if path.is_dir():
            self.client.log_artifacts(self.run_id, str(path), artifact_path)
        elif path.exists():
            self.client.log_artifact(self.run_id, str(path), artifact_path)

    def log_text(self, text: str, artifact_file: str) -> None:
        self.client.log_text(self.run_id, text, artifact_file)

    def finish(self, status: str = "FINISHED") -> None:
        self.client.set_terminated(self.run_id, status=status)


def _alive(pid: int) -> bool:

    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # another user's process: alive
        return True
    return True


def _param_value(v: Any) -> str:
    s = str(v)
    return s if len(s) <= 6000 else s[:5997] + "..."


class MetricLogger:
    """A picklable ``log(metrics, step)`` for one run: worker processes open their own client."""

    def __init__(self, uri: str, run_id: str, logged: Mapping[str, int] | None = None):
        self.uri = uri
        self.run_id = run_id
        self.logged = dict(logged or {})  # as StageRun's: steps a killed process logged already
        self._run: StageRun | None = None

    def __getstate__(self):
        return {"uri": self.uri, "run_id": self.run_id, "logged": self.logged, "_run": None}

    def __call__(self, metrics: Mapping[str, float], step: int | None = None) -> None:
        if self._run is None:
            self._run = StageRun(MlflowClient(self.uri), self.run_id, "", self.logged)
        self._run.log_metrics(metrics, step)
