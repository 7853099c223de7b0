"""Hydra multirun -> one MLflow parent run with a child run per job, and a summary table.

``SweepCallback`` is registered in conf/hydra/default.yaml. Before the jobs start it opens
the parent run and writes its id into the sweep folder; each job (see trajsynth.stage) reads
it and tags its own run ``mlflow.parentRunId``. After the last job it collects the children
with ``mlflow.search_runs`` into ``summary.csv`` (one row per job: the swept values, the final
metrics, the run id), logs it to the parent and closes the parent; for a stage's own sweep
(``hparams_search``), it records the parent as the run behind the stage's outputs
(trajsynth.tracking.provenance).

No sweep takes over another's folder: the folder is named to the microsecond
(conf/hydra/default.yaml) and ``parent_run_id`` is created exclusively, so a second sweep in the
same folder is refused. No sweep leaves its runs RUNNING: SIGTERM is routed to Terminated for
the whole sweep (trajsynth.runtime), the parent is tagged with its host and pid (a SIGKILL'd
sweep's parent is marked KILLED at the next start, as a stage's run), and a sweep that ends
without reaching on_multirun_end (SIGTERM, Ctrl-C, a job's exit) ends its parent and the
children still RUNNING at exit (KILLED, FAILED after an error).
"""

from __future__ import annotations

import atexit
import logging
import os
import socket
import sys
from pathlib import Path
from typing import Any

import pandas as pd
from hydra.experimental.callback import Callback
from omegaconf import DictConfig, OmegaConf

from ..io import WRITTEN, atomic_path, write_json
from ..runtime import on_sigterm, restore_sigterm, sigterm_held, terminated
from .provenance import forget_run, git_commit, mlflow_system_tags, record_run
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


def best_child(runs: pd.DataFrame) -> dict | None:
    """The finished child with the lowest value of the objective its stage declared (the runs' tag
    ``objective``, a validation metric): its run id, the objective, its value and its params. None
    when the stage declares no objective or no child has a value."""
    if runs.empty or "tags.objective" not in runs:
        return None
    objective = runs["tags.objective"].dropna()
    column = f"metrics.{objective.iloc[0]}" if len(objective) else None
    if column not in runs:
        return None
    done = runs[(runs["status"] == "FINISHED") & runs[column].notna()]
    if done.empty:
        return None
    best = done.loc[done[column].idxmin()]
    params = {c.split(".", 1)[1]: v for c, v in best.items() if c.startswith("params.") and pd.notna(v)}
    return {"run_id": best["run_id"], "objective": objective.iloc[0], "value": float(best[column]), "params": params}


def log_best_child(client, parent_id: str, best: dict) -> None:
    """The sweep's answer on its parent run, as MLflow's tuning guide has it: the best child's params
    and objective value, and a tag naming that child."""
    # lazy: Hydra imports this callback at every start; MLflow loads only where a sweep talks to the store
    from mlflow.entities import Metric, Param

    params = [Param(k, str(v)[:6000]) for k, v in sorted(best["params"].items())]
    metric = Metric(best["objective"], best["value"], int(pd.Timestamp.now().timestamp() * 1000), 0)
    client.log_batch(parent_id, metrics=[metric], params=params)
    client.set_tag(parent_id, "best_child_run_id", best["run_id"])


def child_runs(config: DictConfig, parent_id: str) -> pd.DataFrame:
    # lazy: Hydra imports this callback at every start; MLflow loads only where a sweep talks to the store
    import mlflow

    uri, client, exp_id = _store(config)
    mlflow.set_tracking_uri(uri)
    return mlflow.search_runs(experiment_ids=[exp_id], filter_string=f"tags.mlflow.parentRunId = '{parent_id}'")


def publish(table: pd.DataFrame, csv_path: Path, metrics_path: Path) -> None:
    """The sweep's table as a CSV and as DVC metrics keyed by the first swept value."""
    with atomic_path(csv_path) as tmp:
        table.to_csv(tmp, index=False)
    # else the first swept param: a column of strings, as MLflow keeps params (a first column of
    # numbers is a metric: nothing was swept, and the row's number is the key)
    first = table.columns[0]
    swept = first not in ("run_id", "status") and not pd.api.types.is_numeric_dtype(table[first])
    key = "ablation" if "ablation" in table else (first if swept else None)
    numeric = table.select_dtypes("number")
    metrics = {
        str(row[key] if key else i): {k: float(v) for k, v in numeric.loc[i].items() if pd.notna(v)}
        for i, row in table.iterrows()
    }
    write_json(metrics_path, metrics)


