"""Accuracy, translation RMSE and the per-trajectory statistics of Tables 5-1, 5-2 and 5-5."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest
from scipy.spatial.transform import Rotation

from trajsynth.data.offsets import to_offsets
from trajsynth.metrics import (
    accuracy,
    gripper_share_difference,
    gripper_shares,
    gripper_transitions,
    total_rotation,
    total_translation,
    trajectory_table,
    translation_rmse,
)
from trajsynth.paths import DME_EXPORT_DIR

GRIPPER_INDEX = {"open": 0, "close": 1, "hold": 2}


def make_traj(grippers, positions=None, quats=None) -> np.ndarray:
    n = len(grippers)
    traj = np.zeros((n, 10))
    traj[np.arange(n), [GRIPPER_INDEX[g] for g in grippers]] = 1.0
    traj[:, 3:6] = 0.0 if positions is None else positions
    traj[:, 6:10] = (0.0, 0.0, 0.0, 1.0) if quats is None else quats
    return traj


def random_traj(rng: np.random.Generator, n: int) -> np.ndarray:
    traj = np.zeros((n, 10))
    traj[np.arange(n), rng.integers(0, 3, n)] = 1.0
    traj[:, 3:6] = rng.uniform(-0.3, 0.3, (n, 3))
    traj[:, 6:10] = Rotation.random(n, rng=rng).as_quat()
    return traj


# ----------------------------------------------------------------------------- accuracy, RMSE


def test_accuracy_is_the_share_strictly_below_the_threshold():
    values = [0.5, 1.9, 2.0, 9.99, 10.0, 37.0]
    assert accuracy(values, 2.0) == pytest.approx(2 / 6)
    assert accuracy(values, 10.0) == pytest.approx(4 / 6)
    assert accuracy(np.array([[1.0, 3.0], [5.0, 7.0]]), 6.0) == pytest.approx(0.75)


def test_accuracy_refuses_empty_and_nan():
    with pytest.raises(ValueError, match="no DTW-MT values"):
        accuracy([], 2.0)
    with pytest.raises(ValueError, match="value 1 is not finite"):
        accuracy([1.0, float("nan")], 2.0)


def test_translation_rmse_by_hand():
    pred = np.array([[0.3, 0.4, 0.0], [0.0, 0.0, 0.0], [1.0, 1.0, 1.0]])
    true = np.array([[0.0, 0.0, 0.0], [0.0, 0.0, 0.0], [1.0, 1.0, 1.0 + 0.1]])
    # Squared step errors 0.25, 0, 0.01.
    assert translation_rmse(pred, true) == pytest.approx(math.sqrt(0.26 / 3), rel=1e-12)
    assert translation_rmse(pred, true, per_coordinate=True) == pytest.approx(math.sqrt(0.26 / 9), rel=1e-12)
    mask = np.array([True, False, True])
    assert translation_rmse(pred, true, mask) == pytest.approx(math.sqrt(0.26 / 2), rel=1e-12)


def test_translation_rmse_reads_columns_3_to_6_of_full_rows_and_batches():
    rng = np.random.default_rng(0)
    pred, true = rng.normal(size=(4, 7, 10)), rng.normal(size=(4, 7, 10))
    expected = math.sqrt(np.mean(np.sum((pred[..., 3:6] - true[..., 3:6]) ** 2, axis=-1)))
    assert translation_rmse(pred, true) == pytest.approx(expected, rel=1e-12)
    changed = pred.copy()
    changed[..., [0, 1, 2, 6, 7, 8, 9]] += 5.0  # gripper and rotation do not count
    assert translation_rmse(changed, true) == pytest.approx(expected, rel=1e-12)


def test_translation_rmse_of_positions_equals_that_of_offsets_under_teacher_forcing():
    rng = np.random.default_rng(1)
    target = random_traj(rng, 25)
    predicted_offsets = to_offsets(target)[:, 3:6] + rng.normal(scale=0.01, size=(25, 3))
    # Teacher forcing: the prediction of p_{t+1} is the true p_t plus the predicted offset.
    predicted_positions = target[:-1, 3:6] + predicted_offsets[1:]
    steps = np.arange(25) > 0  # step 0 is not predicted
    by_offsets = translation_rmse(predicted_offsets, to_offsets(target)[:, 3:6], steps)
    by_positions = translation_rmse(predicted_positions, target[1:, 3:6])
    assert by_offsets == pytest.approx(by_positions, rel=1e-9)


def test_translation_rmse_errors():
    a = np.zeros((5, 3))
    with pytest.raises(ValueError, match=r"predicted shape \(5, 3\) != target shape \(4, 3\)"):
        translation_rmse(a, np.zeros((4, 3)))
    with pytest.raises(ValueError, match=r"expected shape \(\.\.\., 3\) or \(\.\.\., 10\)"):
        translation_rmse(np.zeros((5, 4)), np.zeros((5, 4)))
    with pytest.raises(ValueError, match="no predicted steps"):
        translation_rmse(a, a, np.zeros(5, dtype=bool))
    with pytest.raises(ValueError, match="mask must be boolean"):
        translation_rmse(a, a, np.ones(5))
    with pytest.raises(ValueError, match=r"mask shape \(4,\) != steps shape \(5,\)"):
        translation_rmse(a, a, np.ones(4, dtype=bool))
    b = a.copy()
    b[2, 1] = np.nan
    with pytest.raises(ValueError, match="NaN or infinite"):
        translation_rmse(b, a)


# ----------------------------------------------------------------------------- per-trajectory statistics


def test_gripper_shares_and_transitions():
    traj = make_traj(["open", "open", "close", "close", "close", "hold", "hold", "hold", "hold", "open"])
    assert gripper_shares(traj) == pytest.approx((0.3, 0.3, 0.4))
    assert gripper_transitions(traj) == 3
    assert gripper_transitions(make_traj(["hold"] * 5)) == 0
    assert gripper_transitions(make_traj(["close"])) == 0
    assert gripper_shares(make_traj(["close"])) == (0.0, 1.0, 0.0)


def test_total_translation_by_hand():
    positions = [[0.0, 0.0, 0.0], [0.3, 0.0, 0.0], [0.3, 0.4, 0.0], [0.3, 0.4, 0.0]]
    assert total_translation(make_traj(["open"] * 4, positions)) == pytest.approx(0.7, rel=1e-12)
    assert total_translation(make_traj(["open"], [[1.0, 2.0, 3.0]])) == 0.0


def test_total_rotation_by_hand():
    # 10 -> 30 -> 10 degrees about z, then the same orientation with the sign flipped and scaled.
    quats = Rotation.from_euler("z", [[10], [30], [10]], degrees=True).as_quat()
    quats = np.vstack([quats, -2.0 * quats[-1]])
    traj = make_traj(["hold"] * 4, quats=quats)
    assert total_rotation(traj) == pytest.approx(math.radians(40), rel=1e-9)
    assert total_rotation(make_traj(["hold"] * 3)) == 0.0


def test_gripper_share_difference_by_hand():
    generated = [make_traj(["open", "open", "close", "close"]), make_traj(["hold"] * 4)]
    experts = [make_traj(["open", "close", "close", "close"]), make_traj(["hold", "hold", "open", "open"])]
    # case 0: |0.5-0.25|, |0.5-0.75|, 0; case 1: |0-0.5|, 0, |1-0.5|
    np.testing.assert_allclose(gripper_share_difference(generated, experts), [0.375, 0.125, 0.25])
    with pytest.raises(ValueError, match="2 trajectories but 1 experts"):
        gripper_share_difference(generated, experts[:1])
    bad = make_traj(["open", "open"])
    bad[1, :3] = [1, 0, 1]
    with pytest.raises(ValueError, match=r"trajectory 1 \(experts\[1\]\): waypoint 1 gripper is not one-hot"):
        gripper_share_difference(generated, [experts[0], bad])


def test_trajectory_table_matches_the_single_functions():
    rng = np.random.default_rng(2)
    trajs = [random_traj(rng, int(n)) for n in (1, 5, 25, 15)]
    table = trajectory_table(trajs)
    assert list(table.columns) == [
        "initial_gripper", "pct_open", "pct_close", "pct_hold", "transitions", "translation_m", "rotation_rad",
    ]  # fmt: skip
    assert len(table) == 4
    for k, traj in enumerate(trajs):
        row = table.iloc[k]
        np.testing.assert_allclose(
            row[["pct_open", "pct_close", "pct_hold"]].to_numpy(float), 100 * np.array(gripper_shares(traj))
        )
        assert row["transitions"] == gripper_transitions(traj)
        assert row["translation_m"] == pytest.approx(total_translation(traj))
        assert row["rotation_rad"] == pytest.approx(total_rotation(traj))
        assert row["initial_gripper"] == ("open", "close", "hold")[int(np.argmax(traj[0, :3]))]
    pd.testing.assert_frame_equal(
        trajectory_table(np.stack([trajs[2], trajs[2]])), table.iloc[[2, 2]].reset_index(drop=True)
    )


def test_trajectory_table_names_a_bad_trajectory():
    rng = np.random.default_rng(3)
    trajs = [random_traj(rng, 4) for _ in range(3)]
    trajs[2][1, 5] = np.inf
    with pytest.raises(ValueError, match=r"trajectory 2 \(trajs\[2\]\): waypoint 1 has a non-finite value inf"):
        trajectory_table(trajs)


@pytest.mark.real_data
@pytest.mark.skipif(not DME_EXPORT_DIR.exists(), reason="needs ../shared/data/robobarista-dme")
def test_trajectory_table_on_real_export():
    trajs = np.load(DME_EXPORT_DIR / "traj_data_1225.npy").reshape(-1, 15, 10)
    table = trajectory_table(trajs)
    assert len(table) == len(trajs)
    np.testing.assert_allclose(table[["pct_open", "pct_close", "pct_hold"]].sum(axis=1), 100.0)
    # The export's README counts the waypoints per gripper status: open 4631, close 7999, hold 5745.
    counts = table[["pct_open", "pct_close", "pct_hold"]].sum(axis=0).to_numpy() * 15 / 100
    np.testing.assert_allclose(counts, [4631, 7999, 5745])
    assert (table["translation_m"] >= 0).all() and np.isfinite(table["rotation_rad"]).all()


def test_trajectory_table_on_fabricated_export_like_data(tmp_path):
    # The twin of the real-export test: three 15-waypoint demonstrations with counted gripper
    # statuses, written as the export's (D, 150) float64 file and read back the same way.
    statuses = [
        ["open"] * 4 + ["close"] * 6 + ["hold"] * 5,  # 4 open, 6 close, 5 hold
        ["open"] * 4 + ["close"] * 11,  # a short sequence padded by repeating its first waypoint
        ["close"] * 2 + ["hold"] * 9 + ["open"] * 4,
    ]
    rng = np.random.default_rng(4)
    trajs = []
    for k, grippers in enumerate(statuses):
        positions = np.clip(np.cumsum(rng.normal(scale=0.03, size=(15, 3)), axis=0), -0.46, 0.38)
        quats = (Rotation.random(rng=rng) * Rotation.from_rotvec(rng.normal(scale=0.05, size=(15, 3)))).as_quat()
        traj = make_traj(grippers, positions, quats / np.linalg.norm(quats, axis=1, keepdims=True))
        if k == 1:
            traj[:3] = traj[3]  # padded as the export pads: its first waypoint (open) repeated
        trajs.append(traj)
    np.save(tmp_path / "traj_data_1225.npy", np.stack(trajs).reshape(3, 150))
    trajs = np.load(tmp_path / "traj_data_1225.npy").reshape(-1, 15, 10)
    table = trajectory_table(trajs)
    assert len(table) == len(trajs) == 3
    np.testing.assert_allclose(table[["pct_open", "pct_close", "pct_hold"]].sum(axis=1), 100.0)
    counts = table[["pct_open", "pct_close", "pct_hold"]].sum(axis=0).to_numpy() * 15 / 100
    np.testing.assert_allclose(counts, [4 + 4 + 4, 6 + 11 + 2, 5 + 0 + 9])
    np.testing.assert_allclose(table[["pct_open", "pct_close", "pct_hold"]].iloc[1], [400 / 15, 1100 / 15, 0.0])
    assert list(table["initial_gripper"]) == ["open", "open", "close"]
    assert list(table["transitions"]) == [2, 1, 2]
    assert (table["translation_m"] >= 0).all() and np.isfinite(table["rotation_rad"]).all()
    assert (table["translation_m"] > 0).all() and (table["rotation_rad"] > 0).all()
