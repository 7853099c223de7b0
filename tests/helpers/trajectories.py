"""Trajectories whose DTW-MT is known by hand.

A trajectory that stands still at the part frame's origin has weight exp(0) = 1 at every
waypoint, so between two of them every cell of the DTW-MT cost matrix is the same number:

    d = (0 / ALPHA_T + angle / ALPHA_R) * (1 + BETA * gripper_mismatch)

and the mean cost along any path is d. With ALPHA_R = 3.75 degrees and BETA = 1, two still
trajectories whose yaws differ by 7.5 degrees are 2.0 apart, by 30 degrees 8.0, by 45 degrees
12.0, and a gripper mismatch doubles each.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

GRIPPER = {"open": 0, "close": 1, "hold": 2}


def quat_z(yaw_deg: float) -> np.ndarray:
    """(4,) x, y, z, w quaternion of a rotation by ``yaw_deg`` about z."""
    return Rotation.from_euler("z", yaw_deg, degrees=True).as_quat()


def still(yaw_deg: float = 0.0, steps: int = 5, gripper: str = "open", position=(0.0, 0.0, 0.0)) -> np.ndarray:
    """(steps, 10) trajectory holding one pose and one gripper status."""
    traj = np.zeros((steps, 10))
    traj[:, GRIPPER[gripper]] = 1.0
    traj[:, 3:6] = position
    traj[:, 6:10] = quat_z(yaw_deg)
    return traj


def with_statuses(statuses, yaw_deg: float = 0.0) -> np.ndarray:
    """(len(statuses), 10) still trajectory whose gripper status follows ``statuses``."""
    traj = still(yaw_deg, steps=len(statuses))
    traj[:, :3] = 0.0
    for t, s in enumerate(statuses):
        traj[t, GRIPPER[s]] = 1.0
    return traj


def path(positions, yaw_deg: float = 0.0, gripper: str = "open") -> np.ndarray:
    """(len(positions), 10) trajectory through ``positions`` (metres) at one orientation."""
    positions = np.asarray(positions, dtype=float)
    traj = still(yaw_deg, steps=len(positions), gripper=gripper)
    traj[:, 3:6] = positions
    return traj
