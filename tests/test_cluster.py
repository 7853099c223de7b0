"""Sweeps on a real cluster engine: a one-node SLURM on this machine (scripts/slurm_local.sh), the
jobs submitted with sbatch by Hydra's submitit launcher (hydra/launcher=slurm), each an MLflow
child of the sweep's parent run; and submitit's local executor (hydra/launcher=submitit_local)."""

from __future__ import annotations

import hashlib
import json
import os
import re
import shutil
import subprocess
import time
from pathlib import Path

import pandas as pd
import pytest
import yaml
from mlflow.tracking import MlflowClient

from trajsynth.paths import ROOT

from .helpers.mlflow_server import mlflow_server
from .helpers.project import project_env, run_in

pytestmark = pytest.mark.integration
SCRIPT = ROOT / "scripts" / "slurm_local.sh"


@pytest.fixture(scope="module")
def slurm(tmp_path_factory) -> Path:
    """A running one-node cluster (munged, slurmctld, slurmd); its slurm.conf. Stopped after the module."""
    missing = [exe for exe in ("munged", "slurmctld", "slurmd", "sbatch") if shutil.which(exe) is None]
    assert not missing, f"{missing} not installed: scripts/setup.sh installs slurm-wlm and munge"
    folder = tmp_path_factory.mktemp("slurm")
    subprocess.run(["bash", str(SCRIPT), "start", str(folder)], check=True, capture_output=True, text=True, timeout=60)
    yield folder / "slurm.conf"
    subprocess.run(["bash", str(SCRIPT), "stop", str(folder)], capture_output=True, timeout=60)


def completion(slurm: Path, pattern: str, timeout_s: float = 20) -> str:
    """The line of the controller's job completion log matching ``pattern`` (it is written a moment
    after the job's result, which is what the launcher waits for)."""
    log = slurm.parent / "log" / "jobcomp.log"
    deadline = time.monotonic() + timeout_s
    while True:
        lines = [line for line in (log.read_text() if log.exists() else "").splitlines() if re.search(pattern, line)]
        if lines or time.monotonic() > deadline:
            assert lines, f"no {pattern!r} in {log}"
            return lines[-1]
        time.sleep(0.5)


def sweep_runs(uri: str):
    client = MlflowClient(uri)
    runs = client.search_runs([client.get_experiment_by_name("trajsynth").experiment_id])
    parents = [r for r in runs if r.data.tags.get("sweep_parent") == "true"]
    children = [r for r in runs if "mlflow.parentRunId" in r.data.tags]
    return parents, children


def test_a_decoder_sweep_runs_through_sbatch_and_logs_through_an_mlflow_server(prepared, slurm, monkeypatch, tmp_path):
    """The jobs are submitted with sbatch and log to an MLflow server (its own SQLite store, the
    artifact store it serves): runs, params, metrics and artifacts arrive through it, none on the
    project's own store or artifact folder."""
    monkeypatch.setenv("SLURM_CONF", str(slurm))
    artifacts = tmp_path / "server_artifacts"
    with mlflow_server(f"sqlite:///{tmp_path}/server.db", artifacts, log=tmp_path / "server.log") as uri:
        run_in(
            prepared,
            *("python", "src/train_decoder.py", "-m", "dropout=0,0.2", "train_decoder.variants=[full]"),
            *("hydra/launcher=slurm", f"tracking.uri={uri}"),
            timeout=900,
        )
        # the jobs ran under SLURM: submitit names each job's folder by its SLURM job id (array_task), its
        # log says the job started there, and the controller's completion log has the jobs COMPLETED
        (sweep,) = (prepared / "logs" / "multirun" / "train_decoder").iterdir()
        job_ids = sorted(p.name for p in (sweep / ".submitit").iterdir() if re.fullmatch(r"\d+_\d+", p.name))
        assert len(job_ids) == 2, job_ids
        for job in job_ids:
            log = (sweep / ".submitit" / job / f"{job}_0_log.out").read_text()
            assert f"JobEnvironment(job_id={job}," in log, log[:500]
        for job in job_ids:
            array, task = job.split("_")
            line = completion(slurm, rf"ArrayJobId={array} ArrayTaskId={task} ")
            assert "Name=train_decoder JobState=COMPLETED" in line and f"WorkDir={prepared} " in line, line
        print(f"SLURM job ids: {job_ids}")
        parents, runs = sweep_runs(uri)
        children = [
            r for r in runs if r.data.tags.get("stage") == "train_decoder"
        ]  # the jobs (each has a variant's child)
        assert len(parents) == 1 and len(children) == 2
        assert {r.data.tags["mlflow.parentRunId"] for r in children} == {parents[0].info.run_id}
        assert all(r.info.status == "FINISHED" for r in [*parents, *children])
        assert sorted(r.data.tags["slurm_job_id"] for r in children) == job_ids  # each run names its job
        assert sorted(float(r.data.params["dropout"]) for r in children) == [0.0, 0.2]
        assert all("val/loss" in r.data.metrics for r in children)
        table = pd.read_csv(sweep / "summary.csv")
        assert sorted(table["dropout"]) == [0.0, 0.2]
        best = min(children, key=lambda r: r.data.metrics["val/loss"])
        assert parents[0].data.tags["best_child_run_id"] == best.info.run_id
        # artifacts went through the server into the store it serves, none into the project
        client = MlflowClient(uri)
        for r in [*parents, *children]:
            assert r.info.artifact_uri.startswith("mlflow-artifacts:"), r.info.artifact_uri
            assert client.list_artifacts(r.info.run_id), r.info.run_id
        stored = {p.relative_to(artifacts).parts[1] for p in artifacts.rglob("*") if p.is_file()}
        assert {r.info.run_id for r in [*parents, *children]} <= stored
        assert not (prepared / "mlartifacts").exists() or not any(
            r.info.run_id in str(p) for p in (prepared / "mlartifacts").rglob("*") for r in children
        )
    client = MlflowClient(f"sqlite:///{prepared}/mlflow.db")
    local = client.get_experiment_by_name("trajsynth")
    assert not client.search_runs(
        [local.experiment_id], "tags.stage = 'train_decoder'"
    )  # nothing in the project's store


