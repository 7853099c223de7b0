"""The dataset: objects and their parts planned to the family quota, point-clouds, manual
steps, folds, users and their demonstrations, all from one seed."""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

from ..records import Demonstration, Pair, PartCloud, RawDataset
from .demonstration import SLOPPY_KINDS, make_demonstration
from .families import FAMILIES, FAMILY_SHARES
from .geometry import LOOKALIKE, make_part_cloud
from .instructions import manual_step, position_words
from .users import make_user
from .vocabulary import VOCABULARY, ObjectKind

SKIPPED_OBJECT_NUMBERS = (28, 36, 41, 100)  # missing in the real dataset too
N_FOLDS = 5


def object_ids(n_objects: int) -> list[str]:
    """ "obj001", "obj002", ..., skipping the numbers the real dataset lacks (obj028, ...)."""
    ids, number = [], 0
    while len(ids) < n_objects:
        number += 1
        if number not in SKIPPED_OBJECT_NUMBERS:
            ids.append(f"obj{number:03d}")
    return ids


def _family_quota(n_parts: int) -> dict:
    """Parts per family at FAMILY_SHARES (largest remainder), every family once where possible."""
    shares = np.array([FAMILY_SHARES[f] for f in FAMILIES])
    counts = np.floor(shares * n_parts).astype(int)
    if n_parts >= len(FAMILIES):
        counts = np.maximum(counts, 1)
    while counts.sum() > n_parts:
        counts[np.argmax(counts)] -= 1
    remainder = shares * n_parts - counts
    for i in np.argsort(-remainder)[: n_parts - counts.sum()]:
        counts[i] += 1
    return dict(zip(FAMILIES, counts.tolist()))


def _plan_objects(rng, n_objects: int, n_parts: int) -> list[tuple[ObjectKind, list[str]]]:
    """Each object's kind and its parts' families, close to the family quota."""
    quota = _family_quota(n_parts)
    parts_per_object = 1 + rng.multinomial(n_parts - n_objects, np.full(n_objects, 1.0 / n_objects))
    # Each object's first part takes a family still owed (every family once before any twice,
    # so that small datasets get all of them); the object's kind must offer it; extra parts
    # follow the kind's weights, nudged towards the families still owed.
    owed = dict(quota)
    uses = np.zeros(len(VOCABULARY.kinds))
    plans = []
    for n in parts_per_object:
        # Priority: a family not seen yet, then the biggest debt, then chance.
        unseen = [owed[f] == quota[f] for f in FAMILIES]
        priority = [(u and owed[f] > 0, owed[f], rng.random()) for f, u in zip(FAMILIES, unseen)]
        best = max(range(len(FAMILIES)), key=priority.__getitem__)
        first = FAMILIES[best] if owed[FAMILIES[best]] > 0 else None
        # An object with several parts is of a kind with several families (no 4-trigger glue gun).
        kinds = [
            i
            for i, k in enumerate(VOCABULARY.kinds)
            if (first is None or first in k.families) and (n == 1 or len(k.families) > 1)
        ]
        # Kinds used less so far are likelier: a dataset covers many kinds of objects.
        w = 1.0 / (1.0 + uses[kinds])
        kind_index = kinds[int(rng.choice(len(kinds), p=w / w.sum()))]
        uses[kind_index] += 1
        kind = VOCABULARY.kinds[kind_index]
        fams = [first] if first else []
        while len(fams) < n:
            names = list(kind.families)
            w = np.array([kind.families[f] * (1.0 + max(owed[f] - fams.count(f), 0)) for f in names], float)
            fams.append(names[int(rng.choice(len(names), p=w / w.sum()))])
        for f in fams:
            owed[f] -= 1
        plans.append((kind, fams))
    return plans


