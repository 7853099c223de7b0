"""Every kind of file a stage reads, damaged at many places (truncated, one byte flipped, a run
of 8 bytes flipped): the project's reader either refuses it with one line naming the file (a
:class:`TrajsynthError`) or returns exactly what the intact file gives. Nothing else: no
traceback of another type, no silently different result.

Each file is made by the project's own writer from tiny data and read back in-process; the damage
is seeded, so the counts printed per kind are the same on every run."""

from __future__ import annotations

from collections import Counter
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import torch

from tests.helpers.bundle import tiny_bundle
from trajsynth.data.contexts import POSE_COLUMNS, Contexts
from trajsynth.data.processed import ProcessedDataset, save_npz
from trajsynth.data.sources import read_raw
from trajsynth.errors import TrajsynthError
from trajsynth.generation.bundle import ModelBundle
from trajsynth.inference.flow import load_flow
from trajsynth.io import WRITTEN, atomic_path, read_bytes, read_csv, read_json, write_json, write_manifest
from trajsynth.models.decoder import load_decoder
from trajsynth.models.encoder import load_encoder
from trajsynth.plots.trajectories import save_figure
from trajsynth.tracking.provenance import record_path, record_run, recorded_runs
from trajsynth.workflows.crossval import SCORE_FORMAT, load_folds
from trajsynth.workflows.dtw import DTW_FILE, demonstrations_key, load_dtw_matrix

N_CUTS = 20  # evenly spaced truncation points, besides the first and the last byte
N_FLIPS = 30  # seeded positions where one byte is flipped
N_RUNS = 10  # seeded positions where 8 bytes in a row are flipped
RUN = 8


def damages(size: int, seed: int) -> list[tuple[str, Callable[[bytes], bytes]]]:
    """(name, function of the intact bytes) of every damage the sweep applies to a file of ``size`` bytes."""
    rng = np.random.default_rng(seed)
    cuts = sorted({1, size - 1, *np.linspace(0, size - 1, N_CUTS, dtype=int).tolist()})
    out = [(f"cut@{k}", lambda b, k=k: b[:k]) for k in cuts]
    for pos in rng.choice(size, size=min(N_FLIPS, size), replace=False).tolist():
        mask = int(rng.integers(1, 256))
        out.append((f"flip@{pos}", lambda b, p=pos, m=mask: b[:p] + bytes([b[p] ^ m]) + b[p + 1 :]))
    for pos in rng.choice(max(size - RUN, 1), size=min(N_RUNS, size), replace=False).tolist():
        masks = rng.integers(1, 256, size=RUN).tolist()
        out.append(
            (
                f"run@{pos}",
                lambda b, p=pos, m=masks: b[:p] + bytes(x ^ y for x, y in zip(b[p : p + RUN], m)) + b[p + RUN :],
            )
        )
    return out


def same(a, b) -> bool:
    """Deep equality of what the readers return: arrays (NaN equal to NaN), tables, tensors, models."""
    if isinstance(a, torch.nn.Module):
        config = (vars(a.config), vars(b.config)) if hasattr(a, "config") else ({}, {})
        return type(a) is type(b) and same(a.state_dict(), b.state_dict()) and same(*config)
    if isinstance(a, torch.Tensor):
        return isinstance(b, torch.Tensor) and a.shape == b.shape and a.dtype == b.dtype and torch.equal(a, b)
    if isinstance(a, np.ndarray):
        return isinstance(b, np.ndarray) and a.dtype == b.dtype and np.array_equal(a, b, equal_nan=a.dtype.kind == "f")
    if isinstance(a, pd.DataFrame):
        return isinstance(b, pd.DataFrame) and a.equals(b) and list(a.dtypes) == list(b.dtypes)
    if isinstance(a, dict):
        return isinstance(b, dict) and a.keys() == b.keys() and all(same(a[k], b[k]) for k in a)
    if isinstance(a, (list, tuple)):
        return type(a) is type(b) and len(a) == len(b) and all(same(x, y) for x, y in zip(a, b))
    if hasattr(a, "__dict__") and not isinstance(a, type):
        return type(a) is type(b) and same(vars(a), vars(b))
    return type(a) is type(b) and a == b


