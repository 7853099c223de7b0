"""Measures that a trajectory standing still cannot game (beside DTW-MT and accuracy).

- The interaction pose: the waypoint closest to the object part (smallest |p| in the part
  frame), where the manipulation happens; DTW-MT's own distance weights favour it. A method is
  scored by how far its interaction pose is from the expert's: translation in cm and rotation
  in degrees. A trajectory that never leaves its start is judged by its start, usually far
  from the part.
- Gripper-sequence agreement: the share of waypoints whose gripper status equals the
  expert's at the same index (both at the decoder's resolution).
"""

from __future__ import annotations

import numpy as np

from ..data.records import GRIPPER, POSE, POSITION
from .dtw import rotation_angle


def interaction_index(trajs: np.ndarray) -> np.ndarray:
    """Index of the waypoint closest to the part frame's origin: (..., T, 10) -> (...,)."""
    return np.argmin(np.linalg.norm(np.asarray(trajs)[..., POSITION], axis=-1), axis=-1)


def interaction_pose(trajs: np.ndarray) -> np.ndarray:
    """The interaction waypoint's pose (..., 7): position then quaternion."""
    trajs = np.asarray(trajs, dtype=float)
    idx = interaction_index(trajs)[..., None, None]  # (..., 1, 1)
    return np.take_along_axis(trajs, idx, axis=-2)[..., 0, POSE]


def interaction_error(trajs: np.ndarray, experts: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(translation error in cm, rotation error in degrees) of each trajectory's interaction pose
    against its expert's. trajs (n, [S,] T, 10), experts (n, T', 10) -> two (n, [S]) arrays."""
    a = interaction_pose(trajs)
    b = interaction_pose(experts)
    if a.ndim == 3:  # (n, S, 7): several samples per expert
        b = b[:, None, :]
    b = np.broadcast_to(b, a.shape)
    translation_cm = 100.0 * np.linalg.norm(a[..., :3] - b[..., :3], axis=-1)
    rotation_deg = np.degrees(rotation_angle(a[..., 3:], b[..., 3:]))
    return translation_cm, rotation_deg


def gripper_agreement(trajs: np.ndarray, experts: np.ndarray) -> np.ndarray:
    """Share of waypoints with the expert's gripper status: trajs (n, [S,] T, 10) and experts
    (n, T, 10) of the same length T -> (n, [S])."""
    g = np.argmax(np.asarray(trajs)[..., GRIPPER], axis=-1)  # (n, [S,] T)
    e = np.argmax(np.asarray(experts)[..., GRIPPER], axis=-1)  # (n, T)
    if g.shape[-1] != e.shape[-1]:
        raise ValueError(f"gripper_agreement: need trajectories of one length, got {g.shape[-1]} and {e.shape[-1]}")
    if g.ndim == 3:
        e = e[:, None, :]
    return (g == e).mean(axis=-1)
