"""Edge tests: every numeric constant in src/ that decides equality, linkage or accuracy of a
published number, with a case just inside and one just outside its edge and the expected value
worked out by hand (the literal numbers below, never the constant itself, so moving a constant
fails a test). :data:`EDGES` lists them; docs/testing.md ("Edge tests") has the same list, and
:func:`test_every_deciding_constant_has_an_edge_test` fails on a new one without a test here."""

from __future__ import annotations

import ast
import math

import numpy as np
import pandas as pd
import pytest
import yaml
from scipy.spatial.transform import Rotation

from tests.helpers.golden_twin import centred_corr, plant_corr
from trajsynth.data.copies import copy_labels
from trajsynth.data.groups import export_groups
from trajsynth.data.preprocess import normalisation_stats
from trajsynth.data.processed import fingerprint
from trajsynth.data.raw_reader import parse_demonstration
from trajsynth.data.resample import densify
from trajsynth.errors import DataFormatError
from trajsynth.evaluation.baselines import evaluate_retrieval
from trajsynth.evaluation.headline import target_verdict
from trajsynth.evaluation.methods import hover_far, pushed_out
from trajsynth.evaluation.scoring import score_set
from trajsynth.inference.retrieval import raw_features
from trajsynth.metrics import ACCURACY_THRESHOLD_TEACHER_FORCED, accuracy, dtw_mt, dtw_mt_reference
from trajsynth.metrics.dtw import rotation_angle, validate_trajectory
from trajsynth.metrics.success import success
from trajsynth.paths import ROOT

# constant (module.NAME, or params key) -> the test below that puts a case on each side of it
EDGES = {
    "metrics.dtw.ALPHA_T": "test_alpha_t_a_translation_of_alpha_t_costs_one",
    "metrics.dtw.ALPHA_R": "test_alpha_r_a_rotation_of_a_tenth_of_a_degree",
    "metrics.dtw.BETA": "test_beta_a_gripper_mismatch_doubles_the_cost",
    "metrics.dtw.GAMMA": "test_gamma_the_weight_a_quarter_metre_from_the_part",
    "metrics.dtw.SAME_ORIENTATION_TOLERANCE": "test_same_orientation_tolerance",
    "metrics.dtw.MIN_QUATERNION_NORM": "test_min_quaternion_norm",
    "metrics.dtw.ONE_HOT_TOLERANCE": "test_one_hot_tolerance",
    "metrics.dtw (acos branch at 0.5)": "test_the_compiled_arccos_either_side_of_one_half",
    "metrics.success.SUCCESS_TRANSLATION_CM": "test_success_translation_edge",
    "metrics.success.SUCCESS_ROTATION_DEG": "test_success_rotation_edge",
    "metrics.success.SUCCESS_DTW_MT": "test_success_dtw_mt_edge",
    "metrics.success.EDGE_SLACK": "test_success_translation_edge",
    "metrics.trajectory_stats.ACCURACY_THRESHOLD_GENERATED": "test_accuracy_threshold_generated",
    "metrics.trajectory_stats.ACCURACY_THRESHOLD_TEACHER_FORCED": "test_accuracy_threshold_teacher_forced",
    "data.raw_reader.QUAT_NORM_TOLERANCE": "test_raw_quaternion_norm_tolerance",
    "data.raw_reader.MIN_WAYPOINTS": "test_raw_min_waypoints",
    "data.dme_npy.QUAT_NORM_TOLERANCE": "test_quaternions_normalised_within_tolerance_refused_beyond (test_dme_npy.py)",
    "data.resample (step count slack 1e-9)": "test_densify_step_count_at_a_whole_number_of_steps",
    "data.preprocess (std floor 1e-8)": "test_normalisation_std_floor",
    "data.processed.FINGERPRINT_DECIMALS": "test_fingerprint_decimals",
    "data.groups / inference.retrieval (norm floors 1e-12)": "test_zero_rows_have_no_direction_and_no_nan",
    "evaluation.methods.FAR_M": "test_far_floors_one_metre_out",
    "evaluation.methods (direction floor 1e-12)": "test_far_floors_one_metre_out",
    "evaluation.headline.STRETCH_REDUCTION": "test_target_stretch_and_interval_edges",
    "evaluation.headline (paired interval below 0)": "test_target_stretch_and_interval_edges",
    "evaluate.groups.adjacent_corr": "test_grouping_correlation_edges",
    "evaluate.groups.duplicate_corr": "test_grouping_correlation_edges",
    "evaluate.groups.same_instruction": "test_grouping_same_instruction",
    "evaluate.groups.copy_tolerance_m": "test_copy_tolerance_edges",
    "config.schema.MIN_STEP_M": "test_interpolation_step_floors",
    "config.schema.MIN_STEP_DEG": "test_interpolation_step_floors",
    "workflows.golden.TOLERANCE": "test_a_mismatch_is_named_file_by_file_and_the_tolerance_is_1e_9 (test_golden.py)",
}


