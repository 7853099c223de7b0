"""Teacher forcing measured: each demonstration's next waypoints predicted from its true
previous ones, as absolute trajectories, and their translation error and DTW-MT (the training
curves' ``*/rmse_trans``, ``*/dtw_mt_tf``, ``*/accuracy_tf``)."""

from __future__ import annotations

import numpy as np
import torch
from scipy.spatial.transform import Rotation

from ..data.contexts import Contexts
from ..data.processed import ProcessedDataset
from ..data.records import GRIPPER, POSITION, QUATERNION
from ..metrics import ACCURACY_THRESHOLD_TEACHER_FORCED, accuracy, dtw_mt, translation_rmse
from ..models.decoder import build_context
from .decoder_training import teacher_forced_predictions


def demo_contexts(ctx: Contexts, demo_ids: np.ndarray, variant: str) -> torch.Tensor | None:
    """(n, C) context of each demonstration: its pair's embedding and its own start pose."""
    if variant == "none":
        return None
    emb, pose = ctx.demo_context(demo_ids)
    return build_context(
        torch.as_tensor(emb), torch.as_tensor(pose, dtype=torch.float32), variant, embedding_dim=emb.shape[1]
    )


def teacher_forced_trajectories(pred: np.ndarray, true: np.ndarray) -> np.ndarray:
    """Absolute trajectories of teacher-forced predictions: waypoint t+1 is the true waypoint t
    moved by the predicted (de-normalised) offset. pred (B, T-1, 10), true (B, T, 10)."""
    out = true.copy()
    out[:, 1:, GRIPPER] = pred[..., GRIPPER]
    out[:, 1:, POSITION] = true[:, :-1, POSITION] + pred[..., POSITION]
    dq = pred[..., QUATERNION].reshape(-1, 4)
    norm = np.linalg.norm(dq, axis=1, keepdims=True)
    dq = np.where(norm > 1e-12, dq / np.maximum(norm, 1e-12), [0, 0, 0, 1.0])
    q = Rotation.from_quat(dq) * Rotation.from_quat(true[:, :-1, QUATERNION].reshape(-1, 4))
    out[:, 1:, 6:10] = q.as_quat().reshape(pred.shape[0], -1, 4)
    return out


def teacher_forced_metrics(
    model, ds: ProcessedDataset, ctx: Contexts, variant: str, split: str, idx: np.ndarray | None = None
) -> dict:
    """Translation RMSE (m) and DTW-MT / accuracy (< 2) of teacher-forced predictions on the
    demonstrations ``idx`` (default: the whole split)."""
    idx = ds.split_index(split) if idx is None else idx
    if len(idx) == 0:
        return {}
    pred = ds.denormalise(
        teacher_forced_predictions(model, ds.dec_inputs[idx], demo_contexts(ctx, idx, variant)).cpu().numpy()
    )
    true_off = ds.denormalise(ds.dec_inputs[idx])[:, 1:]
    trajs = teacher_forced_trajectories(pred, ds.traj25[idx])
    d = np.array([dtw_mt(p, t) for p, t in zip(trajs, ds.traj25[idx])])
    return {
        f"{split}/rmse_trans": translation_rmse(pred[..., POSITION], true_off[..., POSITION]),
        f"{split}/dtw_mt_tf": float(d.mean()),
        f"{split}/accuracy_tf": accuracy(d, ACCURACY_THRESHOLD_TEACHER_FORCED),
    }