def refuse(message: str) -> None:
    """One line and exit status 2, as trajsynth.stage.fail (a layer above this one) reports."""
    print(f"error: {message}", file=sys.stderr, flush=True)
    raise SystemExit(2)


def claim(sweep_dir: Path):
    """``parent_run_id`` in ``sweep_dir``, created exclusively and open for writing: a folder
    another sweep holds is refused, never shared (its summary would mix both sweeps' jobs)."""
    marker = sweep_dir / "parent_run_id"
    try:
        return open(marker, "x")
    except FileExistsError:
        refuse(f"{marker}: another sweep holds this folder (hydra.sweep.dir); give this one its own")


def unfinished(runs: pd.DataFrame) -> list[str]:
    """Each child of ``runs`` that did not finish, as its job (its run name: the job's overrides),
    its status and, for a SLURM job, its job id: ``dropout=0.2 KILLED (SLURM job 7_1)``."""
    if runs.empty:
        return []
    out = []
    for _, r in runs[runs["status"] != "FINISHED"].iterrows():
        job = r.get("tags.slurm_job_id")
        where = f" (SLURM job {job})" if isinstance(job, str) and job else ""
        out.append(f"{r.get('tags.mlflow.runName') or r['run_id']} {r['status']}{where}")
    return sorted(out)


def tag_unfinished(client, parent: str, runs: pd.DataFrame) -> list[str]:
    """Tag the sweep's ``parent`` run ``unfinished_jobs`` with its children that did not finish
    (:func:`unfinished`), where there are any; returns them."""
    failed = unfinished(runs)
    if failed:
        client.set_tag(parent, "unfinished_jobs", "; ".join(failed)[:5000])
    return failed


def end_open_runs(client, exp_id: str, parent: str, status: str) -> list[str]:
    """End ``parent`` and its children still RUNNING with ``status``; returns the ids ended. A
    parent already ended keeps its status."""
    running = f"tags.mlflow.parentRunId = '{parent}' and attributes.status = 'RUNNING'"
    ended = [r.info.run_id for r in client.search_runs([exp_id], running, max_results=1000)]
    if client.get_run(parent).info.status == "RUNNING":
        ended.append(parent)
    for run_id in ended:
        client.set_terminated(run_id, status=status)
    return ended


def output_path(config: DictConfig, sweep_dir: Path, path) -> Path:
    """Where a sweep writes ``path``: run by DVC, the stage's own sweep writes the stage's outputs;
    ad hoc, the same place under the sweep's folder (trajsynth.stage.run_folder: an ad-hoc run never
    overwrites a DVC output). A path outside the project is no DVC output: left as given."""
    ad_hoc = not os.environ.get("DVC_STAGE") and config.get("outputs") != "pipeline"
    root = Path(config.paths.root)
    inside = Path(path).is_relative_to(root)
    return sweep_dir / Path(path).relative_to(root) if ad_hoc and inside else Path(path)