def waypoint(position=(0.0, 0.0, 0.0), quat=(0.0, 0.0, 0.0, 1.0), gripper=0) -> np.ndarray:
    """(1, 10): one waypoint, gripper status ``gripper`` (0 open, 1 close, 2 hold)."""
    wp = np.zeros((1, 10))
    wp[0, gripper] = 1.0
    wp[0, 3:6], wp[0, 6:] = position, quat
    return wp


def about_z(degrees: float) -> np.ndarray:
    return Rotation.from_euler("z", degrees, degrees=True).as_quat()


def params(pipeline: str = "pipelines/real/params.yaml") -> dict:
    return yaml.safe_load((ROOT / pipeline).read_text())


# ----------------------------------------------------------------------------- DTW-MT


def test_alpha_t_a_translation_of_alpha_t_costs_one():
    """7.5 mm costs 1 unweighted; with the published weights, exp(-4 * 0.0075) for the moved one."""
    a, b = waypoint(), waypoint((0.0075, 0, 0))
    assert dtw_mt(a, b, weighting="none") == pytest.approx(1.0, rel=1e-12)
    assert dtw_mt(a, b) == pytest.approx(math.exp(-0.03), rel=1e-12)  # 0.970445533548508
    assert dtw_mt(a, waypoint((0.01, 0, 0)), weighting="none") == pytest.approx(4 / 3, rel=1e-12)


def test_alpha_r_a_rotation_of_a_tenth_of_a_degree():
    """0.1 degree costs 0.1 / 3.75 = 0.02667 at the part; 3.75 degrees cost 1."""
    a = waypoint()
    assert dtw_mt(a, waypoint(quat=about_z(0.1)), weighting="none") == pytest.approx(0.1 / 3.75, rel=1e-7)
    assert dtw_mt(a, waypoint(quat=about_z(3.75)), weighting="none") == pytest.approx(1.0, rel=1e-9)


def test_beta_a_gripper_mismatch_doubles_the_cost():
    a, b = waypoint(), waypoint((0.0075, 0, 0), gripper=1)
    assert dtw_mt(a, b, weighting="none") == pytest.approx(2.0, rel=1e-12)
    assert dtw_mt(a, waypoint(gripper=2), weighting="none") == 0.0  # no distance: nothing to double


def test_gamma_the_weight_a_quarter_metre_from_the_part():
    """Both 0.25 m out, 7.5 mm apart: weights exp(-1) and exp(-1.03) (published), exp(-1.03)^2 (expert's)."""
    a, b = waypoint((0.25, 0, 0)), waypoint((0.2575, 0, 0))
    assert dtw_mt(a, b) == pytest.approx(math.exp(-2.03), rel=1e-9)
    assert dtw_mt(a, b, weighting="expert") == pytest.approx(math.exp(-2.06), rel=1e-9)


