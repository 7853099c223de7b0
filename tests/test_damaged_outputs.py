"""A damaged stage output (truncated, overwritten by hand) or a missing one is one line naming the
file and the stage to rerun, from every loader of another stage's output; a stage script given
one ends with that line on stderr and exit status 2, without a traceback."""

import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import torch

from trajsynth.data.contexts import POSE_COLUMNS, Contexts
from trajsynth.data.processed import ARRAY_KEYS, ProcessedDataset, save_npz
from trajsynth.errors import CheckpointError, DamagedStageOutputError, MissingStageOutputError, TrajsynthError
from trajsynth.io import read_csv, read_json, writer_of
from trajsynth.models.decoder import load_decoder
from trajsynth.models.encoder import load_encoder
from trajsynth.paths import ROOT
from trajsynth.training.checkpoint import load_checkpoint, save_checkpoint
from trajsynth.workflows.dtw import DTW_FILE, demonstrations_key, load_dtw_matrix

from .helpers.project import seed_store


def truncate(path: Path, keep: float) -> None:
    data = path.read_bytes()
    path.write_bytes(data[: int(len(data) * keep)])


def one_line_error(load, path: Path, stage: str, kind=DamagedStageOutputError) -> str:
    with pytest.raises(kind) as info:
        load()
    message = str(info.value)
    assert isinstance(info.value, TrajsynthError)  # what a stage turns into `error: ...` and exit status 2
    assert "\n" not in message and str(path) in message and f"the {stage} stage (dvc repro {stage})" in message
    return message


def tiny_processed() -> ProcessedDataset:
    rng = np.random.default_rng(0)
    pairs = pd.DataFrame({"object_id": [0, 1], "instruction": ["push", "pull"], "split": ["train", "test"]})
    demos = pd.DataFrame({"pair_id": [0, 0, 1], "split": ["train", "train", "test"]})
    return ProcessedDataset(
        pairs=pairs,
        demos=demos,
        pc_grid=rng.random((2, 8), dtype=np.float32),
        bow=rng.random((2, 5), dtype=np.float32),
        traj15=rng.random((3, 15, 10)),
        traj25=rng.random((3, 25, 10)),
        dec_inputs=rng.random((3, 25, 10), dtype=np.float32),
        norm_mean=np.zeros(7),
        norm_std=np.ones(7),
        meta={"source": "test"},
    )


@pytest.mark.parametrize("keep", [0.0, 0.5])
@pytest.mark.parametrize("name", ["arrays.npz", "pairs.parquet", "demos.parquet", "meta.json"])
def test_a_truncated_processed_file_names_itself_and_preprocess(tmp_path, name, keep):
    tiny_processed().save(tmp_path / "processed")
    assert ProcessedDataset.load(tmp_path / "processed").traj25.shape == (3, 25, 10)  # intact, it loads
    path = tmp_path / "processed" / name
    truncate(path, keep)
    message = one_line_error(lambda: ProcessedDataset.load(tmp_path / "processed"), path, "preprocess")
    assert message.startswith(f"{path} is damaged (")


def test_an_array_missing_from_the_npz_is_damage(tmp_path):
    ds = tiny_processed()
    ds.save(tmp_path / "processed")
    path = tmp_path / "processed" / "arrays.npz"
    save_npz(path, {k: getattr(ds, k) for k in ARRAY_KEYS if k != "bow"})
    message = one_line_error(lambda: ProcessedDataset.load(tmp_path / "processed"), path, "preprocess")
    assert "no array bow" in message


def test_a_missing_processed_dataset_names_preprocess(tmp_path):
    path = tmp_path / "processed" / "arrays.npz"
    message = one_line_error(
        lambda: ProcessedDataset.load(tmp_path / "processed"), path, "preprocess", kind=MissingStageOutputError
    )
    assert message == f"{path} is missing: run the preprocess stage (dvc repro preprocess)"


def tiny_contexts() -> Contexts:
    """Contexts as export_contexts writes them: 2 pairs with 2-dimensional embeddings, 3 demos."""
    pairs = pd.DataFrame(
        {"pair_id": [0, 1], "split": ["train", "test"], "expert_demo_id": [0, 2], "nn_demo_id": [1, 0]}
    )
    pairs[["e0", "e1"]] = [[0.1, 0.2], [0.3, 0.4]]
    demos = pd.DataFrame({"pair_id": [0, 0, 1], "split": ["train", "train", "test"]})
    demos[POSE_COLUMNS] = np.arange(21.0).reshape(3, 7)
    return Contexts(pairs, demos)


@pytest.mark.parametrize("name", ["pairs.parquet", "demos.parquet"])
def test_truncated_contexts_name_export_contexts(tmp_path, name):
    tiny_contexts().save(tmp_path / "contexts")
    assert Contexts.load(tmp_path / "contexts").pair_embedding.shape == (2, 2)  # intact, it loads
    truncate(tmp_path / "contexts" / name, 0.5)
    one_line_error(lambda: Contexts.load(tmp_path / "contexts"), tmp_path / "contexts" / name, "export_contexts")


def test_a_truncated_missing_or_stale_dtw_matrix_names_dtw_matrix(tmp_path):
    traj15 = tiny_processed().traj15
    path = tmp_path / "dtw" / DTW_FILE
    path.parent.mkdir()
    save_npz(path, {"dtw": np.zeros((3, 3)), "key": np.array(demonstrations_key(traj15))})
    assert load_dtw_matrix(path, traj15).shape == (3, 3)  # intact and of these demonstrations, it loads
    stale = one_line_error(lambda: load_dtw_matrix(path, traj15[:2]), path, "dtw_matrix")
    assert "other demonstrations" in stale
    truncate(path, 0.5)
    one_line_error(lambda: load_dtw_matrix(path, traj15), path, "dtw_matrix")
    path.unlink()
    one_line_error(lambda: load_dtw_matrix(path, traj15), path, "dtw_matrix", kind=MissingStageOutputError)


