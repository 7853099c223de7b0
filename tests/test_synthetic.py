"""The synthetic Robobarista-like generator and the raw-layout writer."""

from __future__ import annotations

import itertools
import json
import re
import time
from collections import Counter
from importlib import resources

import numpy as np
import pytest
import yaml
from scipy.spatial.transform import Rotation
from sklearn.feature_extraction.text import CountVectorizer
from sklearn.linear_model import LogisticRegression
from sklearn.neighbors import NearestCentroid

from tests.helpers.params import synthetic_args
from trajsynth.config import validate
from trajsynth.data.raw_reader import read_raw_dataset
from trajsynth.data.raw_writer import write_raw_dataset
from trajsynth.data.records import GRIPPER_STATES
from trajsynth.data.synthetic import FAMILIES, GRIPPER_PATTERNS, POSITION_LIMIT, generate_synthetic
from trajsynth.data.synthetic.vocabulary import VOCABULARY, load_vocabulary
from trajsynth.errors import ConfigError

from .helpers.project import compose_config

TINY = dict(n_objects=6, n_parts=8, n_instructions=8, n_demos=30, n_users=5)
EASY = dict(family_overlap=0.0, user_style=0.0, instruction_ambiguity=0.0, part_pose_spread=0.0)  # no difficulty
MID = dict(n_objects=40, n_parts=80, n_instructions=80, n_demos=400, n_users=20)  # big enough for statistics
SECONDS = {}  # measured by the module fixtures, printed by the tests


@pytest.fixture(scope="module")
def default_ds():
    start = time.perf_counter()
    ds = generate_synthetic(**synthetic_args(seed=0))
    SECONDS["generate"] = time.perf_counter() - start
    return ds


@pytest.fixture(scope="module")
def canonical_ds():
    """The default dataset with every part facing the robot: family motions are defined in the
    part's own frame, and this is it."""
    return generate_synthetic(**synthetic_args(seed=0, part_pose_spread=0.0))


@pytest.fixture(scope="module")
def easy_ds():
    """The default size without any of the difficulty knobs."""
    return generate_synthetic(**synthetic_args(seed=0, **EASY))


@pytest.fixture(scope="module")
def written(default_ds, tmp_path_factory):
    root = tmp_path_factory.mktemp("raw") / "dataset"
    start = time.perf_counter()
    write_raw_dataset(default_ds, root)
    SECONDS["write"] = time.perf_counter() - start
    return root


def statuses(waypoints: np.ndarray) -> list[str]:
    return [GRIPPER_STATES[i] for i in waypoints[:, :3].argmax(axis=1)]


def collapsed(seq: list[str]) -> tuple[str, ...]:
    return tuple(s for i, s in enumerate(seq) if i == 0 or s != seq[i - 1])


def words(text: str) -> list[str]:
    return re.findall(r"[a-z']+", text.lower())


# --------------------------------------------------------------------------- determinism and sizes


def _fingerprint(ds):
    return (
        [(c.object_id, c.part_id, c.points) for c in ds.clouds],
        [(p.object_id, p.part_id, p.step, p.instruction, p.family) for p in ds.pairs],
        [(d.uuid, d.object_id, d.part_id, d.step, d.user, d.family, d.waypoints) for d in ds.demos],
        ds.folds,
    )


def _same(a, b) -> bool:
    if isinstance(a, np.ndarray):
        return isinstance(b, np.ndarray) and a.shape == b.shape and np.array_equal(a, b)
    if isinstance(a, (list, tuple)):
        return len(a) == len(b) and all(_same(x, y) for x, y in zip(a, b))
    return a == b


def test_same_seed_same_dataset_other_seed_different():
    a, b, c = (generate_synthetic(**synthetic_args(**TINY, seed=s)) for s in (3, 3, 4))
    assert _same(_fingerprint(a), _fingerprint(b))
    hard = dict(family_overlap=0.8, user_style=2.5, instruction_ambiguity=0.7, part_pose_spread=150.0)
    assert _same(
        _fingerprint(generate_synthetic(**synthetic_args(**MID, **hard, seed=3))),
        _fingerprint(generate_synthetic(**synthetic_args(**MID, **hard, seed=3))),
    )
    assert not np.array_equal(a.demos[0].waypoints, c.demos[0].waypoints)
    assert [d.uuid for d in a.demos] != [d.uuid for d in c.demos]
    assert not np.array_equal(a.clouds[0].points, c.clouds[0].points)