def _quat_with_dot(c: float) -> np.ndarray:
    return np.array([math.sqrt(1 - c * c), 0.0, 0.0, c])


def test_same_orientation_tolerance():
    """|q_a . q_b| within 1e-14 of 1 is the same orientation (angle exactly 0); 4e-14 below 1 it
    is 2 * arccos(1 - 4e-14) = 2 * sqrt(8e-14) = 5.657e-7 rad."""
    identity = np.array([0.0, 0.0, 0.0, 1.0])
    assert rotation_angle(identity, _quat_with_dot(1 - 0.5e-14)) == 0.0
    assert rotation_angle(identity, _quat_with_dot(1 - 4e-14)) == pytest.approx(5.657e-7, rel=2e-2)


def test_min_quaternion_norm():
    """A quaternion of norm 2e-12 is still a direction; one of 0.5e-12 is refused."""
    validate_trajectory(waypoint(quat=(0, 0, 0, 2e-12)))
    with pytest.raises(ValueError, match="zero norm"):
        validate_trajectory(waypoint(quat=(0, 0, 0, 0.5e-12)))


def test_one_hot_tolerance():
    """Gripper entries within 1e-6 of 0 and 1 count as one-hot; 1.1e-6 off does not."""
    ok = waypoint()
    ok[0, :3] = (1 - 0.9e-6, 0.9e-6, 0.0)
    validate_trajectory(ok)
    ok[0, :3] = (1 - 1.1e-6, 1.1e-6, 0.0)
    with pytest.raises(ValueError, match="not one-hot"):
        validate_trajectory(ok)


@pytest.mark.parametrize("dot", [0.5 - 1e-15, 0.5, 0.5 + 1e-15])
def test_the_compiled_arccos_either_side_of_one_half(dot):
    """The kernel switches its arccos formula at 0.5 (a rotation of 120 degrees): both branches
    agree with the reference (np.arccos) there, to 1e-14."""
    a, b = waypoint(), waypoint(quat=_quat_with_dot(dot))
    expected = 2 * math.acos(dot) / math.radians(3.75)  # 120 degrees / 3.75 = 32 at 0.5
    assert dtw_mt(a, b, weighting="none") == pytest.approx(expected, rel=1e-14)
    assert dtw_mt_reference(a, b, weighting="none") == pytest.approx(expected, rel=1e-14)


# ----------------------------------------------------------------------------- success, accuracy


def test_success_translation_edge():
    """5 cm inclusive, with 1e-9 of slack: 4.999 and 5 + 0.5e-9 pass, 5 + 2e-9 and 5.001 do not."""
    assert success([4.999, 5.0, 5 + 0.5e-9, 5 + 2e-9, 5.001], 0.0, 0.0).tolist() == [True, True, True, False, False]


def test_success_rotation_edge():
    """30 degrees inclusive: 30.000000000000036 (two orientations 30 degrees apart through arccos) passes."""
    got = success(0.0, [29.999, 30.000000000000036, 30 + 2e-9, 30.001], 0.0)
    assert got.tolist() == [True, True, False, False]


def test_success_dtw_mt_edge():
    """Expert-weighted DTW-MT strictly below 10: 9.999 passes, 10.0 does not."""
    assert success(0.0, 0.0, [9.999, 10.0, 10.001]).tolist() == [True, False, False]


def test_accuracy_threshold_generated():
    """A generated answer at the part turned 37.4 degrees from the expert: DTW-MT 37.4 / 3.75 =
    9.973, accurate; turned 37.6 degrees: 10.027, not (the published threshold 10)."""
    expert = waypoint()
    inside, outside = waypoint(quat=about_z(37.4)), waypoint(quat=about_z(37.6))
    assert score_set(inside[None], expert)["dtw_mt"] == pytest.approx(9.97333, rel=1e-5)
    assert score_set(inside[None], expert)["accuracy"] == 1.0
    assert score_set(outside[None], expert)["accuracy"] == 0.0
    retrieved = np.stack([inside, outside])
    assert evaluate_retrieval(retrieved, np.stack([expert, expert]))["accuracy"] == 0.5


