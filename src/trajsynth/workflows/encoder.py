"""Stages train_encoder, export_contexts and tsne: the DME, its baselines, its context vectors."""

from __future__ import annotations

import hashlib
from pathlib import Path
from typing import Callable

import numpy as np
import pandas as pd
import torch

from ..config.schema import Config
from ..device import resolve_device
from ..data.contexts import POSE_COLUMNS, Contexts
from ..data.processed import ProcessedDataset
from ..evaluation.baselines import chance_baseline, evaluate_retrieval, expert_demos, nearest_neighbour
from ..evaluation.synthesis import share_difference
from ..io import atomic_path
from ..metrics import dtw_mt_matrix
from ..models.encoder import DMEEncoder, EncoderConfig
from ..training.encoder_training import EncoderData, train_encoder


def dtw_matrix(traj15: np.ndarray, path: Path, write: bool = True) -> np.ndarray:
    """The DTW-MT matrix of all demonstrations, computed once and kept at ``path`` while the
    demonstrations are the same (the file holds a hash of them). ``write=False``: a stage that
    only reads the matrix recomputes a stale one in memory and leaves the file to its owner."""
    key = hashlib.sha256(np.ascontiguousarray(traj15, dtype=np.float64).tobytes()).hexdigest()
    if path.exists():
        with np.load(path, allow_pickle=False) as z:
            if str(z["key"]) == key:
                print(f"[train_encoder] DTW-MT matrix reused from {path}")
                return z["dtw"]
    dtw = dtw_mt_matrix(list(traj15))
    if not write:
        return dtw
    with atomic_path(path) as tmp:
        with open(tmp, "wb") as fh:
            np.savez(fh, dtw=dtw, key=np.array(key))
    return dtw


def encoder_config(c: Config, ds: ProcessedDataset) -> EncoderConfig:
    e = c.encoder
    return EncoderConfig(pc_dim=ds.pc_grid.shape[1], lang_dim=ds.bow.shape[1], traj_dim=int(np.prod(ds.traj15.shape[1:])),
                         h_pc=e.h_pc, h_lang=e.h_lang, h_pair=e.h_pair, h_traj1=e.h_traj1, h_traj2=e.h_traj2,
                         embed_dim=e.embed_dim, activation=e.activation)


def save_encoder(model: DMEEncoder, path: Path) -> None:
    with atomic_path(path) as tmp:
        torch.save({"config": model.config.to_dict(), "state_dict": model.state_dict()}, tmp)


def load_encoder(path: Path) -> DMEEncoder:
    blob = torch.load(path, weights_only=True)
    model = DMEEncoder(EncoderConfig(**blob["config"]))
    model.load_state_dict(blob["state_dict"])
    return model.eval()


@torch.no_grad()
def embed(model: DMEEncoder, ds: ProcessedDataset) -> tuple[np.ndarray, np.ndarray]:
    """(pair embeddings (P, M), demonstration embeddings (D, M))."""
    model.eval()
    pairs = model.embed_pairs(torch.as_tensor(ds.pc_grid), torch.as_tensor(ds.bow)).numpy()
    demos = model.embed_trajs(torch.as_tensor(ds.traj15, dtype=torch.float32)).numpy()
    return pairs, demos


def retrieval(ds: ProcessedDataset, dtw: np.ndarray, pair_emb: np.ndarray, demo_emb: np.ndarray
              ) -> tuple[np.ndarray, np.ndarray]:
    """(expert demo per pair or -1, nearest training demo per pair) for every pair."""
    demo_pair = ds.demos["pair_id"].to_numpy()
    has_demos = np.isin(np.arange(len(ds.pairs)), demo_pair)
    expert = np.full(len(ds.pairs), -1)
    expert[has_demos] = expert_demos(dtw, demo_pair, np.flatnonzero(has_demos))
    train = ds.split_index("train")
    nn = train[nearest_neighbour(pair_emb, demo_emb[train])]
    return expert, nn


def baselines(ds: ProcessedDataset, expert: np.ndarray, nn: np.ndarray, seed: int, draws: int = 10) -> dict:
    """Rows "Chance" and "Nearest Neighbour" of Tables 5-4 and 5-5 on the test pairs, at the
    decoder's resolution (25 waypoints) so they compare with the generated trajectories."""
    test = np.flatnonzero((ds.pairs["split"].to_numpy() == "test") & (expert >= 0))
    if len(test) == 0:
        return {}
    train = ds.split_index("train")
    expert_traj = ds.traj25[expert[test]]
    chance_idx = train[chance_baseline(len(test), len(train), n_draws=draws, seed=seed)]  # (draws, n)
    out = {"n_test_pairs": len(test)}
    for name, trajs in (("nn", ds.traj25[nn[test]]), ("chance", ds.traj25[chance_idx])):
        r = evaluate_retrieval(trajs, expert_traj)
        out[f"{name}/dtw_mt"], out[f"{name}/accuracy"] = r["dtw_mt_mean"], r["accuracy"]
        diff = share_difference(np.swapaxes(trajs, 0, 1) if trajs.ndim == 4 else trajs, expert_traj)
        out.update({f"{name}/share_diff_{s}": float(v) for s, v in zip(("open", "close", "hold"), diff)})
    return out


