"""Writer of the raw Robobarista layout (spec/robobarista.md, "On-disk layout").

Synthetic data goes through the same files as the real dataset, so one parser
(``raw_reader.read_raw_dataset``) reads both:

```
<root>/folds.json                           {"obj001": 1, ...}  (only when ds.folds is set)
<root>/objNNN/manual_objNNN.yaml            {"steps": [[<part_id>, "<instruction>"], ...]}
<root>/objNNN/pointcloud_objNNN_<part_id>   CSV, no header: x,y,z (6 decimals), then r,g,b (integers)
<root>/objNNN/user_input/<user>.yaml        {"entries": {"demo1": {"part", "uuid", "step", "user", "family"}}}
<root>/objNNN/user_input/<uuid>             one demonstration, one item a line
```

A demonstration file has a gripper action line (``"open"``, ``"close"`` or ``"hold 0.3 0.1"``)
before the first waypoint and wherever the status changes, and a waypoint line
``[x, y, z, qx, qy, qz, qw]`` (9 decimals) per waypoint.
"""

from __future__ import annotations

import json
import re
from collections import defaultdict
from pathlib import Path

import numpy as np
import yaml

from ..io import atomic_path
from .records import GRIPPER, GRIPPER_STATES, N_FEATURES, POSITION, QUATERNION, RawDataset

HOLD_OPTIONS = (0.3, 0.1)  # the records keep no hold options; these are what the raw files show
_SAFE_NAME = re.compile(r"[A-Za-z0-9][A-Za-z0-9._-]*")
_DUMPER = getattr(yaml, "CSafeDumper", yaml.SafeDumper)  # the C emitter when present; both are safe


def _dump_yaml(obj) -> str:
    return yaml.dump(obj, Dumper=_DUMPER, sort_keys=False, allow_unicode=True, width=10_000)


def _check_name(kind: str, value) -> str:
    """Ids become file names: refuse anything that is not a plain name."""
    if not isinstance(value, str) or not _SAFE_NAME.fullmatch(value) or value.endswith(".yaml"):
        raise ValueError(f"{kind} {value!r} is not a plain file name (letters, digits, '.', '_', '-')")
    return value


def gripper_line(status: str) -> str:
    """The action line of a gripper status, quoted like the real files."""
    if status == "hold":
        return '"hold ' + " ".join(repr(float(v)) for v in HOLD_OPTIONS) + '"'
    return f'"{status}"'


def demonstration_text(waypoints: np.ndarray, name: str = "demonstration") -> str:
    """The text of one demonstration file for an (n, 10) trajectory."""
    w = np.asarray(waypoints, dtype=float)
    if w.ndim != 2 or w.shape[1] != N_FEATURES or len(w) < 1:
        raise ValueError(f"{name}: waypoints must have shape (n, {N_FEATURES}), got {w.shape}")
    if not np.isfinite(w).all():
        raise ValueError(f"{name}: waypoints contain non-finite values")
    grip = w[:, GRIPPER]
    if not (np.isin(grip, (0.0, 1.0)).all() and (grip.sum(axis=1) == 1).all()):
        raise ValueError(f"{name}: the gripper columns are not one-hot")
    lines, previous = [], None
    for row, status_index in zip(w, grip.argmax(axis=1)):
        status = GRIPPER_STATES[status_index]
        if status != previous:
            lines.append(gripper_line(status))
            previous = status
        pose = np.concatenate([row[POSITION], row[QUATERNION]])
        lines.append("[" + ", ".join(f"{v:.9f}" for v in pose) + "]")
    return "\n".join(lines) + "\n"


def _cloud_text(points: np.ndarray, name: str) -> str:
    p = np.asarray(points, dtype=float)
    if p.ndim != 2 or p.shape[1] not in (3, 6) or len(p) == 0:
        raise ValueError(f"{name}: points must have shape (k, 3) or (k, 6), got {p.shape}")
    if not np.isfinite(p).all():
        raise ValueError(f"{name}: points contain non-finite values")
    xyz = np.char.mod("%.6f", p[:, :3])
    columns = [xyz[:, 0], xyz[:, 1], xyz[:, 2]]
    if p.shape[1] == 6:
        rgb = np.char.mod("%d", np.clip(np.rint(p[:, 3:]), 0, 255).astype(int))
        columns += [rgb[:, 0], rgb[:, 1], rgb[:, 2]]
    rows = columns[0]
    for col in columns[1:]:
        rows = np.char.add(np.char.add(rows, ","), col)
    return "\n".join(rows.tolist()) + "\n"


