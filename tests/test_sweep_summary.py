"""The sweep's published summary, on hand-made inputs with hand-computed answers.

``summarise`` turns ``mlflow.search_runs`` output into the table that is published (one row per
job: the swept values, the final metrics, the run id, the status); ``publish`` writes it as a CSV
and as DVC metrics; ``SweepCallback`` opens the parent run, collects its children into
``summary.csv`` and closes the parent. Every expected value below was worked out by hand.
Results are compared in the order the code produces them, never sorted first.
"""

from __future__ import annotations

import json
import os
import re
import signal
from datetime import datetime
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import yaml
from mlflow.tracking import MlflowClient
from omegaconf import OmegaConf

from trajsynth.paths import CONF_DIR
from trajsynth.runtime import Terminated
from trajsynth.tracking import sweep
from trajsynth.tracking.sweep import SweepCallback, publish, summarise

from .helpers.project import seed_store

NAN = float("nan")


# --------------------------------------------------------------------------- summarise


def search_runs_frame() -> pd.DataFrame:
    """Four child runs shaped like ``mlflow.search_runs`` output, given out of their sorted order.

    params (strings, as MLflow stores them):
      K                3, 5, 5, 3                       -> varies; sorts before "ablation" (ASCII 'K' < 'a')
      ablation         no_mdn, full, full, full         -> varies; must be moved to the front
      decoder.dropout  0.0, 0.2, 0.0, 0.2               -> varies; keeps its inner dot once stripped
      hidden           64, NaN, 64, 64                  -> varies only because of the NaN
      notes            NaN everywhere                   -> constant (all missing): dropped
      seed             0 everywhere                     -> constant: dropped
    metrics: val/loss, test/dtw_mt, epochs (final values) and epoch/loss, epoch/val_loss (series).
    """
    return pd.DataFrame(
        {
            "run_id": ["r0", "r1", "r2", "r3"],
            "experiment_id": ["1", "1", "1", "1"],
            "status": ["KILLED", "FAILED", "FINISHED", "FINISHED"],
            "artifact_uri": ["file:///a/r0", "file:///a/r1", "file:///a/r2", "file:///a/r3"],
            "start_time": pd.to_datetime([4, 3, 2, 1], unit="s", utc=True),
            "metrics.val/loss": [0.4, NAN, 0.2, 0.3],
            "metrics.epoch/loss": [9.0, 8.0, 7.0, 6.0],
            "metrics.test/dtw_mt": [1.25, NAN, 2.5, 3.75],
            "metrics.epochs": [10.0, 2.0, 10.0, 10.0],
            "metrics.epoch/val_loss": [5.0, 5.0, 5.0, 5.0],
            "params.seed": ["0", "0", "0", "0"],
            "params.hidden": ["64", None, "64", "64"],
            "params.decoder.dropout": ["0.0", "0.2", "0.0", "0.2"],
            "params.ablation": ["no_mdn", "full", "full", "full"],
            "params.notes": [None, None, None, None],
            "params.K": ["3", "5", "5", "3"],
            "tags.mlflow.runName": ["a", "b", "c", "d"],
            "tags.mlflow.parentRunId": ["p", "p", "p", "p"],
            "tags.stage": ["train_decoder"] * 4,
        }
    )


def test_summarise_keeps_varying_params_ablation_first_then_sorted_metrics_run_id_status():
    """Pins the column list and its order: the params that vary (ablation moved first, the rest
    alphabetical: K, decoder.dropout, hidden -- hidden varies only through a NaN, so missing
    counts as a value), the constant ones dropped (seed, and notes which is NaN in every run),
    then the final metrics sorted by name with the ``epoch/`` series left out (``epochs`` has no
    slash, so it is a final metric and stays), then run_id and status; prefixes stripped
    (``params.decoder.dropout`` -> ``decoder.dropout``); no tags, times or artifact URIs."""
    table = summarise(search_runs_frame())
    assert list(table.columns) == [
        "ablation",
        "K",
        "decoder.dropout",
        "hidden",
        "epochs",
        "test/dtw_mt",
        "val/loss",
        "run_id",
        "status",
    ]


