"""Damaged but readable stage outputs are refused at their readers, in one line naming the file:
flipped bytes inside a tensor (torch's reader skips the zip's CRC-32), a column dropped from a
parquet table by hand, NaN in an npz, arrays of the wrong shape, a bundle.json without a key or
changed since it was written, a decoder that does not fit its encoder."""

from __future__ import annotations

import dataclasses
import json
import shutil
import zipfile
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import torch

from tests.helpers.bundle import tiny_bundle
from trajsynth.data.contexts import POSE_COLUMNS, Contexts
from trajsynth.data.processed import ARRAY_KEYS, ProcessedDataset, save_npz
from trajsynth.errors import DamagedStageOutputError, TrajsynthError
from trajsynth.generation.bundle import LIBRARY_KEYS, ModelBundle, ModelLoadError
from trajsynth.io import COLUMNS_ATTR, load_torch, read_parquet
from trajsynth.models.decoder import TrajectoryDecoder

from .test_damaged_outputs import tiny_contexts, tiny_processed


def one_line(info, path: Path) -> str:
    message = str(info.value)
    assert isinstance(info.value, TrajsynthError) and "\n" not in message and str(path) in message, message
    return message


# --------------------------------------------------------------------------- torch files


def test_bytes_flipped_inside_a_tensor_are_refused(tmp_path):
    path = tmp_path / "model.pt"
    weights = torch.arange(256, dtype=torch.float32)
    torch.save({"config": {}, "state_dict": {"w": weights}}, path)
    data = bytearray(path.read_bytes())
    at = data.find(weights[100:102].numpy().tobytes())  # inside the tensor's bytes
    data[at : at + 8] = bytes(b ^ 0xFF for b in data[at : at + 8])
    path.write_bytes(bytes(data))
    assert not torch.equal(torch.load(path, weights_only=True)["state_dict"]["w"], weights)  # torch reads it
    with pytest.raises(DamagedStageOutputError) as info:
        load_torch(path, keys=("config", "state_dict"), stage="train_decoder")
    assert "bad CRC-32 of entry" in one_line(info, path)


def test_a_zip_entry_torch_would_not_write_is_refused_before_it_is_read(tmp_path):
    path = tmp_path / "model.pt"
    torch.save({"w": torch.zeros(4)}, path)
    with zipfile.ZipFile(path) as src, zipfile.ZipFile(tmp_path / "packed.pt", "w", zipfile.ZIP_DEFLATED) as dst:
        for info in src.infolist():
            dst.writestr(info.filename, src.read(info))  # the same entries, deflated
    with pytest.raises(DamagedStageOutputError) as info:
        load_torch(tmp_path / "packed.pt", stage="train_decoder")
    assert "is compressed, which torch.save never does" in one_line(info, tmp_path / "packed.pt")


def test_nan_weights_are_refused(tmp_path):
    path = tmp_path / "model.pt"
    torch.save({"config": {}, "state_dict": {"layer.w": torch.tensor([1.0, float("nan")])}}, path)
    with pytest.raises(DamagedStageOutputError) as info:
        load_torch(path, keys=("config", "state_dict"), stage="train_decoder")
    assert "tensor state_dict.layer.w holds NaN or inf" in one_line(info, path)


# --------------------------------------------------------------------------- npz and parquet


def test_numpy_checks_the_crc_of_an_npz_entry(tmp_path):
    """np.load verifies each entry's CRC-32 as it reads it to its end: no extra check needed."""
    path = tmp_path / "a.npz"
    values = np.arange(512, dtype=np.float64)
    save_npz(path, {"x": values})
    data = bytearray(path.read_bytes())
    data[data.find(values[300:301].tobytes()) + 3] ^= 0x10
    path.write_bytes(bytes(data))
    with np.load(path) as z, pytest.raises(zipfile.BadZipFile, match="Bad CRC-32"):
        z["x"]


def test_nan_or_a_wrong_shape_in_the_processed_arrays_is_refused(tmp_path):
    ds = tiny_processed()
    ds.traj25[1, 3, 4] = np.nan
    ds.save(tmp_path / "nan")
    with pytest.raises(DamagedStageOutputError) as info:
        ProcessedDataset.load(tmp_path / "nan")
    assert "array traj25 holds NaN or inf" in one_line(info, tmp_path / "nan" / "arrays.npz")
    ds = tiny_processed()
    ds.save(tmp_path / "shape")
    save_npz(
        tmp_path / "shape" / "arrays.npz", {k: getattr(ds, k)[:1] if k == "bow" else getattr(ds, k) for k in ARRAY_KEYS}
    )
    with pytest.raises(DamagedStageOutputError) as info:
        ProcessedDataset.load(tmp_path / "shape")
    assert "array bow has shape (1, 5), expected (2, '*') (2 pairs, 3 demos)" in one_line(
        info, tmp_path / "shape" / "arrays.npz"
    )


