"""The `train_flow` stage: the whole-trajectory flow that ``package`` deploys, trained once on the
pipeline's training split with the recipe the cross-validation scores (``evaluate.flow``).

``flow.pt`` holds plain tensors and numbers only (``torch.load(weights_only=True)``): the
network's config and weights, the trajectory coding's mean and std, and the PCA of the raw
features as its mean and components (a fitted scikit-learn object would need pickle).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
import torch

from ..data.processed import ProcessedDataset
from ..evaluation import methods
from ..evaluation.flow_generator import FlowGenerator, FlowSettings, fit_flow
from ..io import atomic_path, load_torch
from ..models.flow import FlowConfig, TrajectoryCoding, TrajectoryFlow

if TYPE_CHECKING:
    from ..config.schema import Config
    from ..stage import StageRunContext

FLOW_FILE = "flow.pt"
KEYS = ("config", "state_dict", "coding_mean", "coding_std", "pca_mean", "pca_components", "scale", "sample_steps")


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
    with atomic_path(path) as tmp:
        torch.save(blob, tmp)


def load_flow(path: str | Path) -> FlowGenerator:
    blob = load_torch(path, keys=KEYS, stage="train_flow")
    model = TrajectoryFlow(FlowConfig(**blob["config"]))
    model.load_state_dict(blob["state_dict"])
    return FlowGenerator(
        model.eval(),
        TrajectoryCoding(blob["coding_mean"].numpy(), blob["coding_std"].numpy()),
        LinearProjection(blob["pca_mean"].numpy(), blob["pca_components"].numpy()),
        float(blob["scale"]),
        int(blob["sample_steps"]),
    )


def train_split_flow(ds: ProcessedDataset, s: FlowSettings, *, seed: int, device: str, log=None) -> FlowGenerator:
    """The flow fitted on the training split's demonstrations (as a fold's ``fit_fold_flow`` on
    its training demonstrations): each conditioned on its pair's raw features, the PCA fitted on
    the training pairs that have demonstrations."""
    train = ds.split_index("train")
    demo_pair = ds.demos["pair_id"].to_numpy()
    feats = methods.raw_features(ds.pc_grid, ds.bow)
    pairs = np.unique(demo_pair[train])
    return fit_flow(ds.traj25[train], feats[demo_pair[train]], feats[pairs], s, seed=seed, device=device, log=log)


def run_train_flow(c: Config, run: StageRunContext) -> dict:
    """The stage: ``<paths.models>/flow/flow.pt``; returns the last logged training loss."""
    from ..device import resolve_device
    from .crossval import flow_settings

    s = flow_settings(c.evaluate.flow)
    if s is None:
        from ..errors import ConfigError

        raise ConfigError("evaluate.flow.enabled", "false, but train_flow trains the flow that package deploys")
    ds = ProcessedDataset.load(c.paths.processed)
    losses = {}

    def log(metrics: dict, step: int) -> None:
        losses.update(metrics)
        run.log_metrics(metrics, step=step)

    gen = train_split_flow(ds, s, seed=c.seed, device=str(resolve_device(c.device)), log=log)
    save_flow(gen, Path(c.paths.models) / "flow" / FLOW_FILE)
    return losses
