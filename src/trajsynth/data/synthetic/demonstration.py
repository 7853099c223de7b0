"""One raw demonstration: a family's keyframes densified, then sampled like a user clicking
waypoints, noised, sometimes sloppy, and turned with the part."""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation, Slerp

from ..records import gripper_one_hot
from .keyframes import KEYFRAMES
from .users import UserStyle

POSITION_LIMIT = 0.48  # metres; real positions lie within about -0.46..0.38
SLOPPY_KINDS = ("noisy", "detour", "no_retreat")


def _densify(keys: list, n_target: int):
    """Dense path through the keyframes: positions linear, orientations slerped.

    Returns positions (M, 3), quaternions (M, 4), statuses (M,) and which samples are
    keyframes (M,). A sample between keyframes i and i+1 has keyframe i's status; a keyframe
    has its own, so a gripper change sits exactly on a keyframe (its own waypoint).
    """
    pos = np.array([k.pos for k in keys])  # (K, 3)
    rots = Rotation.concatenate([k.rot for k in keys])
    lengths = np.linalg.norm(np.diff(pos, axis=0), axis=1)
    angles = (rots[1:] * rots[:-1].inv()).magnitude()
    weight = lengths / 0.01 + angles / np.deg2rad(5) + 0.5  # the 1 cm / 5 degree steps of the loader
    per_segment = np.maximum(1, np.ceil(weight / weight.sum() * n_target)).astype(int)
    params = np.concatenate([i + np.arange(m) / m for i, m in enumerate(per_segment)] + [[len(keys) - 1.0]])
    key_index = np.floor(params).astype(int)
    frac = (params - key_index)[:, None]
    nxt = np.minimum(key_index + 1, len(keys) - 1)
    dense_pos = pos[key_index] * (1 - frac) + pos[nxt] * frac
    dense_quat = Slerp(np.arange(len(keys)), rots)(params).as_quat()
    status = np.array([keys[i].status for i in key_index])
    return dense_pos, dense_quat, status, frac[:, 0] == 0.0


def _pick_waypoints(rng, status: np.ndarray, is_key: np.ndarray, n: int) -> np.ndarray:
    """Indices of ``n`` raw waypoints: the start, every gripper change, the end, then clicks.

    A user clicks corners (keyframes) more often than points along a straight move.
    """
    changes = [0] + list(np.flatnonzero(status[1:] != status[:-1]) + 1)
    must = changes + ([len(status) - 1] if len(status) - 1 not in changes else [])
    if n <= len(must):
        return np.array(sorted(must[:n]))
    rest = np.setdiff1d(np.arange(len(status)), must)
    w = np.where(is_key[rest], 6.0, 1.0)
    extra = rng.choice(rest, size=min(n - len(must), len(rest)), replace=False, p=w / w.sum())
    return np.sort(np.concatenate([must, extra])).astype(int)


def _rotate_quats(rng, quats: np.ndarray, sigma: float) -> np.ndarray:
    noise = Rotation.from_rotvec(rng.normal(0.0, sigma, (len(quats), 3)))
    return (noise * Rotation.from_quat(quats)).as_quat()


def _sign_continuous(quats: np.ndarray) -> np.ndarray:
    """Unit quaternions, the first with w >= 0, each on the same side as the one before."""
    q = quats / np.linalg.norm(quats, axis=1, keepdims=True)
    if q[0, 3] < 0:
        q[0] = -q[0]
    for t in range(1, len(q)):
        if q[t] @ q[t - 1] < 0:
            q[t] = -q[t]
    return q


def make_demonstration(
    rng: np.random.Generator,
    family: str,
    anchors: dict,
    task: dict,
    style: UserStyle,
    n_waypoints: int,
    max_waypoints: int,
    sloppy: str | None = None,
    pose: Rotation | None = None,
) -> np.ndarray:
    """One raw demonstration (n, 10): keyframes of the family, densified, sampled, noised.

    ``sloppy`` is None or one of SLOPPY_KINDS: large noise, a wrong detour through a point
    5-15 cm off the path, or a demonstration that stops before the final retreat. ``pose``
    turns the whole demonstration with its part (``part_pose_spread``): keyframes are made in
    the part's own frame, facing the robot.
    """
    keys = KEYFRAMES[family](rng, style, anchors, task)
    if sloppy == "no_retreat":
        keys = [k for k in keys if not k.retreat]
    pos, quat, status, is_key = _densify(keys, max(40, 2 * max_waypoints))
    idx = _pick_waypoints(rng, status, is_key, n_waypoints)
    pos, quat, status = pos[idx], quat[idx], status[idx]
    noise_pos, noise_rot = style.noise_pos, style.noise_rot
    if sloppy == "noisy":
        noise_pos, noise_rot = rng.uniform(0.015, 0.03), np.deg2rad(rng.uniform(8, 15))
    pos = pos + rng.normal(0.0, noise_pos, pos.shape)
    quat = _rotate_quats(rng, quat, noise_rot)
    if sloppy == "detour" and len(pos) >= 3:
        # A wrong waypoint replaces one in the middle that is not a gripper change.
        inner = [i for i in range(1, len(pos) - 1) if status[i] == status[i - 1]]
        i = int(rng.choice(inner)) if inner else int(rng.integers(1, len(pos)))
        direction = rng.normal(size=3)
        detour = 0.5 * (pos[i - 1] + pos[i]) + direction / np.linalg.norm(direction) * rng.uniform(0.05, 0.15)
        pos = np.insert(pos, i, detour, axis=0)
        quat = np.insert(quat, i, quat[i - 1], axis=0)
        status = np.insert(status, i, status[i - 1])
        if len(pos) > max_waypoints:  # drop a plain waypoint to stay within the limit
            plain = [j for j in range(1, len(pos) - 1) if j != i and status[j] == status[j - 1]]
            if plain:
                j = int(rng.choice(plain))
                pos, quat, status = np.delete(pos, j, 0), np.delete(quat, j, 0), np.delete(status, j)
            else:
                pos, quat, status = np.delete(pos, i, 0), np.delete(quat, i, 0), np.delete(status, i)
    if pose is not None:
        pos, quat = pose.apply(pos), (pose * Rotation.from_quat(quat)).as_quat()
    pos = np.clip(pos, -POSITION_LIMIT, POSITION_LIMIT)
    grip = np.stack([gripper_one_hot(s) for s in status])
    return np.concatenate([grip, pos, _sign_continuous(quat)], axis=1)