def test_the_crossval_folds_run_as_sbatch_jobs_and_write_the_stage_s_folds(prepared, slurm, monkeypatch):
    """The stage's own sweep (one job per fold, joblib by default) on the cluster instead:
    hydra/launcher=slurm replaces the launcher whole, and each fold's job writes its fold."""
    monkeypatch.setenv("SLURM_CONF", str(slurm))
    run_in(prepared, "python", "src/crossval.py", "outputs=pipeline", "hydra/launcher=slurm", timeout=900)
    (sweep,) = (prepared / "logs" / "multirun" / "crossval").iterdir()
    job_ids = sorted(p.name for p in (sweep / ".submitit").iterdir() if re.fullmatch(r"\d+_\d+", p.name))
    assert len(job_ids) == 2, job_ids  # the tiny profile's two folds
    for job in job_ids:
        array, task = job.split("_")
        assert "Name=crossval JobState=COMPLETED" in completion(slurm, rf"ArrayJobId={array} ArrayTaskId={task} ")
    print(f"SLURM job ids: {job_ids}")
    parents, children = sweep_runs(f"sqlite:///{prepared}/mlflow.db")
    folds = [r for r in children if r.data.tags.get("stage") == "crossval"]
    assert len(parents) == 1 and sorted(r.data.params["evaluate.fold"] for r in folds) == ["0", "1"]
    assert sorted(r.data.tags["slurm_job_id"] for r in folds) == job_ids
    assert all(r.info.status == "FINISHED" for r in [*parents, *folds])
    for k in (0, 1):
        assert (prepared / "reports" / "crossval" / f"fold_{k}" / "manifest.json").exists()
    record = json.loads((prepared / "reports" / "runs" / "crossval.json").read_text())
    assert record["run_id"] == parents[0].info.run_id  # its parent stands for the folds, as under joblib


