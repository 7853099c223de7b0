"""Training on a fold's training pairs, every choice on its validation pairs: the DME snapshot,
the decoders' early stopping, the flow's noise scale."""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable

import numpy as np
import torch

from ..data.preprocess import decoder_inputs
from ..data.processed import ProcessedDataset
from ..data.records import POSE
from ..inference import retrieval
from ..inference.flow import DECODINGS as FLOW_DECODINGS
from ..inference.flow import FlowGenerator, flow_answers
from ..inference.generator import Generator
from ..metrics import dtw_mt
from ..models.decoder import TrajectoryDecoder, build_context, context_dim_for
from ..models.encoder import DMEEncoder
from ..training.decoder_training import train_decoder
from ..training.encoder_data import EncoderData
from ..training.encoder_training import train_encoder
from ..training.flow_training import fit_flow
from .fold_retrieval import Retrieval
from .folds import FoldSettings, FoldSplit, fold_demos, optimal_among, prefixed
from .scoring import HEADLINE_METRIC, score_method


def train_fold_encoder(
    ds: ProcessedDataset, dtw15: np.ndarray, split: FoldSplit, s: FoldSettings, log: Callable | None = None
) -> tuple[DMEEncoder, dict]:
    """The DME trained on the training pairs; of its snapshots (every ``eval_every`` steps) the
    one whose nearest neighbours are closest to the validation pairs' experts is kept (mean
    DTW-MT at 25 waypoints); training stops once ``s.evaluate.encoder_patience`` steps have passed
    without a better one. Only training and validation demonstrations enter."""
    demo_pair = ds.demos["pair_id"].to_numpy()
    train_demos, val_demos = fold_demos(demo_pair, split)
    known = np.union1d(train_demos, val_demos)
    local = {d: i for i, d in enumerate(known)}
    data = EncoderData(
        pc_grid=ds.pc_grid.astype(np.float32),
        bow=ds.bow.astype(np.float32),
        traj15=ds.traj15[known].astype(np.float32),
        demo_pair=demo_pair[known].astype(np.int64),
        train_pairs=np.asarray(split.train_pairs),
        test_pairs=np.asarray(split.val_pairs),
        train_demos=np.array([local[d] for d in train_demos]),
        test_demos=np.array([local[d] for d in val_demos]),
    )
    val_pairs = split.val_pairs[np.isin(split.val_pairs, demo_pair[val_demos])]
    val_experts = ds.traj25[optimal_among(dtw15, demo_pair, val_pairs, val_demos)]
    torch.manual_seed(s.seed)
    model = DMEEncoder(s.encoder).to(s.device)
    best = {"val/nn_dtw_mt": math.inf, "step": 0, "state": None}

    def select(metrics: dict, step: int) -> None:
        if len(val_pairs):
            was_training = model.training
            model.eval()
            with torch.no_grad():
                pair_emb = model.embed_pairs(
                    torch.as_tensor(ds.pc_grid[val_pairs], dtype=torch.float32, device=s.device),
                    torch.as_tensor(ds.bow[val_pairs], dtype=torch.float32, device=s.device),
                )
                demo_emb = model.embed_trajs(
                    torch.as_tensor(ds.traj15[train_demos], dtype=torch.float32, device=s.device)
                )
                pair_emb, demo_emb = pair_emb.cpu().numpy(), demo_emb.cpu().numpy()
            model.train(was_training)
            nn = train_demos[retrieval.neighbours(pair_emb, demo_emb, 1)[:, 0]]
            metrics["val/nn_dtw_mt"] = float(np.mean([dtw_mt(a, b) for a, b in zip(ds.traj25[nn], val_experts)]))
            if metrics["val/nn_dtw_mt"] < best["val/nn_dtw_mt"]:
                best.update(
                    {
                        "val/nn_dtw_mt": metrics["val/nn_dtw_mt"],
                        "step": step,
                        "state": {k: v.detach().clone() for k, v in model.state_dict().items()},
                    }
                )
        if log is not None:
            log(metrics, step)

    def stale(step: int) -> bool:  # no better snapshot for encoder_patience steps: later ones rarely are
        return s.evaluate.encoder_patience > 0 and step - best["step"] >= s.evaluate.encoder_patience

    train_encoder(
        model,
        data,
        dtw15[np.ix_(known, known)],
        s.encoder_training,
        seed=s.seed,
        log_fn=select,
        progress=False,
        stop=stale,
    )
    if best["state"] is not None:
        model.load_state_dict(best["state"])
    return model.cpu().eval(), {"encoder_best_step": best["step"], "encoder_val_nn_dtw_mt": best["val/nn_dtw_mt"]}