def test_default_size_matches_the_real_dataset(default_ds):
    ds = default_ds
    print(f"\ngenerate_synthetic() at default size: {SECONDS['generate']:.2f} s")
    objects = {c.object_id for c in ds.clouds}
    assert len(objects) == 116 and len(ds.clouds) == 249 and len(ds.pairs) == 250
    assert len(ds.demos) == 1225 and len({d.user for d in ds.demos}) == 71
    n_raw = np.array([len(d.waypoints) for d in ds.demos])
    assert n_raw.min() >= 3 and n_raw.max() <= 20
    assert (n_raw <= 4).sum() > 0 and (n_raw >= 12).sum() > 0  # a spread, as from many users
    # Object numbering skips the numbers the real dataset lacks.
    assert {"obj028", "obj036", "obj041", "obj100"}.isdisjoint(objects)
    assert "obj120" in objects and all(re.fullmatch(r"obj\d{3}", o) for o in objects)
    assert all(re.fullmatch(r"part\d+", c.part_id) for c in ds.clouds)
    assert all(re.fullmatch(r"user\d{2}", d.user) for d in ds.demos)
    uuids = [d.uuid for d in ds.demos]
    assert len(set(uuids)) == len(uuids) and all(re.fullmatch(r"[0-9a-f]{32}", u) for u in uuids)
    # Every pair has demonstrations (2 or more at this size), one pair is one manual step.
    per_pair = Counter((d.object_id, d.step) for d in ds.demos)
    assert set(per_pair) == {(p.object_id, p.step) for p in ds.pairs}
    assert min(per_pair.values()) >= 2
    assert set(ds.folds) == objects and set(ds.folds.values()) == {1, 2, 3, 4, 5}
    # Each demonstration names its pair's part and family.
    pair_of = {(p.object_id, p.step): p for p in ds.pairs}
    assert all(pair_of[d.object_id, d.step].part_id == d.part_id for d in ds.demos)
    assert all(pair_of[d.object_id, d.step].family == d.family for d in ds.demos)


def test_tiny_sizes_work_and_keep_every_family():
    ds = generate_synthetic(**synthetic_args(**TINY, seed=1))
    assert len({c.object_id for c in ds.clouds}) == 6 and len(ds.clouds) == 8 and len(ds.pairs) == 8
    assert len(ds.demos) == 30 and len({d.user for d in ds.demos}) == 5
    assert {p.family for p in ds.pairs} == set(FAMILIES)
    assert {(p.object_id, p.step) for p in ds.pairs} == {(d.object_id, d.step) for d in ds.demos}
    # More instructions than parts: the extra steps go to parts that already have one.
    ds = generate_synthetic(**synthetic_args(n_objects=2, n_parts=3, n_instructions=5, n_demos=5, n_users=2, seed=2))
    assert len(ds.pairs) == 5 and len({(p.object_id, p.part_id) for p in ds.pairs}) == 3
    for obj in {p.object_id for p in ds.pairs}:
        assert sorted(p.step for p in ds.pairs if p.object_id == obj) == list(
            range(sum(p.object_id == obj for p in ds.pairs))
        )


@pytest.mark.parametrize(
    "overrides, name",
    [
        (dict(n_objects=10, n_parts=9), "n_parts"),
        (dict(n_parts=10, n_instructions=9), "n_instructions"),
        (dict(n_parts=10, n_instructions=21), "n_instructions"),
        (dict(n_demos=10, n_users=11), "n_users"),
    ],
)
def test_sizes_that_do_not_fit_together_are_refused_by_name(overrides, name):
    """The rules between sizes are the schema's, beside its other cross-field rules."""
    with pytest.raises(ConfigError) as err:
        validate(compose_config("download", [f"data.synthetic.{k}={v}" for k, v in dict(TINY, **overrides).items()]))
    assert err.value.key == f"data.synthetic.{name}" and "\n" not in str(err.value)


@pytest.mark.parametrize(
    "override",
    [
        "n_objects=0",
        "n_demos=0",
        "min_waypoints=2",
        "max_waypoints=2",
        "sloppy_fraction=1.5",
        "sloppy_fraction=-0.1",
        "points_per_part=0",
        "family_overlap=1.5",
        "user_style=-0.1",
        "user_style=3.5",
        "instruction_ambiguity=2",
        "part_pose_spread=200.0",
    ],
)
def test_each_argument_range_is_the_config_schemas(override):
    """The generator leaves each argument's range to the schema: a stage refuses it, naming the key."""
    with pytest.raises(ConfigError) as err:
        validate(compose_config("download", ["data.synthetic." + override]))
    assert err.value.key == "data.synthetic." + override.split("=")[0]


