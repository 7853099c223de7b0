"""The flow generator as the evaluation uses it: fitted on a fold's training demonstrations,
conditioned on a pair's raw features, answering with one of its samples (rows ``flow_*``).

Conditioning: the pair's raw features (:func:`trajsynth.evaluation.methods.raw_features`, the
point-cloud grid and the bag of words, the same features the retrieved pool is found with)
reduced by a PCA fitted on the training pairs and scaled to a standard deviation of
``feature_scale`` overall (one factor, so the components keep their relative sizes; a weaker
context overfits the ~200 training pairs less: on the validation pairs of folds 0 and 2,
0.43 scored better than 1.0). No learned encoder: the DME's embedding retrieves
worse than these features on the real export (``dme_nn`` against ``raw_feature_nn``).

How it answers (each a headline row; its noise scale chosen on each fold's validation pairs):

- ``flow_mbr``: of ``mbr_candidates`` samples, the one with the smallest risk to the other
  samples (minimum Bayes risk): the generator alone, no retrieval;
- ``flow_rmbr``: of ``rmbr_candidates`` samples, the one the retrieved pool agrees with most:
  the selection of ``random_replay_rmbr`` (the control) applied to generated candidates.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np
import torch
from sklearn.decomposition import PCA

from ..models.flow import FlowConfig, TrajectoryCoding, TrajectoryFlow
from ..training.flow_training import train_flow
from .selection import mbr_select

DECODINGS = ("flow_mbr", "flow_rmbr")


@dataclass
class FlowSettings:
    iterations: int = 3000  # optimiser steps (about 2 min on one thread here at width 512)
    batch_size: int = 128
    lr: float = 1e-3
    hidden: int = 512
    blocks: int = 3
    dropout: float = 0.1
    feature_dim: int = 32  # PCA components of the raw features
    feature_scale: float = 0.43  # their overall standard deviation as the flow sees them
    noise_grid: list[float] = field(default_factory=lambda: [0.25, 0.5, 1.0])  # validation picks one per row
    mbr_candidates: int = 30
    rmbr_candidates: int = 100  # as many as the control selects among
    sample_steps: int = 4  # Euler steps of the flow (16 scored no better on two folds' validation pairs)


@dataclass
class FlowGenerator:
    model: TrajectoryFlow
    coding: TrajectoryCoding
    projection: PCA
    scale: float  # multiplies the PCA coordinates: feature_scale standard deviation on the training pairs
    sample_steps: int = 4

    def context(self, raw_feats: np.ndarray) -> np.ndarray:
        """(n, F) raw features -> (n, feature_dim) conditioning (float32)."""
        return (self.projection.transform(np.asarray(raw_feats, dtype=np.float64)) * self.scale).astype(np.float32)

    def generate(self, raw_feats: np.ndarray, *, n_samples: int, noise_scale: float, seed: int) -> np.ndarray:
        """(n, n_samples, T, 10) trajectories for n pairs' raw features, all in one batch."""
        device = next(self.model.parameters()).device
        cond = torch.as_tensor(np.repeat(self.context(raw_feats), n_samples, axis=0), device=device)  # (n * S, C)
        x = self.model.sample(cond, len(cond), n_steps=self.sample_steps, noise_scale=noise_scale, seed=seed)
        return self.coding.decode(x.cpu().numpy()).reshape(len(raw_feats), n_samples, *self.coding.mean.shape)


def fit_flow(
    demo_traj: np.ndarray,
    demo_feats: np.ndarray,
    pair_feats: np.ndarray,
    s: FlowSettings,
    *,
    seed: int,
    device: str = "cpu",
    log: Callable | None = None,
) -> FlowGenerator:
    """The flow trained on demonstrations ``demo_traj`` (N, T, 10), each with its pair's raw
    features ``demo_feats`` (N, F); the PCA is fitted on the training pairs' ``pair_feats`` (P, F)."""
    n_components = max(1, min(s.feature_dim, len(pair_feats) - 1, pair_feats.shape[1]))
    projection = PCA(n_components, random_state=seed).fit(pair_feats)
    scale = s.feature_scale / max(float(projection.transform(pair_feats).std()), 1e-9)
    coding = TrajectoryCoding.fit(demo_traj)
    torch.manual_seed(seed)
    cfg = FlowConfig(
        steps=demo_traj.shape[1], cond_dim=n_components, hidden=s.hidden, blocks=s.blocks, dropout=s.dropout
    )
    model = TrajectoryFlow(cfg).to(device)
    gen = FlowGenerator(model, coding, projection, scale, s.sample_steps)
    train_flow(
        model,
        coding.encode(demo_traj),
        gen.context(demo_feats),
        iterations=s.iterations,
        batch_size=s.batch_size,
        lr=s.lr,
        seed=seed,
        log_fn=log,
        progress=False,
    )
    return dataclasses.replace(gen, model=model.cpu().eval())


def flow_answers(
    gen: FlowGenerator,
    name: str,
    raw_feats: np.ndarray,
    pool_trajs: Sequence[np.ndarray],
    pool_weights: Sequence[np.ndarray],
    s: FlowSettings,
    *,
    noise_scale: float,
    seed: int,
) -> np.ndarray:
    """(n, T, 10): row ``name`` of :data:`DECODINGS` for n pairs."""
    if name == "flow_mbr":
        return mbr_select(list(gen.generate(raw_feats, n_samples=s.mbr_candidates, noise_scale=noise_scale, seed=seed)))
    if name == "flow_rmbr":
        samples = gen.generate(raw_feats, n_samples=s.rmbr_candidates, noise_scale=noise_scale, seed=seed)
        return mbr_select(list(samples), pool_trajs, pool_weights)
    raise ValueError(f"unknown flow decoding {name!r}; choose one of {DECODINGS}")