def test_summarise_sorts_rows_by_the_varying_params_in_column_order_and_keeps_failed_jobs():
    """Pins the row order: by ablation, then K, then decoder.dropout, then hidden (so not by K
    first, not by run id, not as given): full/3/0.2 (r3), full/5/0.0 (r2), full/5/0.2 (r1),
    no_mdn/3/0.0 (r0). The FAILED and KILLED jobs are kept with their NaN metrics; every value
    stays with its own run; the index is 0..3."""
    table = summarise(search_runs_frame())
    expected = pd.DataFrame(
        {
            "ablation": ["full", "full", "full", "no_mdn"],
            "K": ["3", "5", "5", "3"],
            "decoder.dropout": ["0.2", "0.0", "0.2", "0.0"],
            "hidden": ["64", "64", None, "64"],
            "epochs": [10.0, 10.0, 2.0, 10.0],
            "test/dtw_mt": [3.75, 2.5, NAN, 1.25],
            "val/loss": [0.3, 0.2, NAN, 0.4],
            "run_id": ["r3", "r2", "r1", "r0"],
            "status": ["FINISHED", "FINISHED", "FAILED", "KILLED"],
        }
    )
    assert list(table["run_id"]) == ["r3", "r2", "r1", "r0"]
    assert list(table["status"]) == ["FINISHED", "FINISHED", "FAILED", "KILLED"]
    assert list(table.index) == [0, 1, 2, 3]
    pd.testing.assert_frame_equal(table, expected)


def test_summarise_without_varying_params_sorts_by_run_id_and_drops_a_constant_ablation():
    """Pins the fallback: when no param varies (seed and ablation are the same in every run) no
    param column is kept -- a constant ablation is dropped like any other -- and the rows are
    ordered by run id (given as b, c, a)."""
    runs = pd.DataFrame(
        {
            "run_id": ["b", "c", "a"],
            "status": ["FINISHED", "FAILED", "FINISHED"],
            "metrics.test/dtw_mt": [2.0, 3.0, 1.0],
            "metrics.epoch/loss": [0.5, 0.5, 0.5],
            "params.ablation": ["full", "full", "full"],
            "params.seed": ["7", "7", "7"],
            "tags.stage": ["crossval"] * 3,
        }
    )
    table = summarise(runs)
    expected = pd.DataFrame(
        {
            "test/dtw_mt": [1.0, 2.0, 3.0],
            "run_id": ["a", "b", "c"],
            "status": ["FINISHED", "FINISHED", "FAILED"],
        }
    )
    pd.testing.assert_frame_equal(table, expected)


def test_summarise_with_one_varying_param_and_no_ablation():
    """Pins the common case ``-m dropout=0.2,0.0``: one varying param named without prefix, sorted
    as the strings MLflow stores ("0.0" before "0.2"), with the seed dropped and no ablation."""
    runs = pd.DataFrame(
        {
            "run_id": ["x1", "x2"],
            "status": ["FAILED", "FINISHED"],
            "metrics.test/dtw_mt": [NAN, 0.5],
            "params.dropout": ["0.2", "0.0"],
            "params.seed": ["0", "0"],
        }
    )
    table = summarise(runs)
    expected = pd.DataFrame(
        {
            "dropout": ["0.0", "0.2"],
            "test/dtw_mt": [0.5, NAN],
            "run_id": ["x2", "x1"],
            "status": ["FINISHED", "FAILED"],
        }
    )
    pd.testing.assert_frame_equal(table, expected)


def test_summarise_of_no_runs_is_empty():
    """Pins that a sweep with no child runs (search_runs gives an empty frame, without columns)
    summarises to an empty frame instead of raising on the missing run_id/status columns."""
    table = summarise(pd.DataFrame())
    assert isinstance(table, pd.DataFrame) and table.empty and len(table) == 0


# --------------------------------------------------------------------------- publish


