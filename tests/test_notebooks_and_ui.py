"""The notebooks execute against a tiny pipeline run; a real `mlflow server` on 127.0.0.1
serves that run's store, and its REST API shows every stage and the sweep's children."""

import json
import os
import signal
import socket
import subprocess
import sys
import time
import urllib.request
from pathlib import Path

import nbformat
import pytest
from nbclient import NotebookClient

from trajsynth.paths import ROOT

NOTEBOOKS = sorted((ROOT / "notebooks").glob("*.ipynb"))


def test_notebooks_are_numbered_and_committed_without_outputs():
    assert [p.name[:4] for p in NOTEBOOKS] == ["1.0-", "2.0-"]
    for path in NOTEBOOKS:
        nb = nbformat.read(path, as_version=4)
        assert all(not c.get("outputs") and not c.get("execution_count") for c in nb.cells if c.cell_type == "code"), (
            path
        )
        assert any("trajsynth" in c.source for c in nb.cells), path


@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: p.name)
def test_notebook_executes(tiny_pipeline, path, monkeypatch):
    monkeypatch.setenv("TRAJSYNTH_ROOT", str(tiny_pipeline))
    monkeypatch.delenv("MLFLOW_TRACKING_URI", raising=False)
    nb = nbformat.read(path, as_version=4)
    NotebookClient(
        nb, timeout=300, kernel_name="python3", resources={"metadata": {"path": str(tiny_pipeline)}}
    ).execute()
    errors = [o for c in nb.cells for o in c.get("outputs", []) if o.get("output_type") == "error"]
    assert not errors


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _post(base: str, endpoint: str, body: dict) -> dict:
    req = urllib.request.Request(
        f"{base}/api/2.0/mlflow/{endpoint}",
        data=json.dumps(body).encode(),
        headers={"Content-Type": "application/json"},
    )
    with urllib.request.urlopen(req, timeout=30) as r:
        return json.loads(r.read())


def test_mlflow_server_shows_every_stage_and_the_sweep_children(tiny_pipeline):
    port = _free_port()
    env = {**os.environ, "MLFLOW_SERVER_ENABLE_JOB_EXECUTION": "false"}
    server = subprocess.Popen(
        [
            str(Path(sys.executable).parent / "mlflow"),
            "server",
            "--backend-store-uri",
            f"sqlite:///{tiny_pipeline}/mlflow.db",
            "--host",
            "127.0.0.1",
            "--port",
            str(port),
            "--workers",
            "1",
        ],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        env=env,
        start_new_session=True,
    )
    base = f"http://127.0.0.1:{port}"
    try:
        deadline = time.monotonic() + 90
        while True:
            try:
                with urllib.request.urlopen(f"{base}/health", timeout=2) as r:
                    if r.status == 200:
                        break
            except OSError:
                if time.monotonic() > deadline or server.poll() is not None:
                    pytest.fail("mlflow server did not come up")
                time.sleep(0.5)
        exp = _post(base, "experiments/search", {"max_results": 10})["experiments"]
        exp_id = next(e["experiment_id"] for e in exp if e["name"] == "trajsynth")
        runs = _post(base, "runs/search", {"experiment_ids": [exp_id], "max_results": 1000})["runs"]
        tags = [{t["key"]: t["value"] for t in r["data"].get("tags", [])} for r in runs]
        stages = {t["stage"] for t in tags if "mlflow.parentRunId" not in t}
        assert stages >= {
            "download",
            "preprocess",
            "train_encoder",
            "export_contexts",
            "tsne",
            "train_decoder",
            "ablations",
            "report",
        }
        for r, t in zip(runs, tags):
            if t.get("stage") in ("preprocess", "train_encoder", "train_decoder"):
                assert r["data"].get("metrics"), t["stage"]
        parent = next(r["info"]["run_id"] for r, t in zip(runs, tags) if t.get("sweep_parent") == "true")
        children = [t for t in tags if t.get("mlflow.parentRunId") == parent]
        assert len(children) == len(list((tiny_pipeline / "conf" / "ablation").glob("*.yaml")))
    finally:
        os.killpg(server.pid, signal.SIGTERM)  # the server and its worker processes
        try:
            server.wait(timeout=30)
        except subprocess.TimeoutExpired:
            os.killpg(server.pid, signal.SIGKILL)