def test_waypoint_bounds_in_the_wrong_order_are_refused_by_the_schema():
    with pytest.raises(ConfigError, match="min_waypoints"):
        validate(compose_config("download", ["data.synthetic.min_waypoints=8", "data.synthetic.max_waypoints=5"]))


# --------------------------------------------------------------------------- trajectories


def test_every_family_has_its_gripper_pattern(default_ds):
    patterns = {f: Counter() for f in FAMILIES}
    for d in default_ds.demos:
        patterns[d.family][collapsed(statuses(d.waypoints))] += 1
    assert all(patterns[f] for f in FAMILIES), patterns
    for family, seen in patterns.items():
        assert set(seen) <= set(GRIPPER_PATTERNS[family]), (family, seen)
    assert set(patterns["hold_below"]) == {("hold",)}
    assert set(patterns["press_button"]) == {("close",)}
    for family in ("pull_lever", "rotate_knob", "squeeze_trigger", "pull_door"):
        grasps = [p for p in patterns[family] if p != ("close",)]  # ("close",): a pushed lever
        assert all(p[0] == "open" and "close" in p for p in grasps), family
    assert set(patterns["pull_lever"]) == {("open", "close", "open"), ("close",)}  # family_overlap > 0


def test_gripper_mix_resembles_the_real_data(default_ds):
    grip = np.concatenate([d.waypoints[:, :3] for d in default_ds.demos])
    share = dict(zip(GRIPPER_STATES, grip.mean(axis=0)))
    print(f"\ngripper shares over raw waypoints: {share}")
    assert 0.22 <= share["open"] <= 0.35
    assert 0.33 <= share["close"] <= 0.50
    assert 0.22 <= share["hold"] <= 0.40


def test_poses_unit_quaternions_bounded_positions_approach_from_front(default_ds):
    traj = np.concatenate([d.waypoints for d in default_ds.demos])
    assert np.isfinite(traj).all()
    assert np.allclose(np.linalg.norm(traj[:, 6:10], axis=1), 1.0, atol=1e-9)
    pos = traj[:, 3:6]
    print(f"\nposition range: min {pos.min(axis=0).round(3)} max {pos.max(axis=0).round(3)}")
    assert np.abs(pos).max() < 0.5
    assert np.percentile(np.linalg.norm(pos, axis=1), 95) < 0.35
    starts = np.array([d.waypoints[0, 3:6] for d in default_ds.demos])
    closest = np.array([np.linalg.norm(d.waypoints[:, 3:6], axis=1).min() for d in default_ds.demos])
    assert np.median(starts[:, 1]) < -0.06  # the robot starts in front of the part (-y)
    assert np.median(np.linalg.norm(starts, axis=1)) > 2 * np.median(closest) > 0  # and comes to it


def _rotation_between(q_from, q_to) -> np.ndarray:
    return (Rotation.from_quat(q_to) * Rotation.from_quat(q_from).inv()).as_rotvec()


def _grasp_release(d):
    """Indices of the first closed waypoint and the first open one after it (or the last)."""
    s = statuses(d.waypoints)
    grasp = s.index("close")
    release = next((i for i in range(grasp, len(s)) if s[i] == "open"), len(s) - 1)
    return grasp, release


def test_family_motions(canonical_ds):
    """Knobs turn the way the instruction says, levers go down, doors come towards the robot,
    buttons are pressed and let go, triggers are let go where grasped, cups end below the
    nozzle, in the part's frame (parts facing the robot). Sloppy demonstrations may miss, so a
    large share must, not every one."""
    pair_of = {(p.object_id, p.step): p for p in canonical_ds.pairs}
    cloud_of = {(c.object_id, c.part_id): c.points for c in canonical_ds.clouds}
    ok = {f: [] for f in FAMILIES}
    for d in canonical_ds.demos:
        w = d.waypoints
        if d.family == "pull_lever" and collapsed(statuses(w)) == ("close",):
            ok[d.family].append(w[:, 5].min() < w[:, 5].max() - 0.03)  # pushed down from above
        elif d.family == "rotate_knob":
            grasp, release = _grasp_release(d)
            turn = _rotation_between(w[grasp, 6:], w[release, 6:])
            text = pair_of[d.object_id, d.step].instruction.lower()
            sign = -1 if "counterclockwise" in text else 1  # clockwise seen from the robot: +y
            ok[d.family].append(np.degrees(sign * turn[1]) > 45 and abs(turn[1]) > np.abs(turn[[0, 2]]).max())
        elif d.family == "pull_lever":
            grasp, release = _grasp_release(d)
            ok[d.family].append(w[release, 5] < w[grasp, 5] - 0.01)
        elif d.family == "pull_door":
            grasp, release = _grasp_release(d)
            ok[d.family].append(w[release, 4] < w[grasp, 4] - 0.02)
        elif d.family == "press_button":
            deepest = int(w[:, 4].argmax())
            ok[d.family].append(0 < deepest and w[0, 4] < w[deepest, 4] - 0.03)
        elif d.family == "hold_below":
            bottom = np.percentile(cloud_of[d.object_id, d.part_id][:, 2], 2)
            ok[d.family].append(w[-1, 5] < bottom)
        else:  # squeeze_trigger: a small squeeze, let go where it was grasped
            grasp, release = _grasp_release(d)
            ok[d.family].append(np.linalg.norm(w[release, 3:6] - w[grasp, 3:6]) < 0.03)
    for family, results in ok.items():
        assert np.mean(results) > 0.85, (family, np.mean(results))


