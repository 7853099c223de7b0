"""The `train_flow` stage: the whole-trajectory flow that ``package`` deploys, trained once on the
pipeline's training split with the recipe the cross-validation scores (``evaluate.flow``); its
file format is :mod:`trajsynth.inference.flow`'s."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from ..data.processed import ProcessedDataset
from ..errors import ConfigError
from ..inference import retrieval
from ..inference.flow import FLOW_FILE, FlowGenerator, save_flow
from ..runtime import resolve_device
from ..training.flow_training import fit_flow

if TYPE_CHECKING:
    from ..config.schema import Config, FlowEvalConfig
    from ..stage import StageRunContext


def train_split_flow(ds: ProcessedDataset, s: FlowEvalConfig, *, seed: int, device: str, log=None) -> FlowGenerator:
    """The flow fitted on the training split's demonstrations (as a fold's ``fit_fold_flow`` on
    its training demonstrations): each conditioned on its pair's raw features, the PCA fitted on
    the training pairs that have demonstrations."""
    train = ds.split_index("train")
    demo_pair = ds.demos["pair_id"].to_numpy()
    feats = retrieval.raw_features(ds.pc_grid, ds.bow)
    pairs = np.unique(demo_pair[train])
    return fit_flow(ds.traj25[train], feats[demo_pair[train]], feats[pairs], s, seed=seed, device=device, log=log)


def run_train_flow(c: Config, run: StageRunContext) -> dict:
    """The stage: ``<paths.models>/flow/flow.pt``; returns the last logged training loss."""
    s = c.evaluate.flow
    if not s.enabled:
        raise ConfigError("evaluate.flow.enabled", "false, but train_flow trains the flow that package deploys")
    ds = ProcessedDataset.load(c.paths.processed)
    losses = {}

    def log(metrics: dict, step: int) -> None:
        losses.update(metrics)
        run.log_metrics(metrics, step=step)

    gen = train_split_flow(ds, s, seed=c.seed, device=str(resolve_device(c.device)), log=log)
    save_flow(gen, Path(c.paths.models) / "flow" / FLOW_FILE)
    return losses