def test_a_stage_s_own_sweep_run_on_the_cluster_is_taken_into_dvc_by_dvc_commit(prepared, slurm, monkeypatch):
    """docs/sweeps.md's recipe for DVC with a cluster: run a stage's own sweep with the cluster's
    launcher into the pipeline's folders, then `dvc commit` the stage: DVC records what the jobs
    wrote, says the stage is up to date, and `dvc repro` goes on from it without rerunning it.
    (ablations, one of its ten jobs: the tiny profile's share.)"""
    monkeypatch.setenv("SLURM_CONF", str(slurm))
    grid = "ablation=default"  # on the command line, it replaces the sweep config's glob(*): one job of ten
    assert "ablations" in run_in(prepared, "dvc", "status", "ablations").stdout  # not run yet: outputs missing
    run_in(prepared, "python", "src/ablations.py", "outputs=pipeline", "hydra/launcher=slurm", grid, timeout=900)
    (sweep,) = (prepared / "logs" / "multirun" / "ablations").iterdir()
    job_ids = sorted(p.name for p in (sweep / ".submitit").iterdir() if re.fullmatch(r"\d+", p.name))
    assert len(job_ids) == 1, job_ids  # a sweep of one job: submitit submits it alone, not as an array
    assert "Name=ablations JobState=COMPLETED" in completion(slurm, rf"^JobId={job_ids[0]} ")
    print(f"SLURM job ids: {job_ids}")
    table = pd.read_csv(prepared / "reports" / "ablations.csv")  # one job: no param varies, none is kept
    assert list(table["status"]) == ["FINISHED"] and "val/dtw_mt_from_nn" in table

    run_in(prepared, "dvc", "commit", "-f", "ablations")
    assert "up to date" in run_in(prepared, "dvc", "status", "ablations").stdout
    lock = yaml.safe_load((prepared / "dvc.lock").read_text())["stages"]["ablations"]
    recorded = {o["path"]: o["md5"] for o in lock["outs"]}
    for path in ("reports/ablations.csv", "reports/metrics/ablations.json", "reports/runs/ablations.json"):
        assert recorded[path] == hashlib.md5((prepared / path).read_bytes()).hexdigest(), path
    assert "Stage 'ablations' didn't change, skipping" in run_in(prepared, "dvc", "repro", "ablations").stdout
    parents, _ = sweep_runs(f"sqlite:///{prepared}/mlflow.db")
    record = json.loads((prepared / "reports" / "runs" / "ablations.json").read_text())
    assert record["run_id"] == parents[0].info.run_id  # what the report cites for the committed outputs


def test_submitits_local_executor_runs_each_job_in_a_process_of_its_own(prepared):
    """hydra/launcher=submitit_local (the plugin's own config): the cluster's code path (pickled
    jobs, a log folder per job) without a cluster."""
    run_in(
        prepared,
        *("python", "src/train_decoder.py", "-m", "dropout=0,0.2", "train_decoder.variants=[full]"),
        "hydra/launcher=submitit_local",
        timeout=900,
    )
    (sweep,) = (prepared / "logs" / "multirun" / "train_decoder").iterdir()
    logs = sorted((sweep / ".submitit").rglob("*_log.out"))
    assert len(logs) == 2, logs
    pids = {re.search(r"JobEnvironment\(job_id=(\d+)", p.read_text()).group(1) for p in logs}
    assert len(pids) == 2  # two processes
    parents, runs = sweep_runs(f"sqlite:///{prepared}/mlflow.db")
    children = [r for r in runs if r.data.tags.get("stage") == "train_decoder"]
    assert len(parents) == 1 and sorted(float(r.data.params["dropout"]) for r in children) == [0.0, 0.2]
    assert all(r.info.status == "FINISHED" for r in [*parents, *children])
    assert len(pd.read_csv(sweep / "summary.csv")) == 2


SWEEP_FLAGS = ("train_decoder.variants=[full]", "hydra/launcher=slurm")


def test_a_job_that_fails_ends_the_sweep_failed_naming_it_and_the_others_results_are_kept(prepared, slurm, monkeypatch):
    """One job's training diverges (lr 1e30): the other job still runs and finishes, the sweep exits
    1 naming the failed job and its SLURM job, the parent run ends FAILED with it named, and the
    summary keeps both rows."""
    monkeypatch.setenv("SLURM_CONF", str(slurm))
    cmd = ("python", "src/train_decoder.py", "-m", "train_decoder.lr=0.001,1e30", *SWEEP_FLAGS)
    proc = run_in(prepared, *cmd, timeout=900, check=False)
    assert proc.returncode == 1, proc.stderr[-2000:]
    assert "Traceback" not in proc.stderr, proc.stderr[-3000:]
    assert "Error executing job with overrides: ['train_decoder.lr=1e+30'" in proc.stderr
    assert "training diverged at epoch 1" in proc.stderr, proc.stderr[-2000:]
    (sweep,) = (prepared / "logs" / "multirun" / "train_decoder").iterdir()
    last = proc.stderr.strip().splitlines()[-1]
    assert last.startswith(f"error: sweep {sweep}: 1 of 2 jobs finished; not finished: train_decoder.lr=1e+30"), last
    assert "FAILED (SLURM job " in last and "ended FAILED" in last, last
    parents, children = sweep_runs(f"sqlite:///{prepared}/mlflow.db")
    jobs = {r.data.params["train_decoder.lr"]: r for r in children if r.data.tags.get("stage") == "train_decoder"}
    assert [parents[0].info.status, jobs["0.001"].info.status, jobs["1e+30"].info.status] == [
        "FAILED",
        "FINISHED",
        "FAILED",
    ]
    named = parents[0].data.tags["unfinished_jobs"]
    assert (
        named.startswith("train_decoder.lr=1e+30")
        and f"FAILED (SLURM job {jobs['1e+30'].data.tags['slurm_job_id']})" in named
    )
    assert "val/loss" in jobs["0.001"].data.metrics  # the finished job's results are kept
    assert sorted(pd.read_csv(sweep / "summary.csv")["status"]) == ["FAILED", "FINISHED"]