def test_sloppy_demonstrations_are_rougher():
    def roughness(ds):
        """Mean absolute second difference of the positions: noise and detours raise it."""
        return np.mean([np.abs(np.diff(d.waypoints[:, 3:6], 2, axis=0)).mean() for d in ds.demos])

    kwargs = dict(n_objects=20, n_parts=30, n_instructions=30, n_demos=150, n_users=10, seed=5)
    clean = generate_synthetic(**synthetic_args(**kwargs, sloppy_fraction=0.0))
    sloppy = generate_synthetic(**synthetic_args(**kwargs, sloppy_fraction=1.0))
    assert roughness(sloppy) > 1.3 * roughness(clean)


def test_waypoint_count_range_is_respected():
    ds = generate_synthetic(**synthetic_args(**TINY, min_waypoints=5, max_waypoints=6, sloppy_fraction=0.5, seed=7))
    assert {len(d.waypoints) for d in ds.demos} <= {5, 6}
    ds = generate_synthetic(**synthetic_args(**TINY, min_waypoints=3, max_waypoints=3, seed=7))
    assert {len(d.waypoints) for d in ds.demos} == {3}
    # Even with three waypoints a grasp family keeps its open-close-open changes.
    for d in ds.demos:
        if d.family in ("pull_lever", "rotate_knob", "squeeze_trigger"):
            assert collapsed(statuses(d.waypoints)) == ("open", "close", "open")


# --------------------------------------------------------------------------- point-clouds and words


def test_point_clouds_are_small_coloured_and_centred(default_ds):
    for c in default_ds.clouds:
        assert c.points.shape == (400, 6)
        xyz, rgb = c.points[:, :3], c.points[:, 3:]
        assert np.abs(xyz.mean(axis=0)).max() < 1e-9
        assert np.ptp(xyz, axis=0).max() < 0.4 and np.ptp(xyz, axis=0).min() > 0.005
        assert np.array_equal(rgb, rgb.round()) and rgb.min() >= 0 and rgb.max() <= 255


def test_vocabulary_size(default_ds):
    vocab = {w for p in default_ds.pairs for w in words(p.instruction)}
    print(f"\ninstruction vocabulary: {len(vocab)} words")
    assert 200 <= len(vocab) <= 260
    lengths = [len(words(p.instruction)) for p in default_ds.pairs]
    assert min(lengths) >= 3 and max(lengths) <= 20


@pytest.mark.parametrize(
    "old, new, entry",
    [
        (
            "{hold_below: 3, press_button: 3, rotate_knob: 1}",
            "{hold_below: 3, press_buton: 3, rotate_knob: 1}",
            "object_kinds[0].families",
        ),
        ('      pull_lever: ["staple the paper"', '      pul_lever: ["staple the paper"', "object_kinds[7].purposes"),
        ('  squeeze_trigger: ["spray"]\n', "", "generic_purposes"),
        ("  red: [200, 30, 35]", "  red: [200, 30, 350]", "colours"),
        ("\nvessels:", "\nvesels:", "expected the keys"),
    ],
)
def test_a_damaged_vocabulary_file_names_itself_and_the_entry(tmp_path, old, new, entry):
    """A typo in vocabulary.yaml fails on load; a misspelt family's purposes would otherwise be
    silently replaced by the generic ones."""
    text = resources.files("trajsynth.data.synthetic").joinpath("vocabulary.yaml").read_text(encoding="utf-8")
    copy = tmp_path / "vocabulary.yaml"
    copy.write_text(text)
    assert load_vocabulary(copy) == VOCABULARY
    assert text.count(old) == 1
    copy.write_text(text.replace(old, new))
    with pytest.raises(ValueError) as err:
        load_vocabulary(copy)
    assert str(copy) in str(err.value) and entry in str(err.value)