class SweepCallback(Callback):
    def __init__(self) -> None:
        self._open: tuple | None = None  # (client, experiment id, parent id) while the sweep runs
        self._sigterm = None  # the SIGTERM handler before the sweep's
        self._written_since = 0  # the files the sweep puts in place: WRITTEN[_written_since:]
        self._config: DictConfig | None = None  # the sweep's, for its end at exit

    def on_multirun_start(self, config: DictConfig, **kwargs: Any) -> None:
        sweep_dir = Path(config.hydra.sweep.dir)
        sweep_dir.mkdir(parents=True, exist_ok=True)
        marker = claim(sweep_dir)
        root = config.paths.root
        tags = {
            "stage": str(config.stage),
            "sweep": sweep_dir.name,
            "sweep_parent": "true",
            "host": socket.gethostname(),  # with pid: a sweep SIGKILL'd is marked KILLED at the next start
            "pid": str(os.getpid()),
            **mlflow_system_tags(root, git_commit(root)),
        }
        if OmegaConf.select(config, "hydra.runtime.choices.hparams_search"):
            # the stage's own sweep: until it finishes, no run vouches for the outputs it rewrites
            forget_run(output_path(config, sweep_dir, config.paths.reports), str(config.stage))
        self._written_since = len(WRITTEN)
        self._config = config
        self._sigterm = on_sigterm()  # from here on: between jobs, and while the launcher waits on them
        with marker:
            try:
                _, client, exp_id = _store(config)
                with sigterm_held():  # created, written down and ended at exit, whatever comes
                    run = client.create_run(exp_id, run_name=f"{config.stage}-sweep", tags=tags)
                    self._open = (client, exp_id, run.info.run_id)
                    atexit.register(self.end_interrupted)
                marker.write(run.info.run_id + "\n")
            except BaseException:
                Path(marker.name).unlink(missing_ok=True)  # the folder is not held by a parent that never was
                raise
        log.info(f"[sweep] parent MLflow run {run.info.run_id}; jobs in {sweep_dir}")

    def end_interrupted(self) -> None:
        """At exit, when the sweep never reached on_multirun_end: its parent and the children still
        RUNNING end KILLED after SIGTERM or Ctrl-C, FAILED after anything else (a job's exit)."""
        if self._open is None:
            return
        client, exp_id, parent = self._open
        self._open = None
        interrupted = terminated() or isinstance(getattr(sys, "last_value", None), KeyboardInterrupt)
        end_open_runs(client, exp_id, parent, "KILLED" if interrupted else "FAILED")
        if self._config is None:
            return
        # what the jobs that did finish computed is kept: the summary, and the parent names the others
        sweep_dir = Path(self._config.hydra.sweep.dir)
        try:
            runs = child_runs(self._config, parent)
            with atomic_path(sweep_dir / "summary.csv") as tmp:
                summarise(runs).to_csv(tmp, index=False)
        except Exception as e:  # noqa: BLE001 - at exit, after another error: say it, never mask that one
            print(f"error: sweep {sweep_dir}: its summary could not be written ({e})", file=sys.stderr)
            return
        failed = tag_unfinished(client, parent, runs)
        done = int((runs["status"] == "FINISHED").sum()) if len(runs) else 0
        named = f"; not finished: {'; '.join(failed)}" if failed else ""
        status = "KILLED" if interrupted else "FAILED"
        print(
            f"error: sweep {sweep_dir}: {done} of {len(runs)} jobs finished{named}; "
            f"parent run {parent} ended {status}; summary: {sweep_dir / 'summary.csv'}",
            file=sys.stderr,
            flush=True,
        )

    def on_multirun_end(self, config: DictConfig, **kwargs: Any) -> None:
        sweep_dir = Path(config.hydra.sweep.dir)
        marker = sweep_dir / "parent_run_id"
        if not marker.exists():
            return
        parent = marker.read_text().strip()
        _, client, _ = _store(config)
        status = "FAILED"
        try:
            runs = child_runs(config, parent)
            table = summarise(runs)
            best = best_child(runs)
            if best is not None:
                log_best_child(client, parent, best)
                log.info(f"[sweep] best job by {best['objective']}: {best['value']:.4g} (run {best['run_id']})")
            summary = sweep_dir / "summary.csv"
            with atomic_path(summary) as tmp:
                table.to_csv(tmp, index=False)
            client.log_artifact(parent, str(summary))
            client.set_tag(parent, "n_jobs", str(len(table)))
            out = lambda path: output_path(config, sweep_dir, path)  # noqa: E731
            if config.get("sweep_summary"):
                publish(table, out(config.sweep_summary), out(config.paths.metrics) / f"{config.stage}.json")
            failed = len(tag_unfinished(client, parent, runs))
            # A sweep none of whose jobs recorded a run did not finish either.
            status = "FINISHED" if len(table) and failed == 0 else "FAILED"
            if status == "FINISHED" and OmegaConf.select(config, "hydra.runtime.choices.hparams_search"):
                # the stage's own sweep (ablations, crossval): its parent run stands for the stage's
                # outputs; an ad-hoc sweep (-m dropout=0,0.2) wrote nothing of the stage's
                record_run(
                    out(config.paths.reports),
                    stage=str(config.stage),
                    run_id=parent,
                    experiment=config.tracking.experiment,
                    git_commit=git_commit(config.paths.root),
                    data_source=str(config.data.source),
                    written_since=self._written_since,
                )
            log.info(f"[sweep] {len(table)} jobs ({failed} not finished); summary: {summary}")
        finally:  # never leave the parent RUNNING
            client.set_terminated(parent, status=status)
            atexit.unregister(self.end_interrupted)
            self._open = None
            restore_sigterm(self._sigterm)