def test_publish_writes_the_csv_and_metrics_keyed_by_ablation(tmp_path):
    """Pins publish on a summarise-shaped table: the CSV is the table exactly (no index column,
    NaN as an empty field, columns in order); the metrics JSON is keyed by the ablation name and
    holds only the numeric columns (epochs as a float, not the string params, run id or status),
    with the NaN metric of the failed job left out rather than written as NaN."""
    table = pd.DataFrame(
        {
            "ablation": ["full", "no_mdn"],
            "decoder.dropout": ["0.0", "0.2"],
            "epochs": np.array([3, 4], dtype="int64"),
            "test/dtw_mt": [1.5, NAN],
            "val/loss": [0.25, 0.75],
            "run_id": ["r1", "r2"],
            "status": ["FINISHED", "FAILED"],
        }
    )
    csv_path, metrics_path = tmp_path / "reports" / "sweep.csv", tmp_path / "metrics" / "train_decoder.json"
    publish(table, csv_path, metrics_path)
    assert csv_path.read_text() == (
        "ablation,decoder.dropout,epochs,test/dtw_mt,val/loss,run_id,status\n"
        "full,0.0,3,1.5,0.25,r1,FINISHED\n"
        "no_mdn,0.2,4,,0.75,r2,FAILED\n"
    )
    back = pd.read_csv(csv_path, dtype={"decoder.dropout": str})
    pd.testing.assert_frame_equal(back, table)
    metrics = json.loads(metrics_path.read_text())
    assert metrics == {
        "full": {"epochs": 3.0, "test/dtw_mt": 1.5, "val/loss": 0.25},
        "no_mdn": {"epochs": 4.0, "val/loss": 0.75},
    }
    assert type(metrics["full"]["epochs"]) is float  # written as 3.0, not 3
    assert sorted(p.name for p in csv_path.parent.iterdir()) == ["sweep.csv"]  # no temporaries left
    assert sorted(p.name for p in metrics_path.parent.iterdir()) == ["train_decoder.json"]


def test_publish_keys_by_ablation_even_when_it_is_not_the_first_column(tmp_path):
    """Pins that an ``ablation`` column is the key wherever it stands: here K comes first and
    its values ("3", "5") must not be the keys."""
    table = pd.DataFrame(
        {
            "K": ["3", "5"],
            "ablation": ["no_offsets", "full"],
            "test/dtw_mt": [4.0, 2.0],
            "run_id": ["a", "b"],
            "status": ["FINISHED"] * 2,
        }
    )
    publish(table, tmp_path / "s.csv", tmp_path / "m.json")
    assert json.loads((tmp_path / "m.json").read_text()) == {
        "no_offsets": {"test/dtw_mt": 4.0},
        "full": {"test/dtw_mt": 2.0},
    }


def test_publish_keys_by_the_first_swept_value_without_ablation(tmp_path):
    """Pins the key without an ablation column: the first column's value, as written in the table
    (the string "0.2", not a row number); rows keep their own metrics."""
    table = pd.DataFrame(
        {
            "dropout": ["0.2", "0.0"],
            "test/dtw_mt": [0.5, NAN],
            "val/loss": [1.0, 2.0],
            "run_id": ["a", "b"],
            "status": ["FINISHED", "FAILED"],
        }
    )
    publish(table, tmp_path / "s.csv", tmp_path / "m.json")
    assert json.loads((tmp_path / "m.json").read_text()) == {
        "0.2": {"test/dtw_mt": 0.5, "val/loss": 1.0},
        "0.0": {"val/loss": 2.0},
    }
    assert (tmp_path / "s.csv").read_text() == (
        "dropout,test/dtw_mt,val/loss,run_id,status\n0.2,0.5,1.0,a,FINISHED\n0.0,,2.0,b,FAILED\n"
    )


