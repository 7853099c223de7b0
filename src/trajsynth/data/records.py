"""In-memory records of a raw Robobarista-style dataset, shared by every reader and writer.

A trajectory array always has shape (n, 10):
``[open, close, hold, tx, ty, tz, qx, qy, qz, qw]`` per waypoint, a one-hot gripper
status then the absolute pose in the object-part frame (metres, unit quaternion x y z w).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

GRIPPER_STATES = ("open", "close", "hold")
N_FEATURES = 10
GRIPPER = slice(0, 3)
POSITION = slice(3, 6)
QUATERNION = slice(6, 10)
POSE = slice(3, 10)  # position then quaternion: what a start pose is


@dataclass
class PartCloud:
    """The segmented point-cloud of one object part."""

    object_id: str  # e.g. "obj001"
    part_id: str  # e.g. "part1"; unique within its object
    points: np.ndarray  # (k, 3) xyz in metres, or (k, 6) xyz + rgb


@dataclass
class Pair:
    """A point-cloud/language pair: one manual step (part + instruction) of an object."""

    object_id: str
    part_id: str
    step: int  # index of the step in the object's manual
    instruction: str
    family: str | None = None  # task family where known (synthetic data), else None


@dataclass
class Demonstration:
    """One crowd-sourced demonstration of a pair, at its raw (variable) resolution."""

    uuid: str  # file name in user_input/
    object_id: str
    part_id: str
    step: int  # which manual step (pair) it demonstrates
    waypoints: np.ndarray  # (n, 10), n >= 2
    user: str | None = None
    family: str | None = None
    source_file: str | None = None  # path it was read from, for messages


@dataclass
class RawDataset:
    """Everything in a raw dataset folder, plus what the reader skipped."""

    clouds: list[PartCloud]
    pairs: list[Pair]
    demos: list[Demonstration]
    folds: dict[str, int] | None = None  # object_id -> fold, from folds.json
    skipped: list[dict] = field(default_factory=list)  # {"file", "line", "reason"} per skipped demo


def gripper_one_hot(status: str) -> np.ndarray:
    """(3,) one-hot of a gripper status name."""
    out = np.zeros(3)
    out[GRIPPER_STATES.index(status)] = 1.0
    return out
