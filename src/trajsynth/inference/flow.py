"""The whole-trajectory flow as it answers (rows ``flow_*`` of the headline, the bundle's
default generator): its model, trajectory coding and raw-feature projection, saved and loaded
as plain tensors.

Conditioning: the pair's raw features (:func:`trajsynth.inference.retrieval.raw_features`, the
point-cloud grid and the bag of words, the same features the retrieved pool is found with)
reduced by a PCA fitted on the training pairs and scaled to a standard deviation of
``feature_scale`` overall (:func:`trajsynth.training.flow_training.fit_flow`).

How it answers (each a headline row; its noise scale chosen on each fold's validation pairs):

- ``flow_mbr``: of ``mbr_candidates`` samples, the one with the smallest risk to the other
  samples (minimum Bayes risk): the generator alone, no retrieval;
- ``flow_rmbr``: of ``rmbr_candidates`` samples, the one the retrieved pool agrees with most:
  the selection of ``random_replay_rmbr`` (the control) applied to generated candidates.

``flow.pt`` holds plain tensors and numbers only (``torch.load(weights_only=True)``): the
network's config and weights, the trajectory coding's mean and std, and the PCA of the raw
features as its mean and components (a fitted scikit-learn object would need pickle).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np
import torch

from ..io import MODEL_MISMATCH, load_torch, reading, save_torch
from ..models.flow import FlowConfig, TrajectoryCoding, TrajectoryFlow
from .selection import mbr_select

DECODINGS = ("flow_mbr", "flow_rmbr")
FLOW_FILE = "flow.pt"
KEYS = ("config", "state_dict", "coding_mean", "coding_std", "pca_mean", "pca_components", "scale", "sample_steps")


@dataclass
class FlowGenerator:
    model: TrajectoryFlow
    coding: TrajectoryCoding
    projection: object  # a fitted PCA (scikit-learn) or a LinearProjection: ``transform(x)``
    scale: float  # multiplies the PCA coordinates: feature_scale standard deviation on the training pairs
    sample_steps: int  # Euler steps from noise to a trajectory (evaluate.flow.sample_steps)

    def context(self, raw_feats: np.ndarray) -> np.ndarray:
        """(n, F) raw features -> (n, feature_dim) conditioning (float32)."""
        return (self.projection.transform(np.asarray(raw_feats, dtype=np.float64)) * self.scale).astype(np.float32)

    def generate(self, raw_feats: np.ndarray, *, n_samples: int, noise_scale: float, seed: int) -> np.ndarray:
        """(n, n_samples, T, 10) trajectories for n pairs' raw features, all in one batch."""
        device = next(self.model.parameters()).device
        cond = torch.as_tensor(np.repeat(self.context(raw_feats), n_samples, axis=0), device=device)  # (n * S, C)
        x = self.model.sample(cond, len(cond), n_steps=self.sample_steps, noise_scale=noise_scale, seed=seed)
        return self.coding.decode(x.cpu().numpy()).reshape(len(raw_feats), n_samples, *self.coding.mean.shape)


@dataclass
class LinearProjection:
    """A fitted PCA's ``transform`` (no whitening) from its mean and components: what a loaded
    flow projects raw features with."""

    mean: np.ndarray  # (F,)
    components: np.ndarray  # (K, F)

    def transform(self, x: np.ndarray) -> np.ndarray:
        return (np.asarray(x, dtype=np.float64) - self.mean) @ self.components.T  # (n, K)


def projection_arrays(projection) -> tuple[np.ndarray, np.ndarray]:
    """(mean, components) of a fitted PCA (scikit-learn) or a :class:`LinearProjection`."""
    if isinstance(projection, LinearProjection):
        return projection.mean, projection.components
    if getattr(projection, "whiten", False):
        raise ValueError("a whitened PCA cannot be saved as a LinearProjection")
    return projection.mean_, projection.components_


def save_flow(gen: FlowGenerator, path: str | Path) -> None:
    pca_mean, pca_components = projection_arrays(gen.projection)
    blob = {
        "config": asdict(gen.model.cfg),
        "state_dict": gen.model.state_dict(),
        "coding_mean": torch.as_tensor(gen.coding.mean),
        "coding_std": torch.as_tensor(gen.coding.std),
        "pca_mean": torch.as_tensor(np.asarray(pca_mean)),
        "pca_components": torch.as_tensor(np.asarray(pca_components)),
        "scale": float(gen.scale),
        "sample_steps": int(gen.sample_steps),
    }
    save_torch(blob, path)


def load_flow(path: str | Path) -> FlowGenerator:
    blob = load_torch(path, keys=KEYS, stage="train_flow")
    with reading(path, "train_flow", also=MODEL_MISMATCH):  # a config or weights of another model
        model = TrajectoryFlow(FlowConfig(**blob["config"]))
        model.load_state_dict(blob["state_dict"])
        return FlowGenerator(
            model.eval(),
            TrajectoryCoding(blob["coding_mean"].numpy(), blob["coding_std"].numpy()),
            LinearProjection(blob["pca_mean"].numpy(), blob["pca_components"].numpy()),
            float(blob["scale"]),
            int(blob["sample_steps"]),
        )


def flow_answers(
    gen: FlowGenerator,
    name: str,
    raw_feats: np.ndarray,
    pool_trajs: Sequence[np.ndarray],
    pool_weights: Sequence[np.ndarray],
    s,  # the flow's settings (evaluate.flow): its mbr_candidates and rmbr_candidates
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