def test_an_embedding_column_dropped_by_hand_is_refused(tmp_path):
    tiny_contexts().save(tmp_path / "contexts")
    path = tmp_path / "contexts" / "pairs.parquet"
    pd.read_parquet(path).drop(columns=["e1"]).to_parquet(path, index=False)  # a copy made by hand
    with pytest.raises(DamagedStageOutputError) as info:
        Contexts.load(tmp_path / "contexts")
    assert "columns differ from those written (missing ['e1'], added none)" in one_line(info, path)


def test_contexts_without_their_column_list_are_still_checked(tmp_path):
    """A file written before the column list (or rewritten without ``attrs``): the columns the
    later stages read, embeddings e0 .. e{M-1} and finite values are checked all the same."""
    ctx = tiny_contexts()
    ctx.save(tmp_path / "contexts")
    path = tmp_path / "contexts" / "pairs.parquet"
    ctx.pairs.drop(columns=["e0"]).to_parquet(path, index=False)
    with pytest.raises(DamagedStageOutputError) as info:
        Contexts.load(tmp_path / "contexts")
    assert "1 embedding columns ['e1'], expected e0 to e0" in one_line(info, path)
    ctx.pairs.assign(e1=[0.5, np.inf]).to_parquet(path, index=False)
    with pytest.raises(DamagedStageOutputError) as info:
        Contexts.load(tmp_path / "contexts")
    assert "array embedding holds NaN or inf" in one_line(info, path)
    ctx.demos.drop(columns=[POSE_COLUMNS[0]]).to_parquet(tmp_path / "contexts" / "demos.parquet", index=False)
    with pytest.raises(DamagedStageOutputError, match="no column px"):
        Contexts.load(tmp_path / "contexts")


def test_the_column_list_is_not_left_on_the_table_read(tmp_path):
    tiny_contexts().save(tmp_path / "c")
    assert pd.read_parquet(tmp_path / "c" / "pairs.parquet").attrs[COLUMNS_ATTR][-2:] == ["e0", "e1"]
    assert COLUMNS_ATTR not in read_parquet(tmp_path / "c" / "pairs.parquet").attrs


# --------------------------------------------------------------------------- the bundle


@pytest.fixture(scope="module")
def bundle_folder(tmp_path_factory) -> Path:
    root = tmp_path_factory.mktemp("bundle")
    bundle, _ = tiny_bundle(root / "raw")
    bundle.save(root / "bundle")
    return root / "bundle"


def _copy(folder: Path, tmp_path: Path) -> Path:
    return Path(shutil.copytree(folder, tmp_path / "b"))


def test_a_bundle_json_without_a_key_or_changed_by_hand_is_one_line(bundle_folder, tmp_path):
    folder = _copy(bundle_folder, tmp_path)
    path = folder / "bundle.json"
    meta = json.loads(path.read_text())
    path.write_text(json.dumps({**meta, "norm_std": [*meta["norm_std"][:6], 2.0]}))  # one number changed
    with pytest.raises(ModelLoadError) as info:
        ModelBundle.load(folder)
    assert "content does not match its sha256" in one_line(info, path)
    del meta["sha256"], meta["steps"]  # and without the seal, as bundles made before it
    path.write_text(json.dumps(meta))
    with pytest.raises(ModelLoadError) as info:
        ModelBundle.load(folder)
    assert "no key steps" in one_line(info, path)


def test_nan_in_the_bundle_library_is_refused(bundle_folder, tmp_path):
    folder = _copy(bundle_folder, tmp_path)
    with np.load(folder / "library.npz") as z:
        arrays = {k: z[k] for k in LIBRARY_KEYS}
    arrays["traj25"][0, 0, 3] = np.nan  # the fair start's first waypoint
    save_npz(folder / "library.npz", arrays)
    with pytest.raises(ModelLoadError) as info:
        ModelBundle.load(folder)
    assert "array traj25 holds NaN or inf" in one_line(info, folder / "library.npz")


def test_a_decoder_that_does_not_fit_the_encoder_is_refused(bundle_folder, tmp_path):
    folder = _copy(bundle_folder, tmp_path)
    bundle = ModelBundle.load(folder)
    width = bundle.generator.model.config.context_dim - 1  # trained on contexts with a column dropped
    narrow = TrajectoryDecoder(dataclasses.replace(bundle.generator.model.config, context_dim=width))
    torch.save({"config": dataclasses.asdict(narrow.config), "state_dict": narrow.state_dict()}, folder / "decoder.pt")
    with pytest.raises(ModelLoadError) as info:
        ModelBundle.load(folder)
    assert f"context of {width} numbers, but variant 'full'" in one_line(info, folder / "decoder.pt")