def test_accuracy_threshold_teacher_forced():
    """Teacher-forced predictions count as accurate strictly below 2 (Figure 5-19)."""
    assert accuracy([1.999, 2.0, 2.001], ACCURACY_THRESHOLD_TEACHER_FORCED) == pytest.approx(1 / 3)


# ----------------------------------------------------------------------------- readers


def _raw(tmp_path, lines: list[str]):
    path = tmp_path / "demo"
    path.write_text("open\n" + "\n".join(lines) + "\n")
    return parse_demonstration(path)


def test_raw_quaternion_norm_tolerance(tmp_path):
    """A quaternion of norm 1.0099 is normalised; 1.0101 is refused (within 1e-2 of unit norm)."""
    got = _raw(tmp_path, ["[0, 0, 0, 0, 0, 0, 1.0099]", "[0, 0, 0, 0, 0, 0, 0.9901]"])
    np.testing.assert_array_equal(got[:, 9], [1.0, 1.0])
    with pytest.raises(DataFormatError, match="not within 0.01 of 1"):
        _raw(tmp_path, ["[0, 0, 0, 0, 0, 0, 1]", "[0, 0, 0, 0, 0, 0, 1.0101]"])
    with pytest.raises(DataFormatError, match="not within 0.01 of 1"):
        _raw(tmp_path, ["[0, 0, 0, 0, 0, 0, 1]", "[0, 0, 0, 0, 0, 0, 0.9899]"])


def test_raw_min_waypoints(tmp_path):
    assert _raw(tmp_path, ["[0, 0, 0, 0, 0, 0, 1]"] * 2).shape == (2, 10)
    with pytest.raises(DataFormatError, match="1 waypoint"):
        _raw(tmp_path, ["[0, 0, 0, 0, 0, 0, 1]"])


# ----------------------------------------------------------------------------- preprocess


def test_densify_step_count_at_a_whole_number_of_steps():
    """7 cm at 1 cm per step is 7 steps, though 0.07 / 0.01 = 7.000000000000001 in doubles (the
    1e-9 slack); 7.01 cm is 8. 5 degrees at 5 per step is 1 step; 5.01 degrees is 2. The slack's own
    edge, in both: 5e-9 of a step over a whole number is one step more, 5e-10 is not."""
    start = waypoint()[0]
    for length, steps in ((0.07, 7), (0.0701, 8), (0.03, 3), (0.0301, 4)):
        dense, _ = densify(np.stack([start, waypoint((length, 0, 0))[0]]), 0.01, 5.0)
        assert len(dense) == steps + 1, length
    # the slack's own edges: 7 + 5e-9 steps is 8 steps (above the 1e-9 slack), 7 + 5e-10 is 7 (within it)
    for length, steps in ((0.07 * (1 + 5e-9 / 7), 8), (0.07 * (1 + 5e-10 / 7), 7)):
        dense, _ = densify(np.stack([start, waypoint((length, 0, 0))[0]]), 0.01, 5.0)
        assert len(dense) == steps + 1, length
    for degrees, steps in ((5.0, 1), (5.01, 2), (10.0, 2), (5.0 * (1 + 5e-9), 2), (5.0 * (1 + 5e-10), 1)):
        dense, _ = densify(np.stack([start, waypoint(quat=about_z(degrees))[0]]), 0.01, 5.0)
        assert len(dense) == steps + 1, degrees


def test_normalisation_std_floor():
    """A feature whose training std is 2e-8 keeps it; one of 0.5e-8 gets 1 (no division by ~0)."""
    offsets = np.zeros((2, 3, 10))
    offsets[0, 1:, 3], offsets[1, 1:, 3] = 0.0, 4e-8  # steps 1..2 of both demos: values 0, 0, 4e-8, 4e-8
    offsets[0, 1:, 4], offsets[1, 1:, 4] = 0.0, 1e-8
    _, std = normalisation_stats(offsets, np.array([0, 1]))
    assert std[0] == pytest.approx(2e-8, rel=1e-9)  # the population std of (0, 0, 4e-8, 4e-8)
    assert std[1] == 1.0 and std[2] == 1.0  # 0.5e-8, and a feature that never varies


