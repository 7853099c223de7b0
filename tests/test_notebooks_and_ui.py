"""The notebooks execute against a tiny pipeline run; a real `mlflow server` on 127.0.0.1
serves that run's store, and its REST API shows every stage and the sweep's children."""

import json
import urllib.request

import nbformat
import pytest
from nbclient import NotebookClient

from trajsynth.paths import ROOT

from .helpers.mlflow_server import mlflow_server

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


def _post(base: str, endpoint: str, body: dict) -> dict:
    req = urllib.request.Request(
        f"{base}/api/2.0/mlflow/{endpoint}",
        data=json.dumps(body).encode(),
        headers={"Content-Type": "application/json"},
    )
    with urllib.request.urlopen(req, timeout=30) as r:
        return json.loads(r.read())


def test_mlflow_server_shows_every_stage_and_the_sweep_children(tiny_pipeline):
    with mlflow_server(f"sqlite:///{tiny_pipeline}/mlflow.db") as base:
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