def _held_out(ds):
    test_objects = {o for o, fold in ds.folds.items() if fold == 1}
    train = [p for p in ds.pairs if p.object_id not in test_objects]
    test = [p for p in ds.pairs if p.object_id in test_objects]
    assert len(test) > 20
    return train, test


def _family_from_instruction(ds) -> float:
    train, test = _held_out(ds)
    bow = CountVectorizer(token_pattern=r"[a-z']+")
    clf = LogisticRegression(max_iter=2000).fit(
        bow.fit_transform([p.instruction for p in train]), [p.family for p in train]
    )
    predicted = clf.predict(bow.transform([p.instruction for p in test]))
    return float(np.mean(predicted == np.array([p.family for p in test])))


def test_family_learnable_from_instruction(default_ds, easy_ds):
    """Without ambiguity the words tell the family; vague steps (instruction_ambiguity) blur it,
    yet it stays far above the one-in-six of a guess."""
    easy, hard = _family_from_instruction(easy_ds), _family_from_instruction(default_ds)
    print(f"\nfamily from bag-of-words on held-out objects: {easy:.3f} without difficulty, {hard:.3f} at default")
    assert easy > 0.9
    assert 0.4 < hard < easy - 0.1


def _voxel_histogram(points: np.ndarray, cell: float = 0.03, half: float = 0.12) -> np.ndarray:
    n = int(round(2 * half / cell))
    idx = np.clip(((points[:, :3] + half) / cell).astype(int), 0, n - 1)
    hist = np.zeros((n, n, n))
    np.add.at(hist, tuple(idx.T), 1.0)
    return hist.ravel() / len(points)


def _family_from_point_cloud(ds) -> float:
    train, test = _held_out(ds)
    cloud_of = {(c.object_id, c.part_id): c.points for c in ds.clouds}
    features = lambda pairs: np.array([_voxel_histogram(cloud_of[p.object_id, p.part_id]) for p in pairs])  # noqa: E731
    clf = NearestCentroid().fit(features(train), [p.family for p in train])
    return float(np.mean(clf.predict(features(test)) == np.array([p.family for p in test])))


def test_family_learnable_from_point_cloud(default_ds, easy_ds):
    """Without difficulty each family has its own shape; look-alike parts (family_overlap) and
    turned parts (part_pose_spread) make the shape a weaker hint."""
    easy, hard = _family_from_point_cloud(easy_ds), _family_from_point_cloud(default_ds)
    print(
        f"\nfamily from a 3 cm voxel histogram on held-out objects: {easy:.3f} without difficulty, "
        f"{hard:.3f} at default"
    )
    assert easy > 0.9
    assert 0.3 < hard < easy - 0.1


# --------------------------------------------------------------------------- difficulty knobs
# Each knob draws the same random numbers whatever its value, so two datasets of one seed that
# differ in one knob differ only in what that knob controls.


def _by_pair(ds) -> dict:
    out = {}
    for d in ds.demos:
        out.setdefault((d.object_id, d.step), []).append(d)
    return out


def _angle_deg(q_a: np.ndarray, q_b: np.ndarray) -> float:
    return float(np.degrees(2 * np.arccos(np.clip(abs(float(np.dot(q_a, q_b))), 0.0, 1.0))))


def _same_clouds(a, b) -> bool:
    same_points = (np.array_equal(x.points, y.points) for x, y in zip(a.clouds, b.clouds))
    return len(a.clouds) == len(b.clouds) and all(same_points)