def test_a_job_cancelled_with_scancel_is_reported_killed_and_the_resubmitted_sweep_resumes_it(
    prepared, slurm, monkeypatch
):
    """scancel of a training job mid-way: its run ends KILLED, the sweep exits 1 naming it, the job
    that finished is kept. The same sweep submitted again resumes the killed job's run from its last
    checkpoint (the same MLflow run, now a child of the new sweep's parent) instead of starting over."""
    monkeypatch.setenv("SLURM_CONF", str(slurm))
    flags = ("train_decoder.batch_size=1", "train_decoder.patience=0", *SWEEP_FLAGS)  # 60 epochs of ~0.5 s
    cmd = ("python", "src/train_decoder.py", "-m", "train_decoder.epochs=2,60", *flags)
    sweep = subprocess.Popen(
        cmd, cwd=prepared, env=project_env(prepared), stdout=subprocess.PIPE, stderr=subprocess.PIPE
    )
    try:
        # the long job past its first checkpoint: its stage is running, so SIGTERM reaches the stage
        # (before the stage starts, submitit ignores SIGTERM)
        deadline, client = time.monotonic() + 600, MlflowClient(f"sqlite:///{prepared}/mlflow.db")

        def long_job_checkpointed() -> bool:
            for d in (prepared / "logs" / "checkpoints").glob("train_decoder-*"):
                if (d / "full.pt").exists() and (d / "mlflow_run_id").exists():
                    run = client.get_run((d / "mlflow_run_id").read_text().strip())
                    if run.data.params.get("train_decoder.epochs") == "60":
                        return True
            return False

        while not long_job_checkpointed():
            assert time.monotonic() < deadline and sweep.poll() is None, "the long job never checkpointed"
            time.sleep(0.2)
        folder = prepared / "logs" / "multirun" / "train_decoder"
        (long_job,) = [p.name for p in folder.glob("*/.submitit/*") if re.fullmatch(r"\d+_1", p.name)]
        subprocess.run(["scancel", long_job], check=True, env={**os.environ, "SLURM_CONF": str(slurm)})
        _, stderr = sweep.communicate(timeout=300)
    finally:
        if sweep.poll() is None:
            sweep.kill()
    assert sweep.returncode == 1
    assert "CANCELLED" in completion(slurm, rf"ArrayJobId={long_job.split('_')[0]} ArrayTaskId=1 ")
    last = stderr.decode().strip().splitlines()[-1]
    assert "1 of 2 jobs finished; not finished: " in last and f"KILLED (SLURM job {long_job})" in last, last
    parents, children = sweep_runs(f"sqlite:///{prepared}/mlflow.db")
    killed = next(r for r in children if r.data.params.get("train_decoder.epochs") == "60")
    assert killed.info.status == "KILLED" and parents[0].info.status == "FAILED"
    assert parents[0].data.tags["unfinished_jobs"].endswith(f"KILLED (SLURM job {long_job})")

    run_in(prepared, *cmd, timeout=900)  # the same sweep, submitted again
    client = MlflowClient(f"sqlite:///{prepared}/mlflow.db")
    resumed = client.get_run(killed.info.run_id)
    (second,) = [p for p in sweep_runs(f"sqlite:///{prepared}/mlflow.db")[0] if p.info.run_id != parents[0].info.run_id]
    assert resumed.info.status == "FINISHED" and resumed.data.tags["mlflow.parentRunId"] == second.info.run_id
    assert resumed.data.tags["slurm_job_id"] != long_job  # the job that resumed it
    (variant,) = client.search_runs(
        [killed.info.experiment_id], f"tags.mlflow.parentRunId = '{killed.info.run_id}'"
    )  # the job's variant (full): its training curve goes on where the checkpoint left it
    epochs = [m.step for m in client.get_metric_history(variant.info.run_id, "train/loss")]
    assert epochs == list(range(1, 61))  # every epoch once: none twice across the kill, none lost
    # the job that had finished is not trained again: its run is taken over by the new sweep
    jobs = [r for r in sweep_runs(f"sqlite:///{prepared}/mlflow.db")[1] if "sweep" in r.data.tags]
    (short,) = [r for r in jobs if r.data.params.get("train_decoder.epochs") == "2"]
    assert short.data.tags["mlflow.parentRunId"] == second.info.run_id and short.info.status == "FINISHED"
    assert short.data.tags["first_sweep"] == parents[0].data.tags["sweep"]