def test_publish_keys_by_row_number_when_no_param_varies(tmp_path):
    """Pins the key when the table starts with run_id (nothing swept): the row number "0", "1", ...
    -- not the run id -- and a row whose only metric is NaN gets an empty dict, not no entry."""
    table = pd.DataFrame({"test/dtw_mt": [1.0, NAN], "run_id": ["id-a", "id-b"], "status": ["FINISHED", "FAILED"]})[
        ["run_id", "test/dtw_mt", "status"]
    ]
    publish(table, tmp_path / "s.csv", tmp_path / "m.json")
    assert json.loads((tmp_path / "m.json").read_text()) == {"0": {"test/dtw_mt": 1.0}, "1": {}}
    assert (tmp_path / "s.csv").read_text() == "run_id,test/dtw_mt,status\nid-a,1.0,FINISHED\nid-b,,FAILED\n"


def test_publish_keys_by_row_number_when_a_sweep_of_one_job_starts_with_a_metric(tmp_path):
    """A sweep of one job (``ablation=default``): summarise keeps no param (none varies), so the
    table starts with a metric; its value is no key, the row number is."""
    table = pd.DataFrame({"test/dtw_mt": [12.5], "val/loss": [1.0], "run_id": ["a"], "status": ["FINISHED"]})
    publish(table, tmp_path / "s.csv", tmp_path / "m.json")
    assert json.loads((tmp_path / "m.json").read_text()) == {"0": {"test/dtw_mt": 12.5, "val/loss": 1.0}}


def test_publish_writes_integer_columns_as_floats(tmp_path):
    """Pins the float conversion: with only integer metric columns (a row of them stays int64)
    the JSON still holds 10.0 and 3.0, not 10 and 3."""
    table = pd.DataFrame(
        {
            "ablation": ["full"],
            "epochs": np.array([10], dtype="int64"),
            "n_pairs": np.array([3], dtype="int64"),
            "run_id": ["a"],
            "status": ["FINISHED"],
        }
    )
    publish(table, tmp_path / "s.csv", tmp_path / "m.json")
    assert (tmp_path / "m.json").read_text() == '{\n  "full": {\n    "epochs": 10.0,\n    "n_pairs": 3.0\n  }\n}\n'


# --------------------------------------------------------------------------- SweepCallback


@pytest.fixture
def mlflow_globals():
    """``child_runs`` calls mlflow.set_tracking_uri, which also sets MLFLOW_TRACKING_URI in
    os.environ; put both back so that later tests resolve their own stores."""
    from mlflow.tracking._tracking_service import utils

    saved_uri, saved_env = utils._tracking_uri, os.environ.pop("MLFLOW_TRACKING_URI", None)
    yield
    utils._tracking_uri = saved_uri
    os.environ.pop("MLFLOW_TRACKING_URI", None)
    if saved_env is not None:
        os.environ["MLFLOW_TRACKING_URI"] = saved_env


@pytest.fixture
def at_exit(monkeypatch):
    """What SweepCallback hands to atexit (the hook that ends a sweep interrupted before its end
    callback), kept here instead: a test calls it as the interpreter's exit would, and pytest's
    own exit never runs it on a store already deleted. The SIGTERM handler a sweep installs is put
    back, and so is the flag a SIGTERM sets."""
    from trajsynth import runtime

    hooks: list = []
    monkeypatch.setattr(sweep.atexit, "register", hooks.append)
    monkeypatch.setattr(sweep.atexit, "unregister", lambda f: hooks.remove(f) if f in hooks else None)
    previous = signal.getsignal(signal.SIGTERM)
    yield hooks
    signal.signal(signal.SIGTERM, previous)
    runtime._signalled.clear()


@pytest.fixture
def sweep_cfg(tmp_path, store_template, mlflow_globals, at_exit):
    """cfg(**extra) -> a DictConfig with the keys SweepCallback reads, on a copy of the empty
    SQLite store in tmp_path/root (copied, because creating a store's schema takes seconds)."""
    root = tmp_path / "root"
    seed_store(root, store_template)

    def make(**extra):
        return OmegaConf.create(
            {
                "hydra": {"sweep": {"dir": str(tmp_path / "multirun" / "2024-01-01" / "12-00-00")}},
                "tracking": {"uri": f"sqlite:///{root}/mlflow.db", "experiment": "trajsynth"},
                "paths": {"root": str(root), "metrics": str(root / "metrics")},
                "stage": "train_decoder",
                **extra,
            }
        )

    return make