def run_train_encoder(c: Config, ds: ProcessedDataset, *, dtw_path: Path, model_path: Path, checkpoint: Path,
                      log: Callable | None = None) -> dict:
    """Train the DME (Section 4-4), save it, and evaluate the two retrieval baselines."""
    dtw = dtw_matrix(ds.traj15, dtw_path)
    torch.manual_seed(c.seed)
    model = DMEEncoder(encoder_config(c, ds)).to(resolve_device(c.device))
    t = c.train_encoder
    result = train_encoder(model, EncoderData.from_processed(ds), dtw, iterations=t.iterations, batch_size=t.batch_size,
                           lr=t.lr, lr_decay=t.lr_decay, decay_every=t.decay_every, negatives=t.negatives, t_s=t.t_s,
                           t_d=t.t_d, margin_scale=t.margin_scale, seed=c.seed, eval_every=t.eval_every,
                           checkpoint_path=checkpoint, checkpoint_every=t.checkpoint_every, log_fn=log)
    model.cpu()  # saved and evaluated on the CPU, wherever it trained
    save_encoder(model, model_path)
    pair_emb, demo_emb = embed(model, ds)
    expert, nn = retrieval(ds, dtw, pair_emb, demo_emb)
    metrics = {**result["metrics"], **baselines(ds, expert, nn, c.seed), "seconds": result["seconds"],
               "steps": result["step"]}
    return {"metrics": metrics, "history": pd.DataFrame(result["history"])}


def run_export_contexts(ds: ProcessedDataset, model: DMEEncoder, dtw: np.ndarray) -> Contexts:
    """Thesis 3-2: every pair's embedding, every demonstration's start pose, expert and NN ids."""
    pair_emb, demo_emb = embed(model, ds)
    expert, nn = retrieval(ds, dtw, pair_emb, demo_emb)
    p = ds.pairs
    pairs = pd.DataFrame({"pair_id": np.arange(len(p)), "split": p["split"], "object_id": p["object_id"],
                          "family": p["family"], "instruction": p["instruction"],
                          "expert_demo_id": expert, "nn_demo_id": nn})
    pairs = pd.concat([pairs, pd.DataFrame(pair_emb, columns=[f"e{i}" for i in range(pair_emb.shape[1])])], axis=1)
    d = ds.demos
    demos = pd.DataFrame({"demo_id": np.arange(len(d)), "pair_id": d["pair_id"], "split": d["split"],
                          "family": d["family"]})
    demos = pd.concat([demos, pd.DataFrame(ds.start_pose, columns=POSE_COLUMNS)], axis=1)
    return Contexts(pairs, demos)


def dominant_gripper(ds: ProcessedDataset) -> np.ndarray:
    """Per pair, the gripper status its demonstrations hold most ("" for none): the colour of
    the real export's t-SNE, whose words are unknown (hold separates the hold-below family)."""
    status = np.argmax(ds.traj25[..., :3], axis=-1)  # (D, T)
    counts = np.zeros((len(ds.pairs), 3))
    np.add.at(counts, ds.demos["pair_id"].to_numpy(), np.stack([(status == k).sum(1) for k in range(3)], axis=1))
    names = np.array(["open", "close", "hold"])
    return np.where(counts.sum(1) > 0, names[counts.argmax(1)], "")


def run_tsne(ctx: Contexts, ds: ProcessedDataset, seed: int, n_examples: int = 5) -> tuple[pd.DataFrame, dict]:
    """scikit-learn t-SNE of the pair embeddings (perplexity 5, learning rate 10, Section 5-5-1)
    and, per k-means cluster of the map, a few instructions where the words are known."""
    from sklearn.cluster import KMeans
    from sklearn.manifold import TSNE

    emb = ctx.pair_embedding.astype(np.float64)
    perplexity = float(min(5.0, max(1.0, len(emb) - 1.0)))  # t-SNE needs perplexity < n
    xy = TSNE(n_components=2, perplexity=perplexity, learning_rate=10.0, init="pca", random_state=seed).fit_transform(emb)
    families = ctx.pairs["family"].to_numpy()
    colour_by = "family" if (families != "").any() else "dominant_gripper"
    labels = families if colour_by == "family" else dominant_gripper(ds)
    k = int(min(max(2, len(set(labels) - {""})), len(emb)))
    clusters = KMeans(n_clusters=k, n_init=10, random_state=seed).fit_predict(xy)
    table = pd.DataFrame({"pair_id": ctx.pairs["pair_id"], "x": xy[:, 0], "y": xy[:, 1], "label": labels,
                          "cluster": clusters, "split": ctx.pairs["split"], "instruction": ctx.pairs["instruction"]})
    listing = {int(cl): [s for s in table.loc[table.cluster == cl, "instruction"] if s][:n_examples]
               for cl in sorted(set(clusters))}
    return table, {"colour_by": colour_by, "clusters": listing, "perplexity": perplexity}