@pytest.mark.parametrize("load, stage", [(load_encoder, "train_encoder"), (load_decoder, "train_decoder")])
def test_a_truncated_or_foreign_model_names_its_stage(tmp_path, load, stage):
    path = tmp_path / "model.pt"
    torch.save({"config": {"hidden_size": 4}, "state_dict": {"w": torch.zeros(64)}}, path)
    truncate(path, 0.5)
    assert "BadZipFile" in one_line_error(lambda: load(path), path, stage)  # its zip directory is gone
    torch.save({"weights": torch.zeros(2)}, path)  # a file of some other program
    assert "no entry config, state_dict" in one_line_error(lambda: load(path), path, stage)


def test_report_readers_name_the_file(tmp_path):
    (tmp_path / "m.json").write_text('{"nn/dtw_mt": 1.5, "chan')
    (tmp_path / "t.csv").write_text("")
    assert "JSONDecodeError" in one_line_error(
        lambda: read_json(tmp_path / "m.json", "train_encoder"), tmp_path / "m.json", "train_encoder"
    )
    assert "EmptyDataError" in one_line_error(
        lambda: read_csv(tmp_path / "t.csv", "headline"), tmp_path / "t.csv", "headline"
    )


def test_a_truncated_checkpoint_is_one_line_saying_what_to_do(tmp_path):
    path = tmp_path / "ckpt.pt"
    model = torch.nn.Linear(3, 2)
    save_checkpoint(path, model=model, epoch=1)
    truncate(path, 0.5)
    with pytest.raises(CheckpointError) as info:
        load_checkpoint(path, model=model)
    message = str(info.value)
    assert isinstance(info.value, TrajsynthError) and "\n" not in message
    assert message.startswith(f"{path}: not a readable checkpoint (") and message.endswith(
        "delete it to start the run afresh"
    )


# --------------------------------------------------------------------------- which stage, which pipeline


def test_the_stage_named_is_the_one_whose_outs_hold_the_file():
    assert writer_of(ROOT / "data" / "processed" / "arrays.npz") == (ROOT, "dvc.yaml", "preprocess")
    assert writer_of(ROOT / "data" / "real" / "processed" / "arrays.npz") == (
        ROOT,
        "pipelines/real/dvc.yaml",
        "preprocess",
    )
    assert writer_of(ROOT / "models" / "bundle" / "decoder.pt") == (ROOT, "dvc.yaml", "package")
    assert writer_of(ROOT / "src" / "preprocess.py") is None  # no stage writes it


def test_in_a_project_the_message_has_the_project_path_and_pipeline(tmp_path):
    (tmp_path / "dvc.yaml").write_text("stages:\n  make:\n    cmd: make\n    outs:\n      - out\n")
    (tmp_path / "pipelines" / "real").mkdir(parents=True)
    (tmp_path / "pipelines" / "real" / "dvc.yaml").write_text(
        "stages:\n  make_real:\n    wdir: ../..\n    cmd: make\n"
        "    metrics:\n      - real/m.json:\n          cache: false\n"
    )
    for rel in ("out/a/m.json", "real/m.json"):
        (tmp_path / rel).parent.mkdir(parents=True, exist_ok=True)
        (tmp_path / rel).write_text("{")
    with pytest.raises(DamagedStageOutputError) as info:
        read_json(tmp_path / "out" / "a" / "m.json", "some_other_stage")
    assert str(info.value).startswith("out/a/m.json is damaged (JSONDecodeError: ")
    assert str(info.value).endswith("): rerun the make stage (dvc repro make)")
    with pytest.raises(DamagedStageOutputError) as info:
        read_json(tmp_path / "real" / "m.json")
    assert str(info.value).endswith("rerun the make_real stage (dvc repro pipelines/real/dvc.yaml:make_real)")


# --------------------------------------------------------------------------- a stage script


@pytest.mark.integration
def test_a_stage_given_a_truncated_arrays_npz_ends_with_one_line(tmp_path, store_template):
    seed_store(tmp_path, store_template)
    shutil.copy2(ROOT / "dvc.yaml", tmp_path / "dvc.yaml")  # the project's own stages, as in a clone
    tiny_processed().save(tmp_path / "data" / "processed")
    truncate(tmp_path / "data" / "processed" / "arrays.npz", 0.5)
    env = {k: v for k, v in os.environ.items() if k != "MLFLOW_TRACKING_URI"}
    proc = subprocess.run(
        [sys.executable, str(ROOT / "src" / "train_encoder.py"), f"paths.root={tmp_path}"],
        cwd=tmp_path,
        capture_output=True,
        text=True,
        env=env,
        timeout=300,
    )
    lines = [line for line in proc.stderr.splitlines() if line.strip()]
    assert proc.returncode == 2, proc.stderr[-3000:]
    assert "Traceback" not in proc.stderr and "Set the environment variable HYDRA_FULL_ERROR" not in proc.stderr
    assert lines[-1] == (
        "error: data/processed/arrays.npz is damaged (BadZipFile: File is not a zip file): "
        "rerun the preprocess stage (dvc repro preprocess)"
    ), proc.stderr[-3000:]
    assert read_json(tmp_path / "data" / "processed" / "meta.json", seal=True) == {"source": "test"}
