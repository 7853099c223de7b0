"""Reliability promises (docs/reproducibility.md "Guarantees"): same inputs give the same outputs, a killed
stage resumes into the same MLflow run, parallel sweeps lose nothing, an unreachable tracking
server fails fast, and a killed `dvc repro` leaves no half-written output."""

import json
import os
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import torch
from mlflow.tracking import MlflowClient

from trajsynth.data.processed import ProcessedDataset

from .helpers.project import clone, project_env, run_in, seed_store

pytestmark = pytest.mark.integration  # stage scripts, `dvc repro` and killed processes in tiny projects


def _runs(root: Path, stage: str):
    client = MlflowClient(f"sqlite:///{root}/mlflow.db")
    exp = client.get_experiment_by_name("trajsynth")
    return client, client.search_runs([exp.experiment_id], f"tags.stage = '{stage}'")


# --------------------------------------------------------------------------- same inputs, same outputs


def _snapshot(root: Path) -> dict[str, bytes]:
    files = [
        *sorted((root / "data" / "processed").glob("*")),
        *sorted((root / "reports" / "metrics").glob("*.json")),
        root / "data" / "dtw" / "dtw_mt.npz",
    ]
    return {str(p.relative_to(root)): p.read_bytes() for p in files}


def test_dvc_repro_twice_gives_identical_metrics_and_processed_data(prepared):
    project = prepared
    weights = lambda: torch.load(project / "models" / "encoder" / "encoder.pt", weights_only=True)["state_dict"]  # noqa: E731
    first, first_weights = _snapshot(project), weights()
    run_in(project, "dvc", "repro", "-f", "train_encoder")
    second, second_weights = _snapshot(project), weights()
    assert first.keys() == second.keys() and len(first) >= 7
    different = [k for k in first if first[k] != second[k]]
    assert not different, different
    # the model file's bytes differ (torch.save writes a random serialization id); its weights do not
    assert first_weights.keys() == second_weights.keys()
    assert all(torch.equal(first_weights[k], second_weights[k]) for k in first_weights)


def test_changing_the_seed_changes_the_results(tiny_cfg, tmp_path):
    from trajsynth.config import validate
    from trajsynth.data.sources import acquire, process, settings

    out = {}
    for seed in (0, 1):
        c = validate(tiny_cfg("preprocess", f"seed={seed}"))
        acquire(c.data, c.seed, tmp_path / f"raw{seed}")
        out[seed] = process(c.data, tmp_path / f"raw{seed}", settings(c.preprocess, c.data, c.seed))
    assert not np.array_equal(out[0].traj25, out[1].traj25)  # data generation
    assert not np.array_equal(out[0].pc_grid, out[1].pc_grid)


# --------------------------------------------------------------------------- a crash loses nothing


def _start(root: Path, *args: str) -> subprocess.Popen:
    return subprocess.Popen(
        [sys.executable, *args],
        cwd=root,
        env=project_env(root),
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        start_new_session=True,
    )


def _kill_when(proc: subprocess.Popen, ready, timeout: float = 240) -> None:
    deadline = time.monotonic() + timeout
    while not ready():
        if proc.poll() is not None:
            pytest.fail("the stage finished before it could be killed; make it longer")
        if time.monotonic() > deadline:
            pytest.fail("no checkpoint appeared")
        time.sleep(0.05)
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait()


def _checkpoint_epoch(root: Path, stage: str, name: str) -> int:
    import torch

    for path in (root / "logs" / "checkpoints").glob(f"{stage}-*/{name}"):
        try:
            return int(torch.load(path, weights_only=True)["epoch"])
        except Exception:
            return 0
    return 0


def _logged_past_checkpoint(root: Path, stage: str, checkpoint: str, metric: str, at: int, before: set) -> bool:
    """The stage's new run has logged ``metric`` at a step after its last checkpoint (at ``at`` or
    later), the checkpoint unchanged meanwhile: killed now, the resumed run repeats those steps."""
    epoch = _checkpoint_epoch(root, stage, checkpoint)
    if epoch < at:
        return False
    try:
        client, runs = _runs(root, stage)
        steps = [
            m.step
            for r in runs
            if r.info.run_id not in before
            for m in client.get_metric_history(r.info.run_id, metric)
        ]
    except Exception:  # the store is being written to: ask again
        return False
    return max(steps, default=-1) > epoch == _checkpoint_epoch(root, stage, checkpoint)