def start_sweep(cfg) -> tuple[MlflowClient, str, str]:
    """Run on_multirun_start; return a client on the store, the experiment id and the parent id."""
    SweepCallback().on_multirun_start(cfg)
    parent = (Path(cfg.hydra.sweep.dir) / "parent_run_id").read_text().strip()
    client = MlflowClient(cfg.tracking.uri)
    return client, client.get_experiment_by_name("trajsynth").experiment_id, parent


def add_job(client, exp_id, parent, dropout: str, dtw: float, status: str) -> str:
    """One sweep job's run as trajsynth.stage records it: a child of ``parent``, with a constant
    seed, the swept dropout, an epoch series and a final metric, then terminated with ``status``."""
    run_id = client.create_run(exp_id, tags={"mlflow.parentRunId": parent, "stage": "train_decoder"}).info.run_id
    client.log_param(run_id, "seed", "0")
    client.log_param(run_id, "dropout", dropout)
    for step, loss in enumerate((3.0, 2.0)):
        client.log_metric(run_id, "epoch/loss", loss, step=step)
    client.log_metric(run_id, "test/dtw_mt", dtw)
    client.set_terminated(run_id, status=status)
    return run_id


def test_multirun_start_opens_one_running_parent_and_writes_its_id(sweep_cfg):
    """Pins on_multirun_start: the sweep folder is created, ``parent_run_id`` holds the id and a
    newline, and the parent is RUNNING in the configured experiment, named ``<stage>-sweep`` and
    tagged stage, sweep (the folder's name) and sweep_parent=true."""
    cfg = sweep_cfg()
    client, exp_id, parent = start_sweep(cfg)
    assert (Path(cfg.hydra.sweep.dir) / "parent_run_id").read_text() == parent + "\n"
    run = client.get_run(parent)
    assert run.info.status == "RUNNING" and run.info.experiment_id == exp_id
    assert run.info.run_name == "train_decoder-sweep"
    assert {k: run.data.tags[k] for k in ("stage", "sweep", "sweep_parent")} == {
        "stage": "train_decoder",
        "sweep": "12-00-00",
        "sweep_parent": "true",
    }


def test_multirun_end_with_a_failed_job_fails_the_parent_and_keeps_both_rows(sweep_cfg):
    """Pins on_multirun_end with one FINISHED and one FAILED job (plus an unrelated run in the
    same experiment, which must not be collected): the parent ends FAILED, is tagged n_jobs="2",
    carries summary.csv as an artifact, and summary.csv holds exactly the two jobs sorted by the
    swept dropout, with their metrics, run ids and both statuses (no seed, no epoch/ series).
    Without sweep_summary nothing is published to paths.metrics."""
    cfg = sweep_cfg()
    client, exp_id, parent = start_sweep(cfg)
    failed = add_job(client, exp_id, parent, "0.2", 2.5, "FAILED")
    finished = add_job(client, exp_id, parent, "0.0", 1.5, "FINISHED")
    other = client.create_run(exp_id, tags={"stage": "train_decoder"}).info.run_id
    client.set_terminated(other, status="FINISHED")

    SweepCallback().on_multirun_end(cfg)

    run = client.get_run(parent)
    assert run.info.status == "FAILED" and run.info.end_time is not None
    assert run.data.tags["n_jobs"] == "2"
    assert [a.path for a in client.list_artifacts(parent)] == ["summary.csv"]
    summary = Path(cfg.hydra.sweep.dir) / "summary.csv"
    assert summary.read_text() == (
        f"dropout,test/dtw_mt,run_id,status\n0.0,1.5,{finished},FINISHED\n0.2,2.5,{failed},FAILED\n"
    )
    assert not (Path(cfg.paths.root) / "metrics").exists()


