"""Trajectory interpolation and fixed-length resampling (Robobarista / DME preprocessing).

Raw demonstrations have 3 to 20 waypoints. As in the DME reproduction (thesis Sections 4-1-3
and 5-2): insert waypoints every 1 cm / 5 degrees between consecutive waypoints (linear
positions, slerp quaternions), keep every gripper change as its own waypoint, then keep one
waypoint per window of that dense sequence (the gripper change where a window has one), and
pad sequences shorter than the target by repeating their first waypoint.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation, Slerp

from .offsets import make_sign_continuous
from .records import GRIPPER, POSITION, QUATERNION


def rotation_angles(q_a: np.ndarray, q_b: np.ndarray) -> np.ndarray:
    """Angle in radians of the rotation between unit quaternions, rows of (n, 4)."""
    dot = np.clip(np.abs(np.sum(q_a * q_b, axis=-1)), 0.0, 1.0)
    return 2.0 * np.arccos(dot)


def densify(waypoints: np.ndarray, step_m: float = 0.01, step_deg: float = 5.0) -> tuple[np.ndarray, np.ndarray]:
    """Interpolate a (n, 10) trajectory so no step exceeds ``step_m`` or ``step_deg``.

    Returns the dense (L, 10) trajectory and a boolean (L,) mask of gripper changes. Points
    inserted between a and b keep a's gripper status; b keeps its own (the gripper acts on
    arrival), so a change is always a waypoint of its own.
    """
    wp = np.asarray(waypoints, dtype=float)
    quats = make_sign_continuous(wp[:, QUATERNION] / np.linalg.norm(wp[:, QUATERNION], axis=1, keepdims=True))
    grip = np.argmax(wp[:, GRIPPER], axis=1)
    rows, changes = [np.concatenate([wp[0, GRIPPER], wp[0, POSITION], quats[0]])[None]], [np.array([False])]
    step_rad = np.deg2rad(step_deg)
    for i in range(len(wp) - 1):
        pa, pb = wp[i, POSITION], wp[i + 1, POSITION]
        qa, qb = quats[i], quats[i + 1]
        k = int(max(1, np.ceil(np.linalg.norm(pb - pa) / step_m - 1e-9),
                    np.ceil(rotation_angles(qa, qb) / step_rad - 1e-9)))
        f = np.arange(1, k + 1) / k  # (k,) fractions of the segment, ending at b
        seg = np.empty((k, 10))
        seg[:, POSITION] = pa + f[:, None] * (pb - pa)
        seg[:, QUATERNION] = Slerp([0.0, 1.0], Rotation.from_quat([qa, qb]))(f).as_quat()
        seg[:, GRIPPER] = wp[i, GRIPPER]
        seg[-1, GRIPPER] = wp[i + 1, GRIPPER]
        seg[-1, QUATERNION] = qb  # exactly b, not slerp's rounding of it
        seg[-1, POSITION] = pb
        change = np.zeros(k, dtype=bool)
        change[-1] = grip[i + 1] != grip[i]
        rows.append(seg)
        changes.append(change)
    dense = np.concatenate(rows)
    dense[:, QUATERNION] = make_sign_continuous(dense[:, QUATERNION])
    return dense, np.concatenate(changes)


def resample_windows(dense: np.ndarray, changes: np.ndarray, n: int) -> np.ndarray:
    """Keep ``n`` waypoints of a dense (L, 10) trajectory: one per window, gripper changes first.

    Each window's waypoint is the one at the evenly spaced position (so the first and last
    waypoints are kept) unless the window holds a gripper change, which then wins. Shorter
    sequences are padded at the front by repeating their first waypoint.
    """
    L = len(dense)
    if L <= n:
        return np.concatenate([np.repeat(dense[:1], n - L, axis=0), dense])
    targets = np.round(np.linspace(0, L - 1, n)).astype(int)
    keep = np.empty(n, dtype=int)
    for i, window in enumerate(np.array_split(np.arange(L), n)):
        in_window = window[changes[window]]
        keep[i] = in_window[0] if len(in_window) else np.clip(targets[i], window[0], window[-1])
    return dense[keep]


def resample(waypoints: np.ndarray, n: int, step_m: float = 0.01, step_deg: float = 5.0) -> np.ndarray:
    """Raw (m, 10) trajectory -> (n, 10): densify, then one waypoint per window."""
    dense, changes = densify(waypoints, step_m, step_deg)
    return resample_windows(dense, changes, n)