@pytest.mark.parametrize(
    "stage, args, checkpoint, at, metric",
    [
        (
            "train_encoder",
            [
                "outputs=pipeline",
                "train_encoder.iterations=600",
                # evaluations between checkpoints, as the defaults (500, 1000): the ones after the last
                # checkpoint are repeated on resume and must not be logged twice
                "train_encoder.checkpoint_every=100",
                "train_encoder.eval_every=30",
            ],
            "encoder.pt",
            200,
            "test/constraints_satisfied",
        ),
        (
            "train_decoder",
            [
                "outputs=pipeline",
                "train_decoder.epochs=6",
                "train_decoder.variants=[full]",
                "train_decoder.n_samples=1",
            ],
            "full.pt",
            2,
            "test/loss",  # in the stage run's child for variant full
        ),
    ],
)
def test_sigkill_midway_then_resume_matches_an_uninterrupted_run(
    tmp_path, prepared_project, stage, args, checkpoint, at, metric
):
    roots = {name: clone(prepared_project, tmp_path / name) for name in ("straight", "killed")}
    before = {r.info.run_id for r in _runs(prepared_project, stage)[1]}
    new_runs = lambda root: [r for r in _runs(root, stage)[1] if r.info.run_id not in before]  # noqa: E731
    run_in(roots["straight"], "python", f"src/{stage}.py", *args)
    killed = roots["killed"]
    proc = _start(killed, f"src/{stage}.py", *args)
    if stage == "train_encoder":  # the decoder logs into a child run, and checkpoints right after it
        _kill_when(proc, lambda: _logged_past_checkpoint(killed, stage, checkpoint, metric, at, before))
    else:
        _kill_when(proc, lambda: _checkpoint_epoch(killed, stage, checkpoint) >= at)
    runs = new_runs(killed)
    assert len(runs) == 1 and runs[0].info.status == "RUNNING"  # killed: never closed
    first_id = runs[0].info.run_id
    run_in(killed, "python", f"src/{stage}.py", *args)
    runs = new_runs(killed)
    assert [r.info.run_id for r in runs] == [first_id]  # resumed into the same run
    assert runs[0].info.status == "FINISHED"
    (straight,) = new_runs(roots["straight"])
    clients = {k: MlflowClient(f"sqlite:///{roots[k]}/mlflow.db") for k in roots}

    def series_run(k: str, run) -> str:  # the decoder's curves are in its variant's child run
        if stage != "train_decoder":
            return run.info.run_id
        exp = run.info.experiment_id
        (child,) = clients[k].search_runs([exp], f"tags.mlflow.parentRunId = '{run.info.run_id}'")
        assert child.data.tags["variant"] == "full" and child.info.status == "FINISHED"
        return child.info.run_id

    history = {  # every point as logged, in step order (a step logged twice shows twice)
        k: [
            (m.step, m.value)
            for m in sorted(
                clients[k].get_metric_history(series_run(k, r), metric), key=lambda m: (m.step, m.timestamp)
            )
        ]
        for k, r in (("straight", straight), ("killed", runs[0]))
    }
    assert len(history["straight"]) == len({s for s, _ in history["straight"]}) > 2
    assert history["killed"] == history["straight"]  # point for point: no step twice, every value to the bit
    final = {k: h[-1][1] for k, h in history.items()}
    report = {"encoder": "encoder.json", "decoder": "decoder.json"}[stage.split("_")[1]]
    a = json.loads((roots["straight"] / "reports" / "metrics" / report).read_text())
    b = json.loads((killed / "reports" / "metrics" / report).read_text())
    assert a == b
    print(f"{stage}: killed at checkpoint >= {at}, resumed into run {first_id}; final {metric} = {final['killed']}")


def test_killed_dvc_repro_leaves_no_half_written_output(project):
    proc = subprocess.Popen(
        ["dvc", "repro", "train_encoder"],
        cwd=project,
        env=project_env(project),
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        start_new_session=True,
    )
    _kill_when(
        proc,
        lambda: (project / "data" / "processed").exists() or any((project / "data").glob(".processed.*")),
        timeout=180,
    )
    # whatever exists under its final name is complete
    if (project / "data" / "processed").exists():
        ProcessedDataset.load(project / "data" / "processed")
    for p in (project / "reports" / "metrics").glob("*.json"):
        json.loads(p.read_text())
    out = run_in(project, "dvc", "repro", "train_encoder").stdout
    assert "Running stage 'train_encoder'" in out
    status = run_in(project, "dvc", "status", "train_encoder").stdout  # the stage and everything upstream
    assert "up to date" in status, status
    ProcessedDataset.load(project / "data" / "processed")
    assert (project / "models" / "encoder" / "encoder.pt").exists()
    leftovers = [p for p in project.rglob(".*.tmp")]
    assert not leftovers, leftovers