def test_user_style_makes_users_differ_and_habits_persist():
    """user_style 0: every user is the typical one, so two users' demonstrations of one pair
    differ only by per-demonstration noise; on, they start and hold the gripper differently.
    The habits persist: one user's holds agree in orientation more than two users' do."""
    kw = dict(MID, family_overlap=0.0, instruction_ambiguity=0.0, part_pose_spread=0.0, sloppy_fraction=0.0, seed=11)
    off, on = (
        generate_synthetic(**synthetic_args(**kw, user_style=0.0)),
        generate_synthetic(**synthetic_args(**kw, user_style=1.0)),
    )

    def between_users(ds):
        starts, angles = [], []
        for demos in _by_pair(ds).values():
            for a, b in itertools.combinations(demos, 2):
                if a.user != b.user:
                    starts.append(np.linalg.norm(a.waypoints[0, 3:6] - b.waypoints[0, 3:6]))
                    angles.append(_angle_deg(a.waypoints[-1, 6:], b.waypoints[-1, 6:]))
        return np.mean(starts), np.mean(angles)

    (start_off, angle_off), (start_on, angle_on) = between_users(off), between_users(on)
    print(
        f"\nbetween users of one pair: start {start_off:.3f} -> {start_on:.3f} m, "
        f"final orientation {angle_off:.1f} -> {angle_on:.1f} degrees"
    )
    assert start_on > 1.3 * start_off and angle_on > 1.5 * angle_off
    # Persistence: the final orientation of a hold is the user's own (plus a few degrees).
    holds = [d for d in on.demos if d.family == "hold_below"]
    same, other = [], []
    for a, b in itertools.combinations(holds, 2):
        (same if a.user == b.user else other).append(_angle_deg(a.waypoints[-1, 6:], b.waypoints[-1, 6:]))
    assert len(same) > 20 and np.mean(same) < 0.5 * np.mean(other)
    # Nothing else changes: the same parts and the same words.
    assert _same_clouds(off, on) and [p.instruction for p in off.pairs] == [p.instruction for p in on.pairs]
    assert [d.user for d in off.demos] == [d.user for d in on.demos]


def _extent(points: np.ndarray, axis: int) -> float:
    """The 2nd-98th percentile range of a cloud along an axis (stray points left out)."""
    return float(np.subtract(*np.percentile(points[:, axis], [98, 2])))


def test_family_overlap_shares_shapes_and_gripper_patterns():
    """family_overlap 1: every lever is shaped like a door handle (a wide panel) and half of
    them are pushed down with a closed gripper like a button; every button is shaped like a
    knob (deep along y); 0: none of it."""
    kw = dict(MID, instruction_ambiguity=0.0, part_pose_spread=0.0, seed=12)
    none, full = (
        generate_synthetic(**synthetic_args(**kw, family_overlap=0.0)),
        generate_synthetic(**synthetic_args(**kw, family_overlap=1.0)),
    )
    family_of = {(p.object_id, p.part_id): p.family for p in none.pairs}

    def shapes(ds, family, axis):
        return np.array([_extent(c.points, axis) for c in ds.clouds if family_of[c.object_id, c.part_id] == family])

    assert shapes(none, "pull_lever", 0).max() < 0.08 < 0.18 < shapes(full, "pull_lever", 0).min()
    assert shapes(none, "press_button", 1).max() < 0.015 < 0.02 < shapes(full, "press_button", 1).min()

    def lever_patterns(ds):
        return Counter(collapsed(statuses(d.waypoints)) for d in ds.demos if d.family == "pull_lever")

    assert set(lever_patterns(none)) == {("open", "close", "open")}
    full_patterns = lever_patterns(full)
    assert set(full_patterns) == {("open", "close", "open"), ("close",)}
    assert 0.25 < full_patterns[("close",)] / sum(full_patterns.values()) < 0.75
    # The words and the users stay; a look-alike part is still its family's in the records.
    assert [p.instruction for p in none.pairs] == [p.instruction for p in full.pairs]
    assert [(d.user, d.family) for d in none.demos] == [(d.user, d.family) for d in full.demos]


_VAGUE_START = ("Use the", "Operate the", "Work the", "Activate the", "Get ", "Move the")


def test_instruction_ambiguity_words_steps_vaguely():
    """instruction_ambiguity is the share of steps in vague wording that no family owns; the
    clouds and (but for a trigger's squeeze count) the demonstrations stay."""
    kw = dict(MID, seed=13)
    clear, half, vague = (generate_synthetic(**synthetic_args(**kw, instruction_ambiguity=a)) for a in (0.0, 0.5, 1.0))
    share = lambda ds: np.mean([p.instruction.startswith(_VAGUE_START) for p in ds.pairs])  # noqa: E731
    assert share(clear) == 0.0 and share(vague) == 1.0 and 0.35 < share(half) < 0.65
    family_words = {"button", "lever", "knob", "dial", "trigger", "nozzle", "spout", "cup"}
    named = lambda ds: np.mean([bool(family_words & set(words(p.instruction))) for p in ds.pairs])  # noqa: E731
    print(f"\nsteps naming a family's part: {named(clear):.2f} clear, {named(vague):.2f} vague")
    assert named(clear) > 0.6 and named(vague) < 0.1
    assert _same_clouds(clear, vague)


