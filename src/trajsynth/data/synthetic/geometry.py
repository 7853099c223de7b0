"""Part geometry: points on simple surfaces in the part's own frame (metres), one shape per
family, with the anchors its motions aim at, and Kinect-like noise."""

from __future__ import annotations

import numpy as np

from .vocabulary import VOCABULARY

# Look-alike part geometry (``family_overlap``): a part of the key family may be shaped like one
# of the value family (a lever that is a pull bar, a door handle that is a lever, a knob flat as
# a big button, a button tall as a knob, a trigger that is a short lever), so the point-cloud
# alone no longer tells the motion.
LOOKALIKE = {
    "pull_lever": "pull_door",
    "pull_door": "pull_lever",
    "rotate_knob": "press_button",
    "press_button": "rotate_knob",
    "squeeze_trigger": "pull_lever",
}


def _on_axis(axis: int, along: np.ndarray, u: np.ndarray, v: np.ndarray) -> np.ndarray:
    """(n, 3) points with ``along`` on ``axis`` and u, v on the other two axes in order."""
    out = np.empty((along.shape[0], 3))
    others = [a for a in range(3) if a != axis]
    out[:, axis], out[:, others[0]], out[:, others[1]] = along, u, v
    return out


def _frustum(rng, n, r_start, r_end, length, axis, centre):
    """Side of a cone frustum (a cylinder when the radii agree) along ``axis``."""
    s = rng.uniform(0.0, 1.0, n)
    radius = r_start + (r_end - r_start) * s
    angle = rng.uniform(0.0, 2 * np.pi, n)
    pts = _on_axis(axis, (s - 0.5) * length, radius * np.cos(angle), radius * np.sin(angle))
    return pts + centre


def _disc(rng, n, radius, axis, centre, inner=0.0):
    r = np.sqrt(rng.uniform(inner**2, radius**2, n))
    angle = rng.uniform(0.0, 2 * np.pi, n)
    return _on_axis(axis, np.zeros(n), r * np.cos(angle), r * np.sin(angle)) + centre


def _rectangle(rng, n, size_u, size_v, axis, centre):
    u = rng.uniform(-size_u / 2, size_u / 2, n)
    v = rng.uniform(-size_v / 2, size_v / 2, n)
    return _on_axis(axis, np.zeros(n), u, v) + centre


def _box(rng, n, size, centre):
    """Surface of an axis-aligned box, faces chosen by area."""
    size = np.asarray(size, float)
    areas = np.array([size[1] * size[2], size[0] * size[2], size[0] * size[1]])
    face_axis = rng.choice(3, size=n, p=areas / areas.sum())
    pts = rng.uniform(-0.5, 0.5, (n, 3)) * size
    side = rng.choice([-0.5, 0.5], size=n)
    pts[np.arange(n), face_axis] = side * size[face_axis]
    return pts + centre


def _split(rng, n, weights):
    """How many of ``n`` points each primitive gets, proportional to ``weights``."""
    w = np.asarray(weights, float)
    return rng.multinomial(n, w / w.sum())


def _nozzle(rng, n):
    """Downward cone frustum under a horizontal plate (the dispenser's underside)."""
    h, r_tip, r_top = rng.uniform(0.03, 0.06), rng.uniform(0.004, 0.009), rng.uniform(0.011, 0.018)
    plate = rng.uniform([0.06, 0.05], [0.10, 0.08])
    k = _split(rng, n, [0.55, 0.45])
    pts = np.concatenate(
        [
            _frustum(rng, k[0], r_tip, r_top, h, 2, [0.0, 0.0, h / 2]),
            _rectangle(rng, k[1], plate[0], plate[1], 2, [0.0, 0.01, h]),
        ]
    )
    return pts, {"target": np.zeros(3)}


def _button(rng, n):
    """A flat disc facing the robot (-y) with a thin rim, set in a small square panel."""
    r, depth = rng.uniform(0.006, 0.018), rng.uniform(0.003, 0.006)
    panel = rng.uniform(0.045, 0.07)
    k = _split(rng, n, [0.45, 0.15, 0.40])
    # The panel around the button, not behind it: draw plenty, keep those outside the rim.
    panel_pts = _rectangle(rng, 4 * k[2] + 8, panel, panel, 1, np.zeros(3))
    panel_pts = panel_pts[np.hypot(panel_pts[:, 0], panel_pts[:, 2]) > 1.1 * r][: k[2]]
    pts = np.concatenate(
        [
            _disc(rng, k[0] + k[2] - len(panel_pts), r, 1, [0.0, -depth, 0.0]),
            _frustum(rng, k[1], r, r, depth, 1, [0.0, -depth / 2, 0.0]),
            panel_pts,
        ]
    )
    return pts, {"target": np.array([0.0, -depth, 0.0])}


def _lever(rng, n):
    """A long bar sticking out towards the robot (-y) from a pivot hub, tilted up a little."""
    length, thick = rng.uniform(0.08, 0.14), rng.uniform(0.012, 0.022)
    tilt = np.deg2rad(rng.uniform(0.0, 15.0))
    k = _split(rng, n, [0.75, 0.25])
    bar = _box(rng, k[0], [thick, length, thick], [0.0, -length / 2, 0.0])
    c, s = np.cos(tilt), np.sin(tilt)
    bar = bar @ np.array([[1, 0, 0], [0, c, -s], [0, s, c]])  # tip (y < 0) goes up by the tilt
    hub = _frustum(rng, k[1], 0.016, 0.016, 0.04, 0, [0.0, 0.0, 0.0])
    grip = np.array([0.0, -(length - 0.015) * c, (length - 0.015) * s])
    return np.concatenate([bar, hub]), {"target": grip, "pivot": np.zeros(3)}


