"""Trajectory interpolation and fixed-length resampling.

Raw demonstrations have 3 to 20 waypoints. First insert waypoints every 1 cm / 5 degrees
between consecutive waypoints (linear positions, slerp quaternions), keeping every gripper
change as its own waypoint (:func:`densify`, as the DME reproduction does, thesis 4-1-3 and
5-2). Then bring the path to a fixed number of waypoints by interpolating evenly along its arc
length (:func:`resample_arclength`), with each gripper change on a waypoint of its own at its
place. Nothing is padded: the DME export (and our first version) repeated the first waypoint
of short sequences, which left a third of the real 25-waypoint trajectories with about ten
identical leading copies, a stationary prefix that a model standing still scores well on.
A demonstration that truly stands still stays still; nothing else gets repeated waypoints.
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
        k = int(
            max(1, np.ceil(np.linalg.norm(pb - pa) / step_m - 1e-9), np.ceil(rotation_angles(qa, qb) / step_rad - 1e-9))
        )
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


def arc_length(dense: np.ndarray, step_m: float = 0.01, step_deg: float = 5.0) -> np.ndarray:
    """Cumulative arc length (L,) of a (L, 10) path, in steps: 1 cm of translation and 5 degrees
    of rotation count the same (the densify resolution), combined as sqrt(dp^2 + da^2)."""
    dp = np.linalg.norm(np.diff(dense[:, POSITION], axis=0), axis=1) / step_m
    da = rotation_angles(dense[:-1, QUATERNION], dense[1:, QUATERNION]) / np.deg2rad(step_deg)
    return np.concatenate([[0.0], np.cumsum(np.hypot(dp, da))])


def _place_changes(s: np.ndarray, change_idx: np.ndarray, n: int) -> dict[int, int]:
    """Give every gripper change (dense index) the free sample nearest to it along the path:
    {sample index: dense index}, in path order. Sample 0 stays the start waypoint and sample
    n - 1 the end one: only a change at the end of the path (no motion after it) may take it."""
    targets = np.linspace(0.0, s[-1], n)
    free = np.ones(n, dtype=bool)
    free[0] = False
    taken = []
    for c in change_idx:
        at_end = s[c] >= s[-1]  # the end sample sits on this change anyway
        cand = np.flatnonzero(free if at_end else free[:-1])
        if not cand.size:
            break  # more changes than samples: the later ones cannot be kept
        i = int(cand[np.argmin(np.abs(targets[cand] - s[c]))])
        free[i] = False
        taken.append(i)
    # nearest-free choices can cross; the changes keep their order along the path
    return dict(zip(sorted(taken), change_idx[: len(taken)].tolist()))


def resample_arclength(
    dense: np.ndarray, changes: np.ndarray, n: int, step_m: float = 0.01, step_deg: float = 5.0
) -> np.ndarray:
    """(L, 10) dense path -> (n, 10) waypoints evenly spaced along its arc length.

    The first and last waypoints are the path's ends. Every gripper change gets a waypoint of
    its own at its place (the nearest sample moves onto it) and the samples between two such
    anchors are spread evenly between them. Positions are interpolated linearly, orientations
    by slerp, between the dense points around each sample; a sample's gripper status is the
    one after the last change at or before it.
    """
    dense = np.asarray(dense, dtype=float)
    s = arc_length(dense, step_m, step_deg)
    fixed = _place_changes(s, np.flatnonzero(changes), n)
    anchors = {0: 0.0, n - 1: s[-1], **{i: s[c] for i, c in fixed.items()}}
    keys = sorted(anchors)
    sample_s = np.interp(np.arange(n), keys, [anchors[k] for k in keys])  # (n,) even between anchors
    grip = np.argmax(dense[:, GRIPPER], axis=1)
    status = np.full(n, grip[0])
    for i, c in fixed.items():
        status[i:] = grip[c]
    out = np.empty((n, 10))
    out[:, GRIPPER] = np.eye(3)[status]
    if s[-1] <= 0:  # the demonstration stands still: so does its resampling
        out[:, POSITION], out[:, QUATERNION] = dense[0, POSITION], dense[0, QUATERNION]
        return out
    # points at the same arc length are the same pose: keep the first, so the keys increase
    first = np.concatenate([[True], np.diff(s) > 0])
    s_u, p_u, q_u = s[first], dense[first][:, POSITION], dense[first][:, QUATERNION]
    out[:, POSITION] = np.stack([np.interp(sample_s, s_u, p_u[:, k]) for k in range(3)], axis=1)
    out[:, QUATERNION] = make_sign_continuous(Slerp(s_u, Rotation.from_quat(q_u))(sample_s).as_quat())
    return out


def resample(waypoints: np.ndarray, n: int, step_m: float = 0.01, step_deg: float = 5.0) -> np.ndarray:
    """Raw (m, 10) trajectory -> (n, 10): densify, then interpolate evenly along the arc length."""
    dense, changes = densify(waypoints, step_m, step_deg)
    return resample_arclength(dense, changes, n, step_m, step_deg)