def test_part_pose_spread_turns_each_part_and_its_demonstrations_about_the_vertical():
    kw = dict(MID, seed=14)
    flat, turned = (
        generate_synthetic(**synthetic_args(**kw, part_pose_spread=0.0)),
        generate_synthetic(**synthetic_args(**kw, part_pose_spread=90.0)),
    )
    turn_of = {}
    for a, b in zip(flat.clouds, turned.clouds):
        assert np.array_equal(a.points[:, 3:], b.points[:, 3:])  # colour unchanged
        assert np.allclose(a.points[:, 2], b.points[:, 2], rtol=0, atol=1e-12)  # and height
        za, zb = a.points[:, 0] + 1j * a.points[:, 1], b.points[:, 0] + 1j * b.points[:, 1]
        turn = float(np.angle(np.sum(zb * np.conj(za))))
        assert np.allclose(zb, za * np.exp(1j * turn), atol=1e-9)  # a pure turn about z
        turn_of[a.object_id, a.part_id] = turn
    degrees = np.degrees(list(turn_of.values()))
    assert np.abs(degrees).max() <= 90.0 + 1e-9 and np.abs(degrees).max() > 70 and degrees.std() > 30
    checked = 0
    for a, b in zip(flat.demos, turned.demos):
        if max(np.abs(a.waypoints[:, 3:6]).max(), np.abs(b.waypoints[:, 3:6]).max()) > POSITION_LIMIT - 0.01:
            continue  # clipped at the position limit
        turn = Rotation.from_euler("z", turn_of[a.object_id, a.part_id])
        assert np.array_equal(a.waypoints[:, :3], b.waypoints[:, :3])
        assert np.allclose(turn.apply(a.waypoints[:, 3:6]), b.waypoints[:, 3:6], atol=1e-9)
        diff = (turn * Rotation.from_quat(a.waypoints[:, 6:])) * Rotation.from_quat(b.waypoints[:, 6:]).inv()
        assert diff.magnitude().max() < 1e-6
        checked += 1
    assert checked > 0.95 * len(flat.demos)


def test_difficulty_makes_nearest_pairs_less_alike():
    """All knobs on, the demonstrations of a pair's nearest other pair of the same family are
    further from its own than without difficulty: retrieval by family alone stops working."""

    def distance_to_family(ds):
        by_pair = _by_pair(ds)
        first = {k: np.mean([d.waypoints[-1, 3:6] for d in v], axis=0) for k, v in by_pair.items()}
        family = {k: v[0].family for k, v in by_pair.items()}
        keys = list(first)
        out = []
        for k in keys:
            others = [first[j] for j in keys if j != k and family[j] == family[k]]
            out.append(min(np.linalg.norm(first[k] - o) for o in others))
        return np.mean(out)

    kw = dict(MID, seed=15)
    easy, hard = generate_synthetic(**synthetic_args(**kw, **EASY)), generate_synthetic(**synthetic_args(**kw))
    assert distance_to_family(hard) > 1.5 * distance_to_family(easy)


# --------------------------------------------------------------------------- the raw layout


def parse_demo_text(text: str) -> tuple[list[str], np.ndarray, list[int]]:
    """A tiny parser of the demonstration format (no eval): statuses, poses (n, 7), and the
    line numbers of the gripper action lines."""
    status, per_waypoint, poses, action_lines = None, [], [], []
    for number, line in enumerate(text.splitlines()):
        if line.startswith('"') and line.endswith('"'):
            tokens = line[1:-1].split()
            assert tokens[0] in GRIPPER_STATES and all(float(t) >= 0 for t in tokens[1:])
            assert (tokens[0] == "hold") == (len(tokens) == 3)
            status = tokens[0]
            action_lines.append(number)
        else:
            assert line.startswith("[") and line.endswith("]"), line
            values = [float(v) for v in line[1:-1].split(",")]
            assert len(values) == 7 and status is not None
            poses.append(values)
            per_waypoint.append(status)
    return per_waypoint, np.array(poses), action_lines


