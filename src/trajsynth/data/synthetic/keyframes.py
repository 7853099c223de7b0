"""Keyframes of one demonstration per family: where the gripper goes, how it turns and when it
opens or closes, in the part's own frame (the part facing the robot along +y)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation, Slerp


@dataclass
class Keyframe:
    pos: np.ndarray  # (3,)
    rot: Rotation
    status: str  # gripper status from this keyframe on
    retreat: bool = False  # part of the final move away (dropped by sloppy "no retreat" demos)


def _small_rotation(rng, max_angle: float) -> Rotation:
    axis = rng.normal(size=3)
    return Rotation.from_rotvec(axis / np.linalg.norm(axis) * rng.uniform(0.0, max_angle))


def _start_keys(rng, style, near: np.ndarray, rot: Rotation, status: str) -> list:
    """The approach from the user's start, some 10-25 cm in front, to ``near``: a gentle curve."""
    start = near + np.array([style.start[0], -style.start[1] * style.scale, style.start[2]])
    start = start + rng.normal(0.0, 0.02, 3)
    start_rot = _small_rotation(rng, 0.4) * rot
    bend = np.array([0.0, 0.0, rng.normal(0.0, 0.02)]) + rng.normal(0.0, 0.01, 3)
    mid = 0.5 * (start + near) + 0.3 * bend
    return [Keyframe(start, start_rot, status), Keyframe(mid, Rotation.concatenate([start_rot, rot]).mean(), status)]


def _hold_below_keys(rng, style, anchors, task):
    tip = anchors["target"] + style.offset
    # How far below the nozzle is this user's habit (approach_height), but always below it.
    depth = np.clip(rng.uniform(0.05, 0.09) - style.approach_height, 0.035, 0.15)
    end = tip + np.array([rng.normal(0, 0.005), -rng.uniform(0.02, 0.04), -depth])
    start = end + np.array(
        [
            style.start[0] + rng.normal(0, 0.03),
            -(style.start[1] * style.scale + rng.uniform(0.0, 0.06)),
            style.start[2] - rng.uniform(0.0, 0.04),
        ]
    )
    # One smooth quadratic Bezier: forward first, rising under the nozzle at the end.
    ctrl = np.array([end[0] + rng.normal(0, 0.02), start[1] + 0.7 * (end[1] - start[1]), start[2]])
    end_rot = style.base_rotation * _small_rotation(rng, 0.08)
    start_rot = _small_rotation(rng, 0.15) * end_rot
    t = np.linspace(0.0, 1.0, 6)
    points = (1 - t[:, None]) ** 2 * start + 2 * ((1 - t) * t)[:, None] * ctrl + t[:, None] ** 2 * end
    rots = Slerp([0, 1], Rotation.concatenate([start_rot, end_rot]))(t)
    return [Keyframe(p, r, "hold") for p, r in zip(points, rots)]


def _press_button_keys(rng, style, anchors, task):
    face = anchors["target"] + style.offset
    rot = style.base_rotation * _small_rotation(rng, 0.1)
    before = face + np.array([0.0, -rng.uniform(0.02, 0.05), style.approach_height])
    pressed = face + np.array([0.0, rng.uniform(0.005, 0.015) * style.scale, 0.0])
    back = before + rng.normal(0.0, 0.005, 3)
    away = back + np.array([rng.normal(0, 0.01), -rng.uniform(0.04, 0.1) * style.retreat, rng.normal(0, 0.02)])
    return _start_keys(rng, style, before, rot, "close") + [
        Keyframe(before, rot, "close"),
        Keyframe(pressed, rot, "close"),
        Keyframe(back, rot, "close", retreat=True),
        Keyframe(away, _small_rotation(rng, 0.2) * rot, "close", retreat=True),
    ]


def _arc_keys(rng, centre, axis, grip, rot, angle, n_steps, status, wobble=0.0):
    """Keyframes of the grip point and gripper turning by ``angle`` about ``axis`` through ``centre``."""
    keys = []
    for s in np.linspace(0.0, 1.0, n_steps + 1)[1:]:
        turn = Rotation.from_rotvec(np.asarray(axis, float) * angle * s)
        keys.append(Keyframe(centre + turn.apply(grip - centre) + rng.normal(0.0, wobble, 3), turn * rot, status))
    return keys


def _grasp_keys(rng, style, grip, rot):
    """Open approach to just in front of ``grip`` (at the user's height), then close on it; a
    user with a ``close_lead`` closes the gripper before reaching it."""
    before = grip + np.array([0.0, -rng.uniform(0.03, 0.06), rng.uniform(0.0, 0.02) + style.approach_height])
    lead = min(0.9, style.close_lead * rng.uniform(0.5, 1.5))
    keys = _start_keys(rng, style, before, rot, "open") + [Keyframe(before, rot, "open")]
    if lead > 0.05:
        keys.append(Keyframe(grip + lead * (before - grip), rot, "close"))
    return keys + [Keyframe(grip, rot, "close")]


