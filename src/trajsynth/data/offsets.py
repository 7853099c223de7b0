"""Decoder features: waypoint offsets from the previous waypoint, and their inverse.

Thesis Section 5-2: the translation offset is ``p_{t+1} - p_t`` and the rotation offset
``q' = q_{t+1} * q_t^-1`` (Equation 5-3), so that ``q_{t+1} = q' * q_t``. The first step has a
zero translation and the identity rotation, as the thesis feeds for hallucination.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

from .records import GRIPPER, POSITION, QUATERNION

IDENTITY_QUAT = np.array([0.0, 0.0, 0.0, 1.0])


def make_sign_continuous(quats: np.ndarray) -> np.ndarray:
    """Flip quaternions along the last-but-one axis so consecutive ones have a non-negative dot.

    q and -q are one orientation; choosing the sign this way makes every rotation offset
    have ``w >= 0`` (the shorter way round), which keeps the offset distribution unimodal.
    Shape (..., T, 4) -> same shape.
    """
    q = np.array(quats, dtype=float, copy=True)
    for t in range(1, q.shape[-2]):
        dot = np.sum(q[..., t, :] * q[..., t - 1, :], axis=-1, keepdims=True)
        q[..., t, :] = np.where(dot < 0, -q[..., t, :], q[..., t, :])
    return q


def to_offsets(traj: np.ndarray) -> np.ndarray:
    """Absolute trajectory (T, 10) -> offsets (T, 10): gripper one-hot, d_position, d_quaternion.
    Batched over leading dimensions: (..., T, 10) -> (..., T, 10), each trajectory as alone.

    Row 0 holds the first gripper status, a zero translation and the identity rotation.
    """
    traj = np.asarray(traj, dtype=float)
    out = np.empty_like(traj)
    out[..., GRIPPER] = traj[..., GRIPPER]
    pos = traj[..., POSITION]
    quat = traj[..., QUATERNION]
    q = make_sign_continuous(quat / np.linalg.norm(quat, axis=-1, keepdims=True))
    out[..., 0, POSITION] = 0.0
    out[..., 1:, POSITION] = pos[..., 1:, :] - pos[..., :-1, :]
    out[..., 0, QUATERNION] = IDENTITY_QUAT
    if traj.shape[-2] > 1:
        later, earlier = q[..., 1:, :].reshape(-1, 4), q[..., :-1, :].reshape(-1, 4)
        d = (Rotation.from_quat(later) * Rotation.from_quat(earlier).inv()).as_quat()
        # Rotation.as_quat may return either sign: pick the one with w >= 0 (the short way).
        d = np.where(d[:, 3:] < 0, -d, d)
        out[..., 1:, QUATERNION] = d.reshape(*q.shape[:-2], q.shape[-2] - 1, 4)
    return out


def integrate_offsets(offsets: np.ndarray, start_position: np.ndarray, start_quat: np.ndarray) -> np.ndarray:
    """Offsets (..., T, 10) plus a start pose -> absolute trajectory (..., T, 10).

    Row 0's offset is ignored (the start pose is the first waypoint); rotation offsets are
    renormalised before they are applied, since a generated 4-vector need not be unit.
    Batched over leading dimensions.
    """
    offsets = np.asarray(offsets, dtype=float)
    lead = offsets.shape[:-2]
    T = offsets.shape[-2]
    flat = offsets.reshape(-1, T, offsets.shape[-1])
    B = flat.shape[0]
    start_position = np.broadcast_to(np.asarray(start_position, dtype=float), lead + (3,)).reshape(B, 3)
    start_quat = np.broadcast_to(np.asarray(start_quat, dtype=float), lead + (4,)).reshape(B, 4)
    out = np.empty((B, T, 10))
    out[:, :, GRIPPER] = flat[:, :, GRIPPER]
    out[:, 0, POSITION] = start_position
    out[:, 1:, POSITION] = start_position[:, None, :] + np.cumsum(flat[:, 1:, POSITION], axis=1)
    q = Rotation.from_quat(start_quat / np.linalg.norm(start_quat, axis=1, keepdims=True))
    out[:, 0, QUATERNION] = q.as_quat()
    for t in range(1, T):
        dq = flat[:, t, QUATERNION]
        norm = np.linalg.norm(dq, axis=1, keepdims=True)
        # A zero 4-vector has no direction: treat it as "no rotation" rather than NaN.
        dq = np.where(norm > 1e-12, dq / np.maximum(norm, 1e-12), IDENTITY_QUAT)
        q = Rotation.from_quat(dq) * q
        out[:, t, QUATERNION] = q.as_quat()
    out[:, :, QUATERNION] = make_sign_continuous(out[:, :, QUATERNION])
    return out.reshape(lead + (T, 10))