def test_fingerprint_decimals():
    """Values rounded to 9 decimals: a change of 3e-10 that stays within a rounding step keeps the
    fingerprint, one of 2e-9 changes it; -0.0 and 0.0 are one value."""
    a = np.array([0.1234567891, 0.5, -0.0])
    base = fingerprint({"a": a}, {})
    assert fingerprint({"a": a + [3e-10, 0, 0]}, {}) == base
    assert fingerprint({"a": a + [2e-9, 0, 0]}, {}) != base
    assert fingerprint({"a": np.array([0.1234567891, 0.5, 0.0])}, {}) == base
    assert fingerprint({"a": a.reshape(3, 1)}, {}) != base  # the shape counts


def test_zero_rows_have_no_direction_and_no_nan():
    """An empty bag of words or grid (norm 0 < 1e-12) gives a zero feature block, not NaN, and a
    constant grid links no pair by correlation."""
    feats = raw_features(np.array([[0.0, 0.0], [3.0, 4.0]]), np.array([[0.0, 0.0], [1.0, 0.0]]))
    np.testing.assert_array_equal(feats, [[0, 0, 0, 0], [1, 0, 0.6, 0.8]])
    # the floor's edge: a row of norm 5e-12 is still a direction (unit after scaling), one of 5e-13 is
    # scaled by 1e-12 only (norm 0.5)
    tiny = raw_features(np.array([[5e-12, 0.0], [5e-13, 0.0]]), np.array([[1.0, 0.0], [1.0, 0.0]]))
    np.testing.assert_allclose(tiny[:, 2], [1.0, 0.5], rtol=1e-12)
    groups = export_groups(np.ones((3, 4)), np.eye(3), adjacent_corr=0.9, duplicate_corr=0.999, same_instruction=True)
    assert groups.tolist() == [0, 1, 2]
    # the grouping's floor at its edge: centred grids of norm 5e-12 are directions (pairs 0 and 1
    # correlate at 1: one part), of norm 5e-13 only scaled by 1e-12 (correlation 0.25: not linked)
    kw = {"adjacent_corr": 2.0, "duplicate_corr": 0.999, "same_instruction": False}
    for delta, expected in ((1.5e-11, [0, 0, 1]), (1.5e-12, [0, 1, 2])):
        pc = np.array([[1.0, 1.0], [1.0, 1.0], [1.0 + delta, 1.0]])
        assert export_groups(pc, np.eye(3), **kw).tolist() == expected, delta


# ----------------------------------------------------------------------------- floors, target


def test_far_floors_one_metre_out():
    """hover_far sits exactly 1 m from the part; a direction shorter than 1e-12 m goes straight up."""
    out = hover_far(2, 3, np.array([0.0, 3.0, 4.0]))
    np.testing.assert_allclose(out[0, 0, 3:6], [0.0, 0.6, 0.8], rtol=1e-15)
    np.testing.assert_array_equal(hover_far(1, 1, np.array([0.5e-12, 0, 0]))[0, 0, 3:6], [0, 0, 1])
    np.testing.assert_allclose(hover_far(1, 1, np.array([2e-12, 0, 0]))[0, 0, 3:6], [1, 0, 0])
    start = np.concatenate([waypoint((0.3, 0.0, 0.4))[0:1], waypoint((0.5e-12, 0, 0))[0:1]])
    np.testing.assert_allclose(pushed_out(start)[:, 3:6], [[0.6, 0.0, 0.8], [0.0, 0.0, 1.0]])