def _knob(rng, n):
    """A short cylinder along y facing the robot, with a grip ridge across its front face."""
    r, depth = rng.uniform(0.015, 0.03), rng.uniform(0.018, 0.035)
    k = _split(rng, n, [0.45, 0.30, 0.25])
    ridge = [2 * r * 0.9, 0.012, 0.008] if rng.random() < 0.5 else [0.008, 0.012, 2 * r * 0.9]
    pts = np.concatenate(
        [
            _frustum(rng, k[0], r, r, depth, 1, [0.0, -depth / 2, 0.0]),
            _disc(rng, k[1], r, 1, [0.0, -depth, 0.0]),
            _box(rng, k[2], ridge, [0.0, -depth - 0.006, 0.0]),
        ]
    )
    return pts, {"target": np.array([0.0, -depth, 0.0])}


def _trigger(rng, n):
    """A small plate curved in the y-z plane (concave to the robot) under the sprayer head."""
    h, width, bow = rng.uniform(0.03, 0.05), rng.uniform(0.015, 0.025), rng.uniform(0.008, 0.015)
    k = _split(rng, n, [0.6, 0.4])
    z = rng.uniform(-h / 2, h / 2, k[0])
    plate = np.stack([rng.uniform(-width / 2, width / 2, k[0]), -bow * (2 * z / h) ** 2, z], axis=1)
    head = _box(rng, k[1], [0.03, 0.06, 0.03], [0.0, 0.025, h / 2 + 0.02])
    return np.concatenate([plate, head]), {"target": np.zeros(3)}


def _door_handle(rng, n):
    """A horizontal bar along x on two standoffs in front of a door panel (y = 0)."""
    length, radius, gap = rng.uniform(0.10, 0.18), rng.uniform(0.007, 0.012), rng.uniform(0.03, 0.05)
    panel = rng.uniform([0.22, 0.18], [0.32, 0.28])
    k = _split(rng, n, [0.45, 0.45, 0.10])
    foot = np.where(rng.random(k[2]) < 0.5, -0.4, 0.4) * length
    standoffs = _frustum(rng, k[2], 0.006, 0.006, gap, 1, [0.0, -gap / 2, 0.0])
    standoffs[:, 0] += foot
    pts = np.concatenate(
        [
            _rectangle(rng, k[0], panel[0], panel[1], 1, [0.0, 0.0, 0.0]),
            _frustum(rng, k[1], radius, radius, length, 0, [0.0, -gap, 0.0]),
            standoffs,
        ]
    )
    hinge_side = rng.choice([-1.0, 1.0])  # the door swings about a vertical edge of the panel
    hinge = np.array([hinge_side * panel[0] / 2, 0.0, 0.0])
    return pts, {"target": np.array([0.0, -gap, 0.0]), "hinge": hinge}


_GEOMETRY = {
    "hold_below": _nozzle,
    "press_button": _button,
    "pull_lever": _lever,
    "rotate_knob": _knob,
    "squeeze_trigger": _trigger,
    "pull_door": _door_handle,
}


def _missing_anchors(rng, anchors: dict) -> dict:
    """Anchors a look-alike shape lacks for its family's motion: a lever's pivot behind the
    grip, a door's hinge to one side of it."""
    target = anchors["target"]
    out = dict(anchors)
    out.setdefault("pivot", target + np.array([0.0, 0.07, 0.0]))
    side = 1.0 if rng.random() < 0.5 else -1.0
    out.setdefault("hinge", target + np.array([side * rng.uniform(0.10, 0.15), 0.03, 0.0]))
    return out


def make_part_cloud(rng: np.random.Generator, family: str, n_points: int, colour: str, shape: str | None = None):
    """(n_points, 6) x, y, z, r, g, b of one part, centred on its mean, and its anchors.

    Anchors (same frame, after centring) are the points trajectories aim at: ``target``
    always, ``pivot`` for levers and ``hinge`` for doors. Kinect-like noise: 1.5 mm jitter and
    a few stray points. ``shape`` (a family) draws the geometry of another family, a
    look-alike part, with the anchors ``family``'s motion needs.
    """
    xyz, anchors = _GEOMETRY[shape or family](rng, n_points)
    anchors = _missing_anchors(rng, anchors)
    xyz = xyz + rng.normal(0.0, 0.0015, xyz.shape)
    n_stray = int(0.03 * n_points)
    if n_stray:
        stray = rng.choice(n_points, n_stray, replace=False)
        xyz[stray] += rng.uniform(-0.02, 0.02, (n_stray, 3))
    centre = xyz.mean(axis=0)
    xyz -= centre
    anchors = {name: p - centre for name, p in anchors.items()}
    rgb = np.clip(np.array(VOCABULARY.colours[colour]) + rng.normal(0.0, 12.0, (n_points, 3)), 0, 255).round()
    return np.concatenate([xyz, rgb], axis=1), anchors