def test_meta_json_is_sealed_and_one_from_before_the_seal_still_loads(tmp_path):
    tiny_processed().save(tmp_path / "p")
    path = tmp_path / "p" / "meta.json"
    meta = json.loads(path.read_text())
    path.write_text(json.dumps({**meta, "source": "tset"}))  # a changed value
    with pytest.raises(DamagedStageOutputError) as info:
        ProcessedDataset.load(tmp_path / "p")
    assert "content does not match its sha256" in one_line(info, path)
    seal = meta.pop("sha256")
    path.write_text(json.dumps({**meta, "sha265": seal}))  # the seal's own name damaged
    with pytest.raises(DamagedStageOutputError, match="a digest under key 'sha265'"):
        ProcessedDataset.load(tmp_path / "p")
    path.write_text(json.dumps(meta))  # as preprocess wrote it before the seal
    assert ProcessedDataset.load(tmp_path / "p").meta == {"source": "test"}


def test_a_folder_manifest_refuses_a_file_changed_added_or_removed_and_a_folder_without_one_is_read(tmp_path):
    from trajsynth.io import MANIFEST, check_manifest, write_manifest

    folder = tmp_path / "raw"
    (folder / "obj001").mkdir(parents=True)
    (folder / "obj001" / "a.txt").write_text("1.0 2.0\n")
    (folder / "folds.json").write_text("{}\n")
    check_manifest(folder, "download")  # no manifest yet: taken as it is
    write_manifest(folder)
    assert set(json.loads((folder / MANIFEST).read_text())["files"]) == {"obj001/a.txt", "folds.json"}
    check_manifest(folder, "download")
    for damage, what in (
        (lambda: (folder / "obj001" / "a.txt").write_text("1.0 2.5\n"), "changed since its stage wrote it"),
        (lambda: (folder / "obj001" / "b.txt").write_text("x\n"), "not written by its stage"),
        (lambda: (folder / "folds.json").unlink(), "missing"),
    ):
        write_manifest(folder)
        damage()
        with pytest.raises(DamagedStageOutputError, match=what) as e:
            check_manifest(folder, "download")
        assert "\n" not in str(e.value) and "the download stage" in str(e.value)


def test_a_run_record_lists_what_its_run_wrote_and_a_file_changed_since_is_refused(tmp_path):
    from trajsynth.io import WRITTEN, atomic_path, read_csv, read_json, write_json
    from trajsynth.tracking.provenance import forget_run, record_path, record_run, recorded_runs

    reports = tmp_path / "reports"
    write_json(reports / "metrics" / "data_card.json", {"n": 1})  # another stage's, before this run
    since = len(WRITTEN)
    write_json(reports / "metrics" / "encoder.json", {"test/accuracy": 0.5})
    with atomic_path(reports / "tables" / "t") as tmp:  # a folder put in place: each file in it
        tmp.mkdir()
        pd.DataFrame({"a": [1.5, 2.5]}).to_csv(tmp / "t.csv", index=False)
    write_json(tmp_path / "elsewhere.json", {})  # outside the reports folder: not listed
    fields = dict(run_id="0" * 32, experiment="trajsynth", git_commit="f" * 40, data_source="synthetic")
    record_run(reports, stage="train_encoder", **fields, written_since=since)
    listed = read_json(record_path(reports, "train_encoder"), seal=True)["outputs"]
    assert set(listed) == {"metrics/encoder.json", "tables/t/t.csv"}
    assert read_json(reports / "metrics" / "encoder.json") == {"test/accuracy": 0.5}

    (reports / "tables" / "t" / "t.csv").write_text("a\n1.5\n2.6\n")  # one digit
    with pytest.raises(DamagedStageOutputError, match="changed since its stage wrote it") as e:
        read_csv(reports / "tables" / "t" / "t.csv")
    assert "\n" not in str(e.value) and "train_encoder" in str(e.value) and "t.csv" in str(e.value)
    (reports / "metrics" / "data_card.json").write_text('{"n": 2}\n')  # listed by no record: read as it is
    assert read_json(reports / "metrics" / "data_card.json") == {"n": 2}

    record = record_path(reports, "train_encoder")
    record.write_text(record.read_text().replace("synthetic", "synthetiC"))  # the record itself, changed
    with pytest.raises(DamagedStageOutputError, match="does not match its sha256"):
        recorded_runs([reports], ("train_encoder",))
    with pytest.raises(DamagedStageOutputError, match="train_encoder.json"):
        read_json(reports / "metrics" / "encoder.json")  # its files cannot be vouched for either
    forget_run(reports, "train_encoder")  # as a new run of the stage starts
    assert not record.exists() and read_csv(reports / "tables" / "t" / "t.csv")["a"].tolist() == [1.5, 2.6]