def sweep(path: Path, load: Callable[[], object], seed: int) -> tuple[Counter, list[str]]:
    """Apply every damage to ``path`` in turn (restoring it after each); count the outcomes and
    list the cases that are neither a one-line error naming the file nor an equal result."""
    intact_bytes, intact = path.read_bytes(), load()
    counts, bad = Counter(), []
    for name, damage in damages(len(intact_bytes), seed):
        path.write_bytes(damage(intact_bytes))
        try:
            result = load()
        except TrajsynthError as e:
            message = str(e)
            if "\n" in message or path.name not in message:
                bad.append(f"{path.name} {name}: {message!r}")
            counts["refused"] += 1
        except Exception as e:  # noqa: BLE001 - any other exception is what this test finds
            bad.append(f"{path.name} {name}: {type(e).__name__}: {str(e).splitlines()[0] if str(e) else ''}")
            counts["other error"] += 1
        else:
            if same(intact, result):
                counts["same result"] += 1
            else:
                bad.append(f"{path.name} {name}: a different result")
                counts["different result"] += 1
        finally:
            path.write_bytes(intact_bytes)
    return counts, bad


@pytest.fixture(scope="module")
def made(tmp_path_factory) -> dict[str, tuple[Path, Callable[[], object]]]:
    """name -> (a file the project's writer made, the reader a later stage reads it with)."""
    root = tmp_path_factory.mktemp("sweep")
    bundle, ds = tiny_bundle(root / "raw")
    ds.save(root / "processed")
    bundle.save(root / "bundle")
    ctx_pairs = pd.DataFrame({"pair_id": np.arange(len(ds.pairs)), "split": ds.pairs["split"]})
    ctx_pairs["expert_demo_id"], ctx_pairs["nn_demo_id"] = 0, 1
    ctx_pairs[[f"e{i}" for i in range(4)]] = np.random.default_rng(0).random((len(ds.pairs), 4))
    ctx_demos = ds.demos[["pair_id", "split"]].copy()
    ctx_demos[POSE_COLUMNS] = ds.start_pose
    Contexts(ctx_pairs, ctx_demos).save(root / "contexts")
    dtw = root / "dtw" / DTW_FILE
    dtw.parent.mkdir()
    save_npz(
        dtw,
        {"dtw": np.random.default_rng(1).random((len(ds.demos),) * 2), "key": np.array(demonstrations_key(ds.traj15))},
    )
    # a stage's text outputs under its reports folder, listed in its run record, as Stage.close writes it
    reports, since = root / "reports", len(WRITTEN)
    write_json(reports / "metrics" / "encoder.json", {"nn/dtw_mt": 15.25, "test/accuracy": 0.5})
    with atomic_path(reports / "headline.csv") as tmp:
        pd.DataFrame({"method": ["nn", "flow"], "metric": ["dtw_mt", "dtw_mt"], "mean": [15.25, 14.5]}).to_csv(
            tmp, index=False
        )
    save_figure(_figure(), reports / "figures" / "curves.png")
    record = dict(run_id="0" * 32, experiment="trajsynth", git_commit="f" * 40, data_source="synthetic")
    record_run(reports, stage="train_encoder", **record, written_since=since)
    write_manifest(root / "raw")  # as the download stage does
    demo = next((root / "raw").glob("obj*/user_input/*"))
    cloud = next((root / "raw").glob("obj*/pointcloud_*"))
    raw = lambda: read_raw(root / "raw", strict=False, max_file_bytes=None)  # noqa: E731
    fold = root / "crossval" / "fold_0"
    fold.mkdir(parents=True)
    scores = pd.DataFrame(
        {"fold": 0, "pair_id": [3, 4], "method": "flow", "protocol": "fair", "metric": "dtw_mt", "value": [14.5, 9.25]}
    )
    scores.to_csv(fold / "scores.csv", index=False, float_format=SCORE_FORMAT)
    write_manifest(fold)  # as the crossval stage does
    processed = lambda: ProcessedDataset.load(root / "processed")  # noqa: E731
    whole_bundle = lambda: ModelBundle.load(root / "bundle")  # noqa: E731
    return {
        "processed arrays.npz": (root / "processed" / "arrays.npz", processed),
        "processed pairs.parquet": (root / "processed" / "pairs.parquet", processed),
        "processed demos.parquet": (root / "processed" / "demos.parquet", processed),
        "processed meta.json": (root / "processed" / "meta.json", processed),
        "contexts pairs.parquet": (root / "contexts" / "pairs.parquet", lambda: Contexts.load(root / "contexts")),
        "contexts demos.parquet": (root / "contexts" / "demos.parquet", lambda: Contexts.load(root / "contexts")),
        "dtw matrix npz": (dtw, lambda: load_dtw_matrix(dtw, ds.traj15)),
        "encoder.pt": (root / "bundle" / "encoder.pt", lambda: load_encoder(root / "bundle" / "encoder.pt")),
        "decoder.pt": (root / "bundle" / "decoder.pt", lambda: load_decoder(root / "bundle" / "decoder.pt")),
        "flow.pt": (root / "bundle" / "flow.pt", lambda: _flow(root / "bundle" / "flow.pt")),
        "bundle library.npz": (root / "bundle" / "library.npz", whole_bundle),
        "bundle bundle.json": (root / "bundle" / "bundle.json", whole_bundle),
        "raw demonstration": (demo, raw),
        "raw point cloud": (cloud, raw),
        "fold scores.csv": (fold / "scores.csv", lambda: load_folds(root / "crossval", 1)),
        "metrics json": (reports / "metrics" / "encoder.json", lambda: read_json(reports / "metrics" / "encoder.json")),
        "csv table": (reports / "headline.csv", lambda: read_csv(reports / "headline.csv")),
        "figure png": (reports / "figures" / "curves.png", lambda: read_bytes(reports / "figures" / "curves.png")),
        "run record": (record_path(reports, "train_encoder"), lambda: recorded_runs([reports], ("train_encoder",))),
    }