def _release_keys(rng, style, last: Keyframe, up: float = 0.03):
    """Open at the last pose, then move back towards the robot (and a little up)."""
    away = last.pos + np.array([rng.normal(0, 0.01), -rng.uniform(0.05, 0.1) * style.retreat, rng.uniform(0.0, up)])
    return [Keyframe(last.pos, last.rot, "open"), Keyframe(away, last.rot, "open", retreat=True)]


def _pull_lever_keys(rng, style, anchors, task):
    grip = anchors["target"] + style.offset
    rot = style.base_rotation * _small_rotation(rng, 0.1)
    angle = np.deg2rad(rng.uniform(20, 40)) * style.scale
    pivot = anchors["pivot"] + style.offset
    if task.get("push"):
        # A push-down lever (stapler, pump): pressed from above with the gripper closed, no
        # grasp, like a button (``family_overlap``).
        top = grip + np.array([0.0, 0.0, 0.012])
        above = top + np.array([0.0, -rng.uniform(0.0, 0.02), rng.uniform(0.03, 0.06) + abs(style.approach_height)])
        # The tip (y < pivot) goes down: a positive rotation about +x.
        arc = _arc_keys(rng, pivot, [1.0, 0.0, 0.0], top, rot, angle, 3, "close")
        away = arc[-1].pos + np.array(
            [rng.normal(0, 0.01), -rng.uniform(0.04, 0.08) * style.retreat, rng.uniform(0.02, 0.05)]
        )
        return (
            _start_keys(rng, style, above, rot, "close")
            + [Keyframe(above, rot, "close"), Keyframe(top, rot, "close")]
            + arc
            + [Keyframe(away, arc[-1].rot, "close", retreat=True)]
        )
    # The tip (y < pivot) goes down: a positive rotation about +x.
    arc = _arc_keys(rng, pivot, [1.0, 0.0, 0.0], grip, rot, angle, 3, "close")
    return _grasp_keys(rng, style, grip, rot) + arc[:-1] + _release_keys(rng, style, arc[-1])


def _rotate_knob_keys(rng, style, anchors, task):
    grip = anchors["target"] + style.offset + np.array([0.0, 0.005, 0.0])
    rot = style.base_rotation * _small_rotation(rng, 0.1)
    # At most 170 degrees: a half turn would make the direction ambiguous.
    angle = task["direction"] * np.deg2rad(min(170.0, rng.uniform(90, 160) * style.scale))
    steps = int(np.ceil(abs(angle) / np.deg2rad(30)))  # short steps so slerp turns the right way
    arc = _arc_keys(rng, grip, [0.0, 1.0, 0.0], grip, rot, angle, steps, "close", wobble=0.002)
    return _grasp_keys(rng, style, grip, rot) + arc[:-1] + _release_keys(rng, style, arc[-1])


def _squeeze_trigger_keys(rng, style, anchors, task):
    grip = anchors["target"] + style.offset
    rot = style.base_rotation * _small_rotation(rng, 0.1)
    keys = _grasp_keys(rng, style, grip, rot)
    for _ in range(task["squeezes"]):
        depth = rng.uniform(0.01, 0.02) * style.scale
        squeeze = Rotation.from_rotvec([rng.uniform(0.05, 0.15), 0.0, 0.0]) * rot
        keys += [
            Keyframe(grip + [0.0, depth, -0.003], squeeze, "close"),
            Keyframe(grip + rng.normal(0, 0.002, 3), rot, "close"),
        ]
    return keys[:-1] + _release_keys(rng, style, keys[-1])


def _pull_door_keys(rng, style, anchors, task):
    grip = anchors["target"] + style.offset
    rot = style.base_rotation * _small_rotation(rng, 0.1)
    hinge = anchors["hinge"] + style.offset
    # Pull the handle towards the robot (-y): about +z when the hinge is at +x, else -z.
    sign = 1.0 if hinge[0] > grip[0] else -1.0
    angle = np.deg2rad(rng.uniform(30, 70)) * style.scale
    arc = _arc_keys(rng, hinge, [0.0, 0.0, sign], grip, rot, angle, 3, "close", wobble=0.003)
    keys = _grasp_keys(rng, style, grip, rot) + arc
    return keys[:-1] + _release_keys(rng, style, keys[-1]) if style.lets_go else keys


KEYFRAMES = {  # family -> keyframes(rng, style, anchors, task)
    "hold_below": _hold_below_keys,
    "press_button": _press_button_keys,
    "pull_lever": _pull_lever_keys,
    "rotate_knob": _rotate_knob_keys,
    "squeeze_trigger": _squeeze_trigger_keys,
    "pull_door": _pull_door_keys,
}