def test_multirun_end_with_every_job_finished_finishes_the_parent_and_publishes(sweep_cfg, tmp_path, monkeypatch):
    """Pins the all-FINISHED case with sweep_summary set, run by DVC: the parent ends FINISHED with
    n_jobs="2"; the published CSV equals summary.csv; ``<paths.metrics>/<stage>.json`` is keyed by
    the swept dropout string and holds only the final metric."""
    monkeypatch.setenv("DVC_STAGE", "train_decoder")  # the stage's own sweep under dvc repro
    published = tmp_path / "reports" / "dropout_sweep.csv"
    cfg = sweep_cfg(sweep_summary=str(published))
    client, exp_id, parent = start_sweep(cfg)
    a = add_job(client, exp_id, parent, "0.2", 2.5, "FINISHED")
    b = add_job(client, exp_id, parent, "0.0", 1.5, "FINISHED")

    SweepCallback().on_multirun_end(cfg)

    run = client.get_run(parent)
    assert run.info.status == "FINISHED" and run.data.tags["n_jobs"] == "2"
    expected_csv = f"dropout,test/dtw_mt,run_id,status\n0.0,1.5,{b},FINISHED\n0.2,2.5,{a},FINISHED\n"
    assert (Path(cfg.hydra.sweep.dir) / "summary.csv").read_text() == expected_csv
    assert published.read_text() == expected_csv
    metrics = json.loads((Path(cfg.paths.root) / "metrics" / "train_decoder.json").read_text())
    assert metrics == {"0.0": {"test/dtw_mt": 1.5}, "0.2": {"test/dtw_mt": 2.5}}


def test_an_ad_hoc_sweep_publishes_into_its_own_folder_never_the_pipelines(sweep_cfg, monkeypatch):
    """Not run by DVC, the same sweep writes its table and metrics under its sweep folder (the
    project's layout mirrored there) and leaves the pipeline's metrics file alone."""
    monkeypatch.delenv("DVC_STAGE", raising=False)
    root = Path(sweep_cfg().paths.root)
    cfg = sweep_cfg(sweep_summary=str(root / "reports" / "dropout_sweep.csv"))
    client, exp_id, parent = start_sweep(cfg)
    add_job(client, exp_id, parent, "0.0", 1.5, "FINISHED")
    SweepCallback().on_multirun_end(cfg)
    sweep = Path(cfg.hydra.sweep.dir)
    assert (sweep / "reports" / "dropout_sweep.csv").exists() and (sweep / "metrics" / "train_decoder.json").exists()
    assert not (root / "reports").exists() and not (root / "metrics").exists()


def test_multirun_end_with_a_killed_job_fails_the_parent(sweep_cfg):
    """Pins that any status other than FINISHED counts as not finished: one FINISHED and one
    KILLED job (no FAILED one) still end the parent FAILED, with n_jobs="2"."""
    cfg = sweep_cfg()
    client, exp_id, parent = start_sweep(cfg)
    add_job(client, exp_id, parent, "0.0", 1.5, "FINISHED")
    add_job(client, exp_id, parent, "0.2", 2.5, "KILLED")
    SweepCallback().on_multirun_end(cfg)
    run = client.get_run(parent)
    assert run.info.status == "FAILED" and run.data.tags["n_jobs"] == "2"


def test_multirun_end_with_no_child_runs_fails_the_parent_with_n_jobs_0(sweep_cfg):
    """Pins the no-jobs-recorded case: the summary is written (empty), the parent is tagged
    n_jobs="0" and ends FAILED: a sweep none of whose jobs recorded a run did not finish."""
    cfg = sweep_cfg()
    client, _, parent = start_sweep(cfg)
    SweepCallback().on_multirun_end(cfg)
    run = client.get_run(parent)
    assert run.info.status == "FAILED" and run.data.tags["n_jobs"] == "0"
    assert (Path(cfg.hydra.sweep.dir) / "summary.csv").exists()


