"""Simulated users: each user's persistent habits, kept across all their demonstrations."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation


@dataclass
class UserStyle:
    offset: np.ndarray  # (3,) where this user thinks the part is, relative to where it is
    scale: float  # how large this user's motions are (approach distance, press depth, angles)
    start: np.ndarray  # (3,) preferred start: x, distance in front (-y), z
    base_rotation: Rotation  # preferred gripper orientation
    mean_waypoints: float  # how many waypoints this user clicks ("speed")
    noise_pos: float  # metres
    noise_rot: float  # radians
    lets_go: bool  # releases a door handle at the end
    approach_height: float = 0.0  # metres: comes in this much above (+) or below the part's level
    close_lead: float = 0.0  # share of the last approach still to go when the gripper closes
    retreat: float = 1.0  # how far this user backs off at the end (a multiple of the usual)


# The crowd's typical user, whom ``user_style = 0`` makes everyone: start 8 cm in front,
# gripper yawed 55 degrees, about 7 clicks per demonstration.
_TYPICAL_YAW_DEG = 55.0
_TYPICAL_WAYPOINT_SHARE = 1.3 / 3.3  # the mean of the Beta(1.3, 2.0) draw below


def make_user(rng: np.random.Generator, spread: float = 1.0) -> UserStyle:
    """One simulated user's habits, kept across all their demonstrations.

    ``spread`` (``user_style``) scales how far each habit strays from the typical user's: 0
    makes every user the same, 1 is a crowd like the real one's. The draws do not depend on
    ``spread``, so one seed gives the same users, more or less alike.
    """
    yaw, pitch, roll = rng.uniform(-1.0, 1.0), rng.normal(0.0, 1.0), rng.normal(0.0, 1.0)
    offset, start = rng.normal(0.0, 1.0, 3), rng.normal(0.0, 1.0, 3)
    scale, share = rng.uniform(-1.0, 1.0), rng.beta(1.3, 2.0)
    noise_pos, noise_rot, lets_go = rng.uniform(0.0015, 0.004), rng.uniform(0.3, 1.5), rng.random() < 0.5
    height, lead, retreat = rng.normal(0.0, 1.0), rng.random(), rng.uniform(-1.0, 1.0)
    s = float(spread)
    return UserStyle(
        offset=s * 0.012 * offset,
        scale=float(max(0.3, 1.0 + s * 0.25 * scale)),
        start=np.array([s * 0.05 * start[0], max(0.02, 0.08 + s * 0.025 * start[1]), s * 0.05 * start[2]]),
        base_rotation=Rotation.from_euler(
            "ZYX", [_TYPICAL_YAW_DEG + s * 20.0 * yaw, s * 12.0 * pitch, s * 12.0 * roll], degrees=True
        ),
        mean_waypoints=float(3 + 11 * np.clip(_TYPICAL_WAYPOINT_SHARE + s * (share - _TYPICAL_WAYPOINT_SHARE), 0, 1)),
        noise_pos=float(noise_pos),
        noise_rot=float(np.deg2rad(noise_rot)),
        lets_go=bool(lets_go),
        approach_height=float(s * 0.015 * height),
        close_lead=float(min(0.9, s * 0.35 * lead)),
        retreat=float(max(0.2, 1.0 + s * 0.5 * retreat)),
    )