def _verdict_table(model: float, competitor: float, ci_high: float) -> pd.DataFrame:
    """A headline table in which generator_chosen scores ``model`` and raw_pool_mbr, the best
    competitor, ``competitor`` on both DTW-MTs, the paired intervals ending at ``ci_high``."""
    rows = []
    for method, value in (("generator_chosen", model), ("raw_pool_mbr", competitor)):
        for metric in ("dtw_mt_expert", "dtw_mt"):
            rows.append((method, metric, value))
        rows += [(method, "interaction_translation_cm", 3.0), (method, "interaction_rotation_deg", 30.0)]
        rows.append((method, "success", 0.2))
    for method in ("dme_nn", "nn_replay", "knn_medoid", "raw_feature_nn", "random_replay_rmbr", "chance"):
        rows += [(method, m, 30.0) for m in ("dtw_mt_expert", "dtw_mt")] + [(method, "success", 0.1)]
    for method in ("hover_far", "stand_still", "stand_still_far", "raw_pool_mbr_x2", "raw_pool_mbr_x3"):
        rows += [(method, "dtw_mt_expert", 40.0), (method, "success", 0.0)]
    rows.append(("same_pair", "interaction_translation_cm", 2.0))
    t = pd.DataFrame(rows, columns=["method", "metric", "mean"]).assign(protocol="fair", ci_low=0.0, ci_high=0.0)
    diffs = pd.DataFrame(
        [("generator_chosen", f"{m}_paired_diff", model - competitor) for m in ("dtw_mt_expert", "dtw_mt")],
        columns=["method", "metric", "mean"],
    ).assign(protocol="fair", ci_low=-1.0, ci_high=ci_high)
    return pd.concat([t, diffs], ignore_index=True)


def test_target_stretch_and_interval_edges():
    """Met needs a paired interval ending below 0 (-1e-12 is, 0.0 is not); the stretch a mean
    10% below the competitor's as well: 8.999 against 10 (10.01%) is, 9.001 (9.99%) is not."""
    v = target_verdict(_verdict_table(8.999, 10.0, -1e-12))
    assert v["dtw_mt_expert"]["met"] and v["dtw_mt_expert"]["stretch_met"]
    assert v["dtw_mt_expert"]["reduction"] == pytest.approx(0.1001)
    v = target_verdict(_verdict_table(9.001, 10.0, -1e-12))
    assert v["dtw_mt_expert"]["met"] and not v["dtw_mt_expert"]["stretch_met"]
    v = target_verdict(_verdict_table(8.999, 10.0, 0.0))
    assert not v["dtw_mt_expert"]["met"] and not v["dtw_mt_expert"]["stretch_met"]


# ----------------------------------------------------------------------------- groups and copies


@pytest.mark.parametrize("pipeline", ["params.yaml", "pipelines/real/params.yaml"])
def test_grouping_correlation_edges(pipeline):
    """Consecutive grids correlating at 0.901 are one object and at 0.899 not (adjacent_corr 0.9);
    any two at 0.9995 are one part and at 0.9985 not (duplicate_corr 0.999)."""
    g = params(pipeline)["evaluate"]["groups"]
    rng = np.random.default_rng(5)
    pc = rng.uniform(0, 1, (8, 30)) * (rng.uniform(size=(8, 30)) < 0.3)
    own = pc.copy()
    planted = [(0, 1, 0.901), (2, 3, 0.899), (4, 6, 0.9995), (5, 7, 0.9985)]
    for _ in range(20):
        for i, j, corr in planted:
            plant_corr(pc, i, j, corr, own[j])
    corr = centred_corr(pc)
    assert [round(corr[i, j], 6) for i, j, _ in planted] == [0.901, 0.899, 0.9995, 0.9985]
    bow = np.eye(8)
    groups = export_groups(
        pc, bow, adjacent_corr=g["adjacent_corr"], duplicate_corr=g["duplicate_corr"], same_instruction=True
    )
    assert groups.tolist() == [0, 0, 1, 2, 3, 4, 3, 5]


