"""Hydra multirun -> one MLflow parent run with a child run per job, and a summary table.

``SweepCallback`` is registered in conf/hydra/default.yaml. Before the jobs start it opens
the parent run and writes its id into the sweep folder; each job (see trajsynth.stage) reads
it and tags its own run ``mlflow.parentRunId``. After the last job it collects the children
with ``mlflow.search_runs`` into ``summary.csv`` (one row per job: the swept values, the final
metrics, the run id), logs it to the parent and closes the parent; for a stage's own sweep
(``hparams_search``), it records the parent as the run behind the stage's outputs
(trajsynth.tracking.provenance).
"""

from __future__ import annotations

import logging
from pathlib import Path
from typing import Any

import pandas as pd
from hydra.experimental.callback import Callback
from omegaconf import DictConfig, OmegaConf

from .provenance import record_run
from .store import open_store, resolve_uri

log = logging.getLogger(__name__)


def _store(config: DictConfig):
    uri = resolve_uri(config.tracking.uri, config.paths.root)
    client, exp_id = open_store(uri, config.tracking.experiment, Path(config.paths.root) / "mlartifacts")
    return uri, client, exp_id


def summarise(runs: pd.DataFrame) -> pd.DataFrame:
    """One row per child run: params that differ between runs, every final metric, the run id.
    Per-epoch series logged under ``epoch/`` are left out (their last value is not a result)."""
    if runs.empty:
        return runs
    params = sorted(c for c in runs.columns if c.startswith("params."))
    varying = [c for c in params if runs[c].nunique(dropna=False) > 1]
    if "params.ablation" in varying:  # the ablation's name first: it says what the row changed
        varying.insert(0, varying.pop(varying.index("params.ablation")))
    metrics = sorted(c for c in runs.columns if c.startswith("metrics.") and not c.startswith("metrics.epoch/"))
    table = runs[varying + metrics + ["run_id", "status"]].sort_values(varying or ["run_id"])
    table.columns = [c.split(".", 1)[1] if c.startswith(("params.", "metrics.")) else c for c in table.columns]
    return table.reset_index(drop=True)


def child_runs(config: DictConfig, parent_id: str) -> pd.DataFrame:
    import mlflow

    uri, client, exp_id = _store(config)
    mlflow.set_tracking_uri(uri)
    return mlflow.search_runs(experiment_ids=[exp_id], filter_string=f"tags.mlflow.parentRunId = '{parent_id}'")


def publish(table: pd.DataFrame, csv_path: Path, metrics_path: Path) -> None:
    """The sweep's table as a CSV and as DVC metrics keyed by the first swept value."""
    from ..io import atomic_path, write_json

    with atomic_path(csv_path) as tmp:
        table.to_csv(tmp, index=False)
    key = "ablation" if "ablation" in table else (table.columns[0] if table.columns[0] != "run_id" else None)
    numeric = table.select_dtypes("number")
    metrics = {
        str(row[key] if key else i): {k: float(v) for k, v in numeric.loc[i].items() if pd.notna(v)}
        for i, row in table.iterrows()
    }
    write_json(metrics_path, metrics)


class SweepCallback(Callback):
    def on_multirun_start(self, config: DictConfig, **kwargs: Any) -> None:
        sweep_dir = Path(config.hydra.sweep.dir)
        sweep_dir.mkdir(parents=True, exist_ok=True)
        from ..stage import git_commit, mlflow_system_tags

        _, client, exp_id = _store(config)
        root = config.paths.root
        tags = {
            "stage": str(config.stage),
            "sweep": sweep_dir.name,
            "sweep_parent": "true",
            **mlflow_system_tags(root, git_commit(root)),
        }
        run = client.create_run(exp_id, run_name=f"{config.stage}-sweep", tags=tags)
        (sweep_dir / "parent_run_id").write_text(run.info.run_id + "\n")
        log.info(f"[sweep] parent MLflow run {run.info.run_id}; jobs in {sweep_dir}")

    def on_multirun_end(self, config: DictConfig, **kwargs: Any) -> None:
        sweep_dir = Path(config.hydra.sweep.dir)
        marker = sweep_dir / "parent_run_id"
        if not marker.exists():
            return
        parent = marker.read_text().strip()
        _, client, _ = _store(config)
        status = "FAILED"
        try:
            table = summarise(child_runs(config, parent))
            summary = sweep_dir / "summary.csv"
            table.to_csv(summary, index=False)
            client.log_artifact(parent, str(summary))
            client.set_tag(parent, "n_jobs", str(len(table)))
            if config.get("sweep_summary"):
                publish(table, Path(config.sweep_summary), Path(config.paths.metrics) / f"{config.stage}.json")
            failed = int((table["status"] != "FINISHED").sum()) if len(table) else 0
            # A sweep none of whose jobs recorded a run did not finish either.
            status = "FINISHED" if len(table) and failed == 0 else "FAILED"
            if status == "FINISHED" and OmegaConf.select(config, "hydra.runtime.choices.hparams_search"):
                # the stage's own sweep (ablations, crossval): its parent run stands for the stage's
                # outputs; an ad-hoc sweep (-m dropout=0,0.2) wrote nothing of the stage's
                from ..stage import git_commit

                record_run(
                    config.paths.reports,
                    stage=str(config.stage),
                    run_id=parent,
                    experiment=config.tracking.experiment,
                    git_commit=git_commit(config.paths.root),
                    data_source=str(config.data.source),
                )
            log.info(f"[sweep] {len(table)} jobs ({failed} not finished); summary: {summary}")
        finally:  # never leave the parent RUNNING
            client.set_terminated(parent, status=status)