# --------------------------------------------------------------------------- parallel sweeps


def test_four_parallel_jobs_record_every_run_and_point(prepared):
    project = prepared
    steps = 150
    run_in(
        project,
        "python",
        "src/train_encoder.py",
        "-m",
        "seed=0,1,2,3",
        "hydra/launcher=joblib",
        "hydra.launcher.n_jobs=4",
        f"train_encoder.iterations={steps}",
        "train_encoder.eval_every=1",
        "train_encoder.checkpoint_every=1000",
        timeout=900,
    )
    client, runs = _runs(project, "train_encoder")
    children = [r for r in runs if "mlflow.parentRunId" in r.data.tags]
    parents = [r for r in runs if r.data.tags.get("sweep_parent") == "true"]
    assert len(children) == 4 and {r.data.params["seed"] for r in children} == {"0", "1", "2", "3"}
    assert all(r.info.status == "FINISHED" for r in runs)  # no run left RUNNING
    assert len(parents) == 1 and {r.data.tags["mlflow.parentRunId"] for r in children} == {parents[0].info.run_id}
    keys = ["train/loss", "train/constraints_satisfied", "test/loss", "test/constraints_satisfied"]
    counts = {}
    for r in children:
        for k in keys:
            points = client.get_metric_history(r.info.run_id, k)
            # an evaluation before training (step 0), then one after every step
            assert sorted(p.step for p in points) == list(range(steps + 1)), (r.data.params["seed"], k)
        counts[r.data.params["seed"]] = sum(len(client.get_metric_history(r.info.run_id, k)) for k in keys)
    assert all(n == (steps + 1) * len(keys) for n in counts.values()), counts
    print(f"points recorded per job: {counts}")


# --------------------------------------------------------------------------- the tracking store is down


def _silent_server():
    """A socket that accepts connections and never answers."""
    s = socket.socket()
    s.bind(("127.0.0.1", 0))
    s.listen(16)
    return s, f"http://127.0.0.1:{s.getsockname()[1]}"


@pytest.mark.parametrize("kind", ["silent", "closed"])
def test_unreachable_tracking_server_fails_fast_with_one_line(tmp_path, kind):
    from trajsynth.paths import ROOT

    sock, uri = _silent_server()
    if kind == "closed":
        sock.close()
    try:
        env = {**os.environ, "MLFLOW_TRACKING_URI": uri}
        start = time.perf_counter()
        proc = subprocess.run(
            [sys.executable, str(ROOT / "src" / "preprocess.py"), f"paths.root={tmp_path}"],
            capture_output=True,
            text=True,
            env=env,
            timeout=60,
        )
        elapsed = time.perf_counter() - start
    finally:
        sock.close()
    assert proc.returncode == 2
    lines = [line for line in proc.stderr.splitlines() if line.strip()]
    assert len(lines) == 1 and uri in lines[0] and "Traceback" not in proc.stderr, proc.stderr
    assert elapsed < 15, elapsed
    assert not (tmp_path / "data").exists()
    print(f"{kind} server: failed in {elapsed:.1f}s: {lines[0]}")


def test_fallback_local_records_locally_and_says_where(tmp_path, store_template):
    from trajsynth.paths import ROOT

    seed_store(tmp_path, store_template)
    sock, uri = _silent_server()
    sock.close()
    env = {**os.environ, "MLFLOW_TRACKING_URI": uri}
    proc = subprocess.run(
        [
            sys.executable,
            str(ROOT / "src" / "download.py"),
            "profile=tiny",
            f"paths.root={tmp_path}",
            "tracking.fallback_local=true",
        ],
        capture_output=True,
        text=True,
        env=env,
        timeout=120,
    )
    assert proc.returncode == 0, proc.stderr
    # a log line (WARNING), on the console through Hydra's job logging
    assert (
        "[WARNING]" in proc.stdout and "recording locally" in proc.stdout and str(tmp_path / "mlflow.db") in proc.stdout
    )
    client = MlflowClient(f"sqlite:///{tmp_path}/mlflow.db")
    exp = client.get_experiment_by_name("trajsynth")
    assert len(client.search_runs([exp.experiment_id])) == 1