def test_writer_layout(default_ds, written):
    print(f"\nwrite_raw_dataset() at default size: {SECONDS['write']:.2f} s")
    ds, root = default_ds, written
    assert json.loads((root / "folds.json").read_text()) == ds.folds
    objects = sorted({c.object_id for c in ds.clouds})
    assert sorted(p.name for p in root.iterdir() if p.is_dir()) == objects
    for object_id in objects:
        manual = yaml.safe_load((root / object_id / f"manual_{object_id}.yaml").read_text())
        pairs = sorted((p for p in ds.pairs if p.object_id == object_id), key=lambda p: p.step)
        assert manual == {"steps": [[p.part_id, p.instruction] for p in pairs]}
    for c in ds.clouds[:40]:
        path = root / c.object_id / f"pointcloud_{c.object_id}_{c.part_id}"
        lines = path.read_text().splitlines()
        assert len(lines) == len(c.points)
        cells = [line.split(",") for line in lines]
        assert {len(row) for row in cells} == {6}
        assert all(re.fullmatch(r"-?\d+\.\d{6}", v) for v in cells[0][:3])
        assert all(re.fullmatch(r"\d{1,3}", v) for v in cells[0][3:])
        assert np.allclose(np.array(cells, float), c.points, atol=5e-7)
    entries = {}
    for yaml_file in root.glob("obj*/user_input/*.yaml"):
        assert yaml_file.stem.startswith("user")
        for key, entry in yaml.safe_load(yaml_file.read_text())["entries"].items():
            assert re.fullmatch(r"demo\d+", key) and entry["user"] == yaml_file.stem
            assert (yaml_file.parent / entry["uuid"]).is_file()
            entries[entry["uuid"]] = (yaml_file.parent.parent.name, entry)
    assert len(entries) == len(ds.demos)
    for d in ds.demos:
        object_id, entry = entries[d.uuid]
        assert object_id == d.object_id
        assert entry == {"part": d.part_id, "uuid": d.uuid, "step": d.step, "user": d.user, "family": d.family}


def test_demonstration_text_round_trip(default_ds, written):
    action_texts = Counter()
    for d in default_ds.demos:
        text = (written / d.object_id / "user_input" / d.uuid).read_text()
        per_waypoint, poses, action_lines = parse_demo_text(text)
        expected = statuses(d.waypoints)
        assert per_waypoint == expected
        assert np.abs(poses - d.waypoints[:, 3:10]).max() < 1e-8
        # An action line comes first and then exactly where the status changes.
        assert action_lines[0] == 0 and len(action_lines) == len(collapsed(expected))
        action_texts.update(text.splitlines()[i] for i in action_lines)
    assert set(action_texts) == {'"open"', '"close"', '"hold 0.3 0.1"'}


def test_round_trip_through_the_project_reader(default_ds, written):
    back = read_raw_dataset(written, strict=True)
    assert back.folds == default_ds.folds and not back.skipped
    key = lambda p: (p.object_id, p.step)  # noqa: E731
    assert [(p.object_id, p.part_id, p.step, p.instruction, p.family) for p in sorted(back.pairs, key=key)] == [
        (p.object_id, p.part_id, p.step, p.instruction, p.family) for p in sorted(default_ds.pairs, key=key)
    ]
    clouds = {(c.object_id, c.part_id): c.points for c in default_ds.clouds}
    assert len(back.clouds) == len(clouds)
    for c in back.clouds:
        assert np.abs(c.points - clouds[c.object_id, c.part_id]).max() < 1e-6
    demos = {d.uuid: d for d in default_ds.demos}
    assert sorted(d.uuid for d in back.demos) == sorted(demos)
    for d in back.demos:
        original = demos[d.uuid]
        assert (d.object_id, d.part_id, d.step, d.user, d.family) == (
            original.object_id,
            original.part_id,
            original.step,
            original.user,
            original.family,
        )
        assert np.array_equal(d.waypoints[:, :3], original.waypoints[:, :3])
        assert np.abs(d.waypoints[:, 3:] - original.waypoints[:, 3:]).max() < 1e-8


def test_writer_is_atomic_and_refuses_bad_records(tmp_path):
    ds = generate_synthetic(**synthetic_args(**TINY, seed=0))
    target = tmp_path / "dataset"
    target.mkdir()
    (target / "old.txt").write_text("previous contents")
    # A non-finite waypoint is found while writing: the old folder stays, no temporary is left.
    ds.demos[-1].waypoints[1, 4] = np.nan
    with pytest.raises(ValueError, match=ds.demos[-1].uuid):
        write_raw_dataset(ds, target)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["dataset"]
    assert [p.name for p in target.iterdir()] == ["old.txt"]
    ds.demos[-1].waypoints[1, 4] = 0.0
    write_raw_dataset(ds, target)
    assert not (target / "old.txt").exists() and (target / "folds.json").is_file()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["dataset"]
    # Records that the layout cannot hold are refused before anything is written.
    ds.demos[0].uuid = "../escape"
    with pytest.raises(ValueError, match="uuid"):
        write_raw_dataset(ds, tmp_path / "other")
    ds.demos[0].uuid = ds.demos[1].uuid
    with pytest.raises(ValueError, match="twice"):
        write_raw_dataset(ds, tmp_path / "other")
    assert not (tmp_path / "other").exists()