def _figure():
    import matplotlib.pyplot as plt  # lazy: only this fixture draws

    fig, ax = plt.subplots(figsize=(2, 1.5))
    ax.plot([0, 1, 2], [3, 1, 2])
    return fig


def _flow(path: Path):
    """What load_flow gives, as comparable parts (its model, coding, projection, scale and steps)."""
    g = load_flow(path)
    return [g.model, vars(g.coding), vars(g.projection), g.scale, g.sample_steps]


# Self-checking: a CRC-32 of every zip entry (npz, .pt) or parquet page, a seal of the JSON's content
# (meta.json, bundle.json), shape, column and finiteness checks at their readers, and a folder's
# manifest of sha256s (the raw data, a fold's scores).
KINDS = [
    "processed arrays.npz",
    "processed pairs.parquet",
    "processed demos.parquet",
    "processed meta.json",
    "contexts pairs.parquet",
    "contexts demos.parquet",
    "dtw matrix npz",
    "encoder.pt",
    "decoder.pt",
    "flow.pt",
    "bundle library.npz",
    "bundle bundle.json",
    # text with no checksum of its own, in a folder its stage writes with a manifest of sha256s
    "raw demonstration",
    "raw point cloud",
    "fold scores.csv",
    # a stage's text and figures under its reports folder, checked against its (sealed) run record
    "metrics json",
    "csv table",
    "figure png",
    "run record",
]


@pytest.mark.parametrize("kind", KINDS)
def test_a_damaged_file_is_refused_in_one_line_or_reads_as_intact(made, kind):
    path, load = made[kind]
    counts, bad = sweep(path, load, seed=KINDS.index(kind))
    print(f"{kind} ({path.stat().st_size} bytes): {dict(counts)}")
    assert not bad, f"{len(bad)} of {sum(counts.values())} damaged copies of {kind}:\n" + "\n".join(bad)
