"""Training loop of the whole-trajectory flow (:mod:`trajsynth.models.flow`).

AdamW with a one-cycle learning-rate schedule, a fixed number of steps, each a batch drawn with
replacement by a generator seeded from ``seed`` (dropout and the flow's noise draw from the
global torch RNG, seeded with ``seed`` too), so one seed gives one model on one thread count.
Fixed steps instead of early stopping: the flow-matching loss is a noisy regression whose
validation value says little about sample quality; the noise scale is chosen on validation instead.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable

import numpy as np
import torch
from sklearn.decomposition import PCA

from ..config.schema import FlowEvalConfig
from ..inference.flow import FlowGenerator
from ..models.flow import FlowConfig, TrajectoryCoding, TrajectoryFlow
from ..progress import progress_bar
from .decoder_training import check_finite

LOG_EVERY = 100  # steps between two logged losses (mean over those steps)


def train_flow(
    model: TrajectoryFlow,
    x1: np.ndarray,
    cond: np.ndarray | None,
    *,
    iterations: int,
    batch_size: int,
    lr: float,
    weight_decay: float = 1e-4,
    seed: int = 0,
    log_fn: Callable | None = None,
    progress: bool | None = None,
) -> dict:
    """Fit ``model`` to demonstrations ``x1`` (N, T*10) with contexts ``cond`` (N, C) or None;
    returns the last logged mean loss. ``log_fn(metrics, step)`` every :data:`LOG_EVERY` steps."""
    if iterations < 1 or batch_size < 1:
        raise ValueError(f"flow training needs iterations and batch_size >= 1, got {iterations} and {batch_size}")
    if cond is not None and len(cond) != len(x1):
        raise ValueError(f"flow training: {len(x1)} demonstrations but {len(cond)} contexts")
    device = next(model.parameters()).device
    x = torch.as_tensor(x1, dtype=torch.float32, device=device)
    c = None if cond is None else torch.as_tensor(cond, dtype=torch.float32, device=device)
    torch.manual_seed(seed)
    draw = torch.Generator().manual_seed(seed)
    opt = torch.optim.AdamW(model.parameters(), lr=lr, weight_decay=weight_decay)
    schedule = torch.optim.lr_scheduler.OneCycleLR(opt, max_lr=lr, total_steps=iterations)
    model.train()
    running, final = [], {}
    bar = progress_bar(range(1, iterations + 1), show=progress, desc="flow", unit="step", leave=False)
    for step in bar:
        idx = torch.randint(0, len(x), (batch_size,), generator=draw).to(device)
        _, loss = model(x[idx], None if c is None else c[idx])
        value = float(loss.detach())
        check_finite({"loss": value}, epoch=1, batch=step, lr=lr, lr_key="evaluate.flow.lr")
        opt.zero_grad(set_to_none=True)
        loss.backward()
        opt.step()
        schedule.step()
        running.append(value)
        if step % LOG_EVERY == 0 or step == iterations:
            final = {"train/loss": float(np.mean(running))}
            running = []
            if log_fn is not None:
                log_fn(final, step)
    model.eval()
    return final


def fit_flow(
    demo_traj: np.ndarray,
    demo_feats: np.ndarray,
    pair_feats: np.ndarray,
    s: FlowEvalConfig,
    *,
    seed: int,
    device: str,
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
