"""Stages train_encoder and export_contexts: the DME, its baselines, its context vectors."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
import pandas as pd
import torch

from ..config.schema import Config
from ..data.contexts import POSE_COLUMNS, Contexts
from ..data.processed import ProcessedDataset
from ..evaluation.baselines import chance_baseline, expert_demos, nearest_neighbour, retrieval_baselines
from ..io import write_json
from ..models.encoder import DMEEncoder, encoder_config, load_encoder, save_encoder
from ..plots.embedding import plot_curves
from ..runtime import resolve_device
from ..training.encoder_data import EncoderData
from ..training.encoder_training import train_encoder
from .dtw import DTW_FILE, load_dtw_matrix

if TYPE_CHECKING:
    from ..stage import StageRunContext


def encoder_sizes(ds: ProcessedDataset) -> dict[str, int]:
    """The DME's input widths a processed dataset has (its grid, vocabulary and 15 x 10 trajectories)."""
    return {"pc_dim": ds.pc_grid.shape[1], "lang_dim": ds.bow.shape[1], "traj_dim": int(np.prod(ds.traj15.shape[1:]))}


@torch.no_grad()
def embed(model: DMEEncoder, ds: ProcessedDataset) -> tuple[np.ndarray, np.ndarray]:
    """(pair embeddings (P, M), demonstration embeddings (D, M))."""
    model.eval()
    pairs = model.embed_pairs(torch.as_tensor(ds.pc_grid), torch.as_tensor(ds.bow)).numpy()
    demos = model.embed_trajs(torch.as_tensor(ds.traj15, dtype=torch.float32)).numpy()
    return pairs, demos


def retrieval(
    ds: ProcessedDataset, dtw: np.ndarray, pair_emb: np.ndarray, demo_emb: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """(expert demo per pair or -1, nearest training demo per pair) for every pair."""
    demo_pair = ds.demos["pair_id"].to_numpy()
    has_demos = np.isin(np.arange(len(ds.pairs)), demo_pair)
    expert = np.full(len(ds.pairs), -1)
    expert[has_demos] = expert_demos(dtw, demo_pair, np.flatnonzero(has_demos))
    train = ds.split_index("train")
    nn = train[nearest_neighbour(pair_emb, demo_emb[train])]
    return expert, nn


def baselines(ds: ProcessedDataset, expert: np.ndarray, nn: np.ndarray, seed: int) -> dict:
    """Rows "Chance" and "Nearest Neighbour" of Tables 5-4 and 5-5 on the test pairs, at the
    decoder's resolution (25 waypoints) so they compare with the generated trajectories."""
    test = np.flatnonzero((ds.pairs["split"].to_numpy() == "test") & (expert >= 0))
    if len(test) == 0:
        return {}
    train = ds.split_index("train")
    expert_traj = ds.traj25[expert[test]]
    chance_idx = train[chance_baseline(len(test), len(train), seed=seed)]  # (n, draws)
    return {"n_test_pairs": len(test), **retrieval_baselines(ds.traj25[nn[test]], ds.traj25[chance_idx], expert_traj)}


def run_train_encoder(c: Config, run: StageRunContext) -> dict:
    """Train the DME (Section 4-4), save it, evaluate the two retrieval baselines; write the
    metrics, the training curves and their figure, each recorded in the stage's run. Returns
    the metrics."""
    ds = ProcessedDataset.load(c.paths.processed)
    dtw = load_dtw_matrix(Path(c.paths.dtw) / DTW_FILE, ds.traj15)
    torch.manual_seed(c.seed)
    model = DMEEncoder(encoder_config(c.encoder, **encoder_sizes(ds))).to(resolve_device(c.device))
    result = train_encoder(
        model,
        EncoderData.from_processed(ds),
        dtw,
        c.train_encoder,
        seed=c.seed,
        checkpoint_path=run.checkpoints / "encoder.pt",
        log_fn=run.log_metrics,
    )
    model.cpu()  # saved and evaluated on the CPU, wherever it trained
    save_encoder(model, Path(c.paths.models) / "encoder" / "encoder.pt")
    pair_emb, demo_emb = embed(model, ds)
    expert, nn = retrieval(ds, dtw, pair_emb, demo_emb)
    metrics = {
        **result["metrics"],
        **baselines(ds, expert, nn, c.seed),
        "seconds": result["seconds"],
        "steps": result["step"],
    }
    history = pd.DataFrame(result["history"])
    write_json(Path(c.paths.metrics) / "encoder.json", {k: v for k, v in metrics.items() if k != "seconds"})
    write_json(Path(c.paths.reports) / "plots" / "encoder_curves.json", history.to_dict(orient="records"))
    figure = plot_curves(
        history,
        "step",
        {
            "hinge loss": ["train/loss", "test/loss"],
            "constraints satisfied": ["train/constraints_satisfied", "test/constraints_satisfied"],
        },
        Path(c.paths.figures) / "encoder" / "curves.png",
    )
    run.log_metrics({k: v for k, v in metrics.items() if not k.startswith(("train/", "test/"))})
    run.log_artifact(figure)
    return metrics


def export_contexts(ds: ProcessedDataset, model: DMEEncoder, dtw: np.ndarray) -> Contexts:
    """Thesis 3-2: every pair's embedding, every demonstration's start pose, expert and NN ids."""
    pair_emb, demo_emb = embed(model, ds)
    expert, nn = retrieval(ds, dtw, pair_emb, demo_emb)
    p = ds.pairs
    pairs = pd.DataFrame(
        {
            "pair_id": np.arange(len(p)),
            "split": p["split"],
            "object_id": p["object_id"],
            "family": p["family"],
            "instruction": p["instruction"],
            "expert_demo_id": expert,
            "nn_demo_id": nn,
        }
    )
    pairs = pd.concat([pairs, pd.DataFrame(pair_emb, columns=[f"e{i}" for i in range(pair_emb.shape[1])])], axis=1)
    d = ds.demos
    demos = pd.DataFrame(
        {"demo_id": np.arange(len(d)), "pair_id": d["pair_id"], "split": d["split"], "family": d["family"]}
    )
    demos = pd.concat([demos, pd.DataFrame(ds.start_pose, columns=POSE_COLUMNS)], axis=1)
    return Contexts(pairs, demos)


def run_export_contexts(c: Config, run: StageRunContext) -> dict:
    """The contexts of the trained encoder, written to ``paths.contexts``; returns their sizes,
    also recorded in the stage's run."""
    ds = ProcessedDataset.load(c.paths.processed)
    model = load_encoder(Path(c.paths.models) / "encoder" / "encoder.pt")
    ctx = export_contexts(ds, model, load_dtw_matrix(Path(c.paths.dtw) / DTW_FILE, ds.traj15))
    ctx.save(c.paths.contexts)
    sizes = {"n_pairs": len(ctx.pairs), "n_demos": len(ctx.demos), "embedding_dim": len(ctx.embedding_columns)}
    run.log_metrics(sizes)
    return sizes