def test_multirun_end_never_leaves_the_parent_running_when_summarising_fails(sweep_cfg, monkeypatch):
    """Pins the ``finally``: if building the summary raises, the error propagates, the parent is
    closed as FAILED (not left RUNNING, not FINISHED) and no n_jobs tag is written."""
    cfg = sweep_cfg()
    client, exp_id, parent = start_sweep(cfg)
    add_job(client, exp_id, parent, "0.0", 1.5, "FINISHED")

    def broken(runs):
        raise RuntimeError("summary broke")

    monkeypatch.setattr(sweep, "summarise", broken)
    with pytest.raises(RuntimeError, match="summary broke"):
        SweepCallback().on_multirun_end(cfg)
    run = client.get_run(parent)
    assert run.info.status == "FAILED" and "n_jobs" not in run.data.tags


def test_multirun_end_without_a_parent_marker_does_nothing(sweep_cfg, tmp_path):
    """Pins the early return: with no ``parent_run_id`` in the sweep folder (the start callback
    never ran) no summary is written and no run is created or closed."""
    cfg = sweep_cfg(sweep_summary=str(tmp_path / "published.csv"))
    SweepCallback().on_multirun_end(cfg)
    assert not Path(cfg.hydra.sweep.dir).exists() and not (tmp_path / "published.csv").exists()
    client = MlflowClient(cfg.tracking.uri)
    assert client.get_experiment_by_name("trajsynth") is None


def test_the_sweep_folder_may_exist_and_artifacts_go_under_the_project_root(sweep_cfg):
    """Hydra may have made the sweep folder already: on_multirun_start accepts it. The summary
    artifact lands in the store's artifact root, ``<paths.root>/mlartifacts``."""
    cfg = sweep_cfg()
    Path(cfg.hydra.sweep.dir).mkdir(parents=True)
    client, exp_id, parent = start_sweep(cfg)
    add_job(client, exp_id, parent, "0.0", 1.0, "FINISHED")
    SweepCallback().on_multirun_end(cfg)
    stored = list((Path(cfg.paths.root) / "mlartifacts").rglob("summary.csv"))
    assert len(stored) == 1 and parent in str(stored[0])


def test_only_a_stages_own_finished_sweep_records_its_parent_as_the_run_behind_the_outputs(
    sweep_cfg, tmp_path, monkeypatch
):
    """A sweep declared by the stage (``hparams_search``, like ablations and crossval) writes
    ``<paths.reports>/runs/<stage>.json`` naming the parent run; an ad-hoc ``-m`` sweep does not,
    so the report keeps citing the run that produced the pipeline's outputs."""
    monkeypatch.setenv("DVC_STAGE", "train_decoder")
    reports = tmp_path / "reports"
    extra = {
        "paths": {
            "root": str(tmp_path / "root"),
            "metrics": str(tmp_path / "root" / "metrics"),
            "reports": str(reports),
        },
        "data": {"source": "synthetic"},
    }
    record = reports / "runs" / "train_decoder.json"
    for hparams_search in (None, "ablations"):
        cfg = sweep_cfg(**extra)
        cfg.hydra.sweep.dir = str(tmp_path / "multirun" / str(hparams_search))  # one folder a sweep
        cfg.hydra.runtime = {"choices": {"hparams_search": hparams_search}}
        client, exp_id, parent = start_sweep(cfg)
        add_job(client, exp_id, parent, "0.0", 1.0, "FINISHED")
        SweepCallback().on_multirun_end(cfg)
        if hparams_search is None:
            assert not record.exists()
    written = json.loads(record.read_text())
    assert written["run_id"] == parent and written["stage"] == "train_decoder"
    assert written["experiment"] == "trajsynth" and written["data_source"] == "synthetic"


# --------------------------------------------------------------------------- sweeps side by side, sweeps cut short


def sweep_folder_name(at: datetime) -> str:
    """The folder name conf/hydra/default.yaml gives a sweep started at ``at`` (its ``now`` pattern)."""
    sweep_dir = yaml.safe_load((CONF_DIR / "hydra" / "default.yaml").read_text())["sweep"]["dir"]
    return at.strftime(re.search(r"\$\{now:([^}]+)\}", sweep_dir).group(1))