def test_grouping_same_instruction():
    """Word-for-word the same bag of words: one group; one word apart: two."""
    pc = np.eye(4)
    bow = np.array([[1, 2, 0], [1, 2, 0], [1, 2, 1], [0, 0, 1]], dtype=float)
    kw = {"adjacent_corr": 0.9, "duplicate_corr": 0.999}
    assert export_groups(pc, bow, same_instruction=True, **kw).tolist() == [0, 0, 1, 2]
    assert export_groups(pc, bow, same_instruction=False, **kw).tolist() == [0, 1, 2, 3]


@pytest.mark.parametrize("pipeline", ["params.yaml", "pipelines/real/params.yaml"])
def test_copy_tolerance_edges(pipeline):
    """Paths 0.9999 mm apart in one coordinate of one waypoint are copies (copy_tolerance_m 1 mm,
    inclusive); 1.0001 mm apart are not; orientation and gripper are not compared."""
    tolerance = params(pipeline)["evaluate"]["groups"]["copy_tolerance_m"]
    base = np.repeat(waypoint((0.1, 0.2, 0.3)), 4, axis=0)
    near, far, turned = base.copy(), base.copy(), base.copy()
    near[2, 4] += 0.0009999
    far[2, 4] -= 0.0010001  # the other way: 2 mm from `near`, so not linked through it
    turned[:, 6:], turned[:, :3] = about_z(90.0), (0, 1, 0)
    labels = copy_labels(np.stack([base, near, far, turned]), tolerance)
    assert labels[0] == labels[1] == labels[3] and labels[2] != labels[0]


# ----------------------------------------------------------------------------- the list is complete

DECIDING = ("TOLERANCE", "THRESHOLD", "SLACK", "SUCCESS_", "MIN_", "ALPHA_", "FAR_M", "STRETCH_", "DECIMALS")


@pytest.mark.parametrize("key, inside, outside", [("interp_step_m", 1e-4, 0.99e-4), ("interp_step_deg", 0.05, 0.0499)])
def test_interpolation_step_floors(tiny_cfg, key, inside, outside):
    """A step at the floor is taken; just under it (a trajectory of 100x the waypoints and more) is refused."""
    from trajsynth.config import validate
    from trajsynth.errors import ConfigError

    assert getattr(validate(tiny_cfg("preprocess", f"preprocess.{key}={inside}")).preprocess, key) == inside
    with pytest.raises(ConfigError, match=f"preprocess.{key}"):
        validate(tiny_cfg("preprocess", f"preprocess.{key}={outside}"))


def test_every_deciding_constant_has_an_edge_test():
    """Every module-level constant in src/ whose name says it decides (a tolerance, threshold,
    slack, minimum, the metric's parameters ...) is in :data:`EDGES`, and every test named there
    exists."""
    found = set()
    for path in (ROOT / "src" / "trajsynth").rglob("*.py"):
        module = ".".join(path.relative_to(ROOT / "src" / "trajsynth").with_suffix("").parts)
        for node in ast.parse(path.read_text()).body:
            targets = (
                node.targets
                if isinstance(node, ast.Assign)
                else [node.target]
                if isinstance(node, ast.AnnAssign)
                else []
            )
            for t in targets:
                value = getattr(node, "value", None)
                if (
                    isinstance(t, ast.Name)
                    and isinstance(value, ast.Constant)
                    and isinstance(value.value, (int, float))
                ):
                    if any(word in t.id for word in DECIDING) or t.id in ("BETA", "GAMMA"):
                        found.add(f"{module}.{t.id}")
    missing = sorted(found - set(EDGES))
    assert not missing, f"constants without an edge test (add one and list it in EDGES): {missing}"
    here = {name for name in globals() if name.startswith("test_")}
    local = [t for t in EDGES.values() if "(" not in t]
    assert set(local) <= here, sorted(set(local) - here)