def _contexts(emb: np.ndarray, start_pose: np.ndarray, variant: str) -> np.ndarray | None:
    if variant == "none":
        return None
    return build_context(
        torch.as_tensor(emb), torch.as_tensor(start_pose, dtype=torch.float32), variant, embedding_dim=emb.shape[1]
    ).numpy()


def train_fold_decoder(
    variant: str,
    ds: ProcessedDataset,
    pair_emb: np.ndarray,
    train_demos: np.ndarray,
    val_demos: np.ndarray,
    s: FoldSettings,
    log: Callable | None = None,
    guides: np.ndarray | None = None,
) -> tuple[Generator, dict]:
    """One RNN-MDN on the training demonstrations (offsets normalised with their statistics),
    early-stopped on the validation demonstrations' loss. ``guides`` (dataset demo ids, one per
    training then validation demonstration) makes it retrieval-conditioned: each demonstration's
    context also carries that retrieved trajectory."""
    demo_pair = ds.demos["pair_id"].to_numpy()
    both = np.concatenate([train_demos, val_demos])
    inputs, mean, std = decoder_inputs(ds.traj25[both], np.arange(len(train_demos)))
    start = ds.traj25[both, 0, POSE]
    ctx = _contexts(pair_emb[demo_pair[both]], start, variant)
    gen = Generator(None, variant, mean, std, steps=ds.traj25.shape[1], guided=guides is not None)
    if guides is not None:
        g = gen.guide_features(ds.traj25[guides])  # (N, T * 10)
        ctx = g if ctx is None else np.concatenate([ctx, g], axis=1)
    n = len(train_demos)
    torch.manual_seed(s.seed)
    width = context_dim_for(variant, pair_emb.shape[1]) + (0 if guides is None else gen.steps * 10)
    model = TrajectoryDecoder(dataclasses.replace(s.decoder, context_dim=width)).to(s.device)
    alpha, beta, gamma = s.loss_weights
    final = train_decoder(
        model,
        inputs[:n],
        None if ctx is None else ctx[:n],
        inputs[n:],
        None if ctx is None else ctx[n:],
        s.decoder_training,
        alpha=alpha,
        beta=beta,
        gamma=gamma,
        seed=s.seed,
        patience=s.evaluate.patience,
        progress=False,
        log_fn=log,
    )
    return dataclasses.replace(gen, model=model.cpu().eval()), final


def fit_fold_flow(
    ds: ProcessedDataset,
    train_demos: np.ndarray,
    train_pairs: np.ndarray,
    val_r: Retrieval,
    val_experts: np.ndarray,
    s: FoldSettings,
    log: Callable | None = None,
) -> tuple[FlowGenerator, dict]:
    """The flow trained on the training demonstrations, and for each of its rows the noise scale
    of ``s.flow.noise_grid`` with the lowest mean headline metric on the validation pairs."""
    demo_pair = ds.demos["pair_id"].to_numpy()
    feats = retrieval.raw_features(ds.pc_grid, ds.bow)
    train_pairs = train_pairs[np.isin(train_pairs, demo_pair[train_demos])]
    gen = fit_flow(
        ds.traj25[train_demos],
        feats[demo_pair[train_demos]],
        feats[train_pairs],
        s.flow,
        seed=s.seed,
        device=s.device,
        log=prefixed(log, "flow"),
    )
    pool_trajs = [ds.traj25[p] for p in val_r.pool]
    chosen, by_noise = {}, {}
    for j, name in enumerate(FLOW_DECODINGS):
        val = {}
        for noise in s.flow.noise_grid:
            a = flow_answers(
                gen, name, val_r.raw_feats, pool_trajs, val_r.pool_weights, s.flow, noise_scale=noise, seed=s.seed + j
            )
            scores = score_method(a, ds.traj25[val_experts], range(len(val_experts)), name, "fair")
            val[float(noise)] = float(scores.loc[scores.metric == HEADLINE_METRIC, "value"].mean())
        chosen[name], by_noise[name] = min(val, key=val.get), val
    return gen, {"noise_scale": chosen, "val_by_noise": by_noise}