def test_two_sweeps_started_in_the_same_second_keep_their_own_folders_parents_and_summaries(sweep_cfg, tmp_path):
    """Two sweeps of one stage started 1 ms apart within one second: each its own folder and parent,
    each summary only its own jobs, neither parent left RUNNING."""
    names = [sweep_folder_name(datetime(2026, 3, 1, 12, 0, 0, us)) for us in (1000, 2000)]
    assert names[0] != names[1]
    cfgs = [sweep_cfg() for _ in names]
    for cfg, name in zip(cfgs, names):
        cfg.hydra.sweep.dir = str(tmp_path / "multirun" / "train_decoder" / name)
    started = [start_sweep(cfg) for cfg in cfgs]  # both open before either ends
    jobs = [
        {add_job(client, exp_id, parent, dropout, 1.0, "FINISHED") for dropout in ("0.0", "0.2")}
        for client, exp_id, parent in started
    ]
    for cfg in cfgs:
        SweepCallback().on_multirun_end(cfg)
    client = started[0][0]
    assert started[0][2] != started[1][2]
    for cfg, (_, _, parent), own in zip(cfgs, started, jobs):
        assert (Path(cfg.hydra.sweep.dir) / "parent_run_id").read_text() == parent + "\n"
        assert set(pd.read_csv(Path(cfg.hydra.sweep.dir) / "summary.csv")["run_id"]) == own
        assert client.get_run(parent).info.status == "FINISHED"


def test_a_sweep_in_a_folder_another_sweep_holds_is_refused_in_one_line(sweep_cfg, capsys):
    """Should two sweeps still meet in one folder, the second is refused before it opens a run:
    the first keeps its parent_run_id and stays the folder's only parent."""
    cfg = sweep_cfg()
    client, exp_id, parent = start_sweep(cfg)
    capsys.readouterr()  # the first sweep's own log line (on a worker whose logging an earlier test left, an error)
    with pytest.raises(SystemExit) as exit_:
        SweepCallback().on_multirun_start(cfg)
    assert exit_.value.code == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("error: ") and "parent_run_id" in err and "another sweep" in err and "\n" not in err
    assert (Path(cfg.hydra.sweep.dir) / "parent_run_id").read_text() == parent + "\n"
    assert [r.info.run_id for r in client.search_runs([exp_id], "tags.sweep_parent = 'true'")] == [parent]


def test_sigterm_to_a_sweep_ends_its_parent_and_running_jobs_killed(sweep_cfg, at_exit):
    """SIGTERM between jobs (or while a launcher waits on its workers) raises Terminated in the
    sweep's process; as it exits, the parent and the job still RUNNING end KILLED, the finished
    job stays FINISHED. The parent carries host and pid, so a SIGKILL'd sweep's parent is marked
    KILLED at the next start."""
    cfg = sweep_cfg()
    client, exp_id, parent = start_sweep(cfg)
    assert client.get_run(parent).data.tags["pid"] == str(os.getpid())
    done = add_job(client, exp_id, parent, "0.0", 1.0, "FINISHED")
    running = client.create_run(exp_id, tags={"mlflow.parentRunId": parent}).info.run_id  # a worker's job
    with pytest.raises(Terminated):
        os.kill(os.getpid(), signal.SIGTERM)
    assert len(at_exit) == 1
    at_exit[0]()  # the interpreter's exit
    status = {r: client.get_run(r).info.status for r in (parent, done, running)}
    assert status == {parent: "KILLED", done: "FINISHED", running: "KILLED"}


def test_a_sweep_that_reaches_its_end_leaves_no_exit_hook_and_puts_sigterm_back(sweep_cfg, at_exit):
    """Hydra calls one callback instance at the start and at the end: the end takes back the exit
    hook and the SIGTERM handler the start installed."""
    before = signal.getsignal(signal.SIGTERM)
    cfg = sweep_cfg()
    callback = SweepCallback()
    callback.on_multirun_start(cfg)
    assert len(at_exit) == 1 and signal.getsignal(signal.SIGTERM) != before
    callback.on_multirun_end(cfg)
    assert at_exit == [] and signal.getsignal(signal.SIGTERM) == before