def write_raw_dataset(ds: RawDataset, folder: str | Path) -> None:
    """Write ``ds`` in the raw layout under ``folder``, atomically (all or nothing).

    Each object's pairs must have steps 0..k-1 (the manual's order) with a point-cloud for
    each part; a demonstration must name one of its object's steps with the same part.
    Raises ValueError naming the offending object, part or uuid.
    """
    clouds_by_object = defaultdict(dict)
    for c in ds.clouds:
        _check_name("object id", c.object_id)
        _check_name("part id", c.part_id)
        if c.part_id in clouds_by_object[c.object_id]:
            raise ValueError(f"{c.object_id}: two point-clouds for part {c.part_id!r}")
        clouds_by_object[c.object_id][c.part_id] = c.points

    steps_by_object = defaultdict(dict)
    for p in ds.pairs:
        if p.part_id not in clouds_by_object.get(p.object_id, {}):
            raise ValueError(f"{p.object_id}: step {p.step} names part {p.part_id!r}, which has no point-cloud")
        if p.step in steps_by_object[p.object_id]:
            raise ValueError(f"{p.object_id}: two pairs with step {p.step}")
        steps_by_object[p.object_id][p.step] = p
    for object_id in clouds_by_object.keys() - steps_by_object.keys():
        raise ValueError(f"{object_id}: point-clouds but no manual steps (a manual needs at least one)")
    for object_id, steps in steps_by_object.items():
        if sorted(steps) != list(range(len(steps))):
            raise ValueError(f"{object_id}: steps must be 0..{len(steps) - 1}, got {sorted(steps)}")

    demos_by_object_user = defaultdict(list)
    seen_uuids = set()
    for d in ds.demos:
        _check_name("demonstration uuid", d.uuid)
        if d.uuid in seen_uuids:
            raise ValueError(f"demonstration uuid {d.uuid!r} is used twice")
        seen_uuids.add(d.uuid)
        pair = steps_by_object.get(d.object_id, {}).get(d.step)
        if pair is None or pair.part_id != d.part_id:
            raise ValueError(f"demonstration {d.uuid}: {d.object_id} has no step {d.step} with part {d.part_id!r}")
        # A demonstration without a user goes to unknown.yaml, its entry keeping user: null.
        file_user = _check_name("user", d.user if d.user is not None else "unknown")
        demos_by_object_user[d.object_id, file_user].append(d)

    with atomic_path(folder) as root:
        root.mkdir()
        if ds.folds is not None:
            (root / "folds.json").write_text(json.dumps(ds.folds, indent=1, sort_keys=True) + "\n")
        for object_id in sorted(clouds_by_object.keys() | steps_by_object.keys()):
            obj_dir = root / object_id
            (obj_dir / "user_input").mkdir(parents=True)
            steps = steps_by_object.get(object_id, {})
            manual = {"steps": [[steps[i].part_id, steps[i].instruction] for i in range(len(steps))]}
            (obj_dir / f"manual_{object_id}.yaml").write_text(_dump_yaml(manual))
            for part_id, points in clouds_by_object.get(object_id, {}).items():
                name = f"pointcloud_{object_id}_{part_id}"
                (obj_dir / name).write_text(_cloud_text(points, f"{object_id}/{name}"))
        for (object_id, file_user), demos in sorted(demos_by_object_user.items()):
            user_dir = root / object_id / "user_input"
            entries = {}
            for k, d in enumerate(demos, start=1):
                (user_dir / d.uuid).write_text(demonstration_text(d.waypoints, f"demonstration {d.uuid}"))
                entries[f"demo{k}"] = {
                    "part": d.part_id,
                    "uuid": d.uuid,
                    "step": int(d.step),
                    "user": d.user,
                    "family": d.family,
                }
            (user_dir / f"{file_user}.yaml").write_text(_dump_yaml({"entries": entries}))