def _demos_per_pair(rng, n_pairs: int, n_demos: int) -> np.ndarray:
    """Demonstrations per pair: as even a floor as fits (at most 2), the rest to popular pairs."""
    base = min(2, n_demos // n_pairs)
    counts = np.full(n_pairs, base)
    if base == 0:
        counts[rng.choice(n_pairs, n_demos, replace=False)] = 1
        return counts
    popularity = rng.gamma(5.0, 1.0, n_pairs)
    return counts + rng.multinomial(n_demos - base * n_pairs, popularity / popularity.sum())


def _assign_users(rng, n_demos: int, n_users: int) -> np.ndarray:
    """User index per demonstration: everyone at least once, a few eager users do many."""
    activity = rng.pareto(1.5, n_users) + 0.2
    users = np.concatenate([np.arange(n_users), rng.choice(n_users, n_demos - n_users, p=activity / activity.sum())])
    return rng.permutation(users)


def _unique_hex(rng, taken: set) -> str:
    while True:
        h = rng.bytes(16).hex()
        if h not in taken:
            taken.add(h)
            return h


def generate_synthetic(
    *,
    n_objects: int,
    n_parts: int,
    n_instructions: int,
    n_demos: int,
    n_users: int,
    min_waypoints: int,
    max_waypoints: int,
    sloppy_fraction: float,
    points_per_part: int,
    family_overlap: float,
    user_style: float,
    instruction_ambiguity: float,
    part_pose_spread: float,
    seed: int,
) -> RawDataset:
    """A Robobarista-like dataset (thesis Section 5-1) from ``seed``, with folds 1..5.

    The arguments are params.yaml's ``data.synthetic`` values; their types and ranges, and the
    rules between them, are the config schema's (``SyntheticConfig`` and ``validate`` in
    trajsynth.config.schema, checked when a stage's config is composed):
    ``min_waypoints <= max_waypoints``, ``n_objects <= n_parts <= n_instructions <= 2 * n_parts``
    (a pair is one manual step of a part; ``n_instructions - n_parts`` parts get a second step)
    and ``n_users <= n_demos``.
    Every pair gets a demonstration when ``n_demos >= n_instructions`` (two when there are
    twice as many), the rest go to randomly popular pairs.

    Difficulty (all 0 gives six cleanly separated families, every user alike):

    - ``family_overlap`` in [0, 1]: the share of parts shaped like a look-alike family's
      (LOOKALIKE), and half that share of levers are pushed down with a closed gripper like
      a button (gripper pattern ("close",) instead of open-close-open);
    - ``user_style`` in [0, 3]: how far each user's persistent habits (offsets, start,
      approach height, gripper orientation, speed, when they close the gripper, how far they
      back off) stray from the typical user's; 1 is a crowd like the real one's;
    - ``instruction_ambiguity`` in [0, 1]: the share of manual steps in vague wording that
      fits several families (vague_templates in vocabulary.yaml);
    - ``part_pose_spread`` in [0, 180] degrees: each part (cloud and demonstrations) turns by
      up to this much about the vertical, so parts no longer all face the robot.

    Each knob draws the same random numbers whatever its value, so with one seed the same
    objects, pairs and users come out and only what the knob controls changes.
    """
    rng = np.random.default_rng(seed)

    def child() -> np.random.Generator:
        """A generator of its own for one part, step or demonstration: what it draws (which
        depends on the knobs) leaves the main sequence, and so everything else, unchanged."""
        return np.random.default_rng(int(rng.integers(2**63)))

    # Objects, parts and their point-clouds.
    clouds, part_info = [], []  # part_info: (object_id, part_id, family, anchors, kind, slots, extra)
    for object_id, (kind, families) in zip(object_ids(n_objects), _plan_objects(rng, n_objects, n_parts)):
        thing = kind.things[int(rng.integers(len(kind.things)))]
        # dict.fromkeys, not set: a set's order changes between processes and so would the draws.
        positions = {f: list(position_words(rng, families.count(f))) for f in dict.fromkeys(families)}
        for j, family in enumerate(families):
            colour = list(VOCABULARY.colours)[int(rng.integers(len(VOCABULARY.colours)))]
            part_rng = child()
            # Half as many push-down levers as look-alike parts: the gripper mix stays near the real one.
            lookalike, push, turn = rng.random() < family_overlap, rng.random() < family_overlap / 2, rng.uniform(-1, 1)
            shape = LOOKALIKE.get(family) if lookalike else None
            points, anchors = make_part_cloud(part_rng, family, points_per_part, colour, shape=shape)
            pose = Rotation.from_euler("z", turn * part_pose_spread, degrees=True) if part_pose_spread else None
            if pose is not None:
                points[:, :3] = pose.apply(points[:, :3])
            part_id = f"part{j + 1}"
            clouds.append(PartCloud(object_id, part_id, points))
            # Each outlet, button or lever may serve its own drink; the first part names the object's.
            part_thing = thing if j == 0 else kind.things[int(rng.integers(len(kind.things)))]
            slots = {
                "thing": part_thing,
                "colour": colour,
                "position": positions[family].pop(0),
                "object": kind.noun,
                "vessel": VOCABULARY.vessels[int(rng.integers(len(VOCABULARY.vessels)))],
                "outlet": VOCABULARY.outlets[int(rng.integers(len(VOCABULARY.outlets)))],
                "count": VOCABULARY.counts[int(rng.integers(len(VOCABULARY.counts)))],
            }
            extra = {"pose": pose, "push": bool(push and family == "pull_lever")}
            part_info.append((object_id, part_id, family, anchors, kind, slots, extra))

    # Manual steps (pairs): one per part, a second one for some parts.
    second = set(rng.choice(n_parts, n_instructions - n_parts, replace=False).tolist())
    pairs, tasks, pair_anchors, pair_pose = [], [], [], []
    step_of_object: dict[str, int] = {}
    for i, (object_id, part_id, family, anchors, kind, slots, extra) in enumerate(part_info):
        direction = 1.0 if rng.random() < 0.5 else -1.0
        for repeat in range(2 if i in second else 1):
            if repeat:
                direction = -direction  # the second step of a knob turns it back
            step_slots = dict(slots, direction="clockwise" if direction > 0 else "counterclockwise")
            step_rng, vague = child(), rng.random() < instruction_ambiguity
            instruction = manual_step(step_rng, kind, family, step_slots, second=bool(repeat), vague=vague)
            step = step_of_object.get(object_id, 0)
            step_of_object[object_id] = step + 1
            pairs.append(Pair(object_id, part_id, step, instruction, family))
            squeezes = 3 if "three times" in instruction else 2 if "twice" in instruction else 1
            tasks.append({"direction": direction, "squeezes": squeezes, "push": extra["push"]})
            pair_anchors.append(anchors)
            pair_pose.append(extra["pose"])

    ids = sorted({c.object_id for c in clouds})
    fold_order = rng.permutation(len(ids))
    folds = {ids[j]: int(i % N_FOLDS) + 1 for i, j in enumerate(fold_order)}

    # Users and demonstrations.
    styles = [make_user(rng, user_style) for _ in range(n_users)]
    user_names = [f"user{u + 1:02d}" for u in range(n_users)]
    per_pair = _demos_per_pair(rng, len(pairs), n_demos)
    pair_of_demo = np.repeat(np.arange(len(pairs)), per_pair)
    user_of_demo = _assign_users(rng, n_demos, n_users)
    sloppy = np.full(n_demos, None, dtype=object)
    sloppy_idx = rng.choice(n_demos, int(round(sloppy_fraction * n_demos)), replace=False)
    sloppy[sloppy_idx] = [SLOPPY_KINDS[k] for k in rng.integers(len(SLOPPY_KINDS), size=len(sloppy_idx))]
    demos, taken = [], set()
    for d in range(n_demos):
        k = pair_of_demo[d]
        pair, style, demo_rng = pairs[k], styles[user_of_demo[d]], child()
        kind_of_sloppy = sloppy[d]
        if kind_of_sloppy == "no_retreat" and pair.family == "hold_below":
            kind_of_sloppy = "noisy"  # a hold has no retreat to miss
        n_wp = int(np.clip(round(demo_rng.normal(style.mean_waypoints, 1.5)), min_waypoints, max_waypoints))
        waypoints = make_demonstration(
            demo_rng,
            pair.family,
            pair_anchors[k],
            tasks[k],
            style,
            n_wp,
            max_waypoints,
            kind_of_sloppy,
            pose=pair_pose[k],
        )
        demos.append(
            Demonstration(
                uuid=_unique_hex(rng, taken),
                object_id=pair.object_id,
                part_id=pair.part_id,
                step=pair.step,
                waypoints=waypoints,
                user=user_names[user_of_demo[d]],
                family=pair.family,
            )
        )
    return RawDataset(clouds=clouds, pairs=pairs, demos=demos, folds=folds)
