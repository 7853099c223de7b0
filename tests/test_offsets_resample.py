"""Offsets and their integration, interpolation, slerp and fixed-length resampling."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

from trajsynth.data.offsets import integrate_offsets, make_sign_continuous, to_offsets
from trajsynth.data.resample import arc_length, densify, resample, resample_arclength, rotation_angles


def random_traj(rng, n, gripper=0):
    t = np.zeros((n, 10))
    t[:, gripper] = 1
    t[:, 3:6] = np.cumsum(rng.normal(scale=0.02, size=(n, 3)), axis=0)
    t[:, 6:] = Rotation.random(n, random_state=int(rng.integers(1 << 30))).as_quat()
    return t


def test_offsets_integrate_back_within_1e9():
    rng = np.random.default_rng(0)
    for _ in range(20):
        traj = random_traj(rng, 25)
        back = integrate_offsets(to_offsets(traj), traj[0, 3:6], traj[0, 6:])
        assert np.abs(back[:, 3:6] - traj[:, 3:6]).max() < 1e-9
        # orientations agree up to the sign of the quaternion (q and -q are one orientation)
        assert np.abs(back[:, 6:] - make_sign_continuous(traj[:, 6:])).max() < 1e-9
        assert np.array_equal(back[:, :3], traj[:, :3])


def test_offsets_first_row_and_short_way_round():
    traj = random_traj(np.random.default_rng(1), 10)
    off = to_offsets(traj)
    assert np.array_equal(off[0, 3:6], np.zeros(3))
    assert np.array_equal(off[0, 6:], [0, 0, 0, 1])
    assert (off[1:, 9] >= 0).all()  # w >= 0: every offset is the rotation by at most pi


def test_integrate_is_batched():
    rng = np.random.default_rng(2)
    trajs = np.stack([random_traj(rng, 8) for _ in range(5)])
    offs = np.stack([to_offsets(t) for t in trajs])
    batched = integrate_offsets(offs, trajs[:, 0, 3:6], trajs[:, 0, 6:])
    single = np.stack([integrate_offsets(o, t[0, 3:6], t[0, 6:]) for o, t in zip(offs, trajs)])
    assert np.allclose(batched, single)


def test_offsets_are_batched_bit_for_bit():
    # the evaluation replays and preprocess stack many trajectories at once: each must come out as alone
    rng = np.random.default_rng(3)
    trajs = np.stack(
        [np.stack([random_traj(rng, 9, gripper=g % 3) for g in range(4)]) for _ in range(3)]
    )  # (3, 4, 9, 10)
    batched = to_offsets(trajs)
    assert batched.shape == trajs.shape
    assert np.array_equal(batched, np.stack([[to_offsets(t) for t in row] for row in trajs]))
    assert np.array_equal(to_offsets(trajs[:, :, :1]), np.stack([[to_offsets(t[:1]) for t in row] for row in trajs]))


def test_integrate_zero_rotation_vector_is_identity_not_nan():
    off = np.zeros((3, 10))
    off[:, 0] = 1
    out = integrate_offsets(off, np.zeros(3), np.array([0, 0, 0, 1.0]))
    assert np.isfinite(out).all()
    assert np.allclose(out[:, 6:], [0, 0, 0, 1])


def two_waypoints(p_b, q_b=(0, 0, 0, 1), g_a=0, g_b=0):
    t = np.zeros((2, 10))
    t[0, g_a] = 1
    t[1, g_b] = 1
    t[0, 6:] = [0, 0, 0, 1]
    t[1, 3:6] = p_b
    t[1, 6:] = q_b
    return t


def test_densify_linear_positions_every_centimetre():
    dense, changes = densify(two_waypoints([0.05, 0, 0]), step_m=0.01, step_deg=5)
    assert len(dense) == 6  # 0, 1, 2, 3, 4, 5 cm
    assert np.allclose(dense[:, 3], np.linspace(0, 0.05, 6))
    assert not changes.any()


def test_densify_slerp_every_five_degrees():
    q_b = Rotation.from_euler("z", 30, degrees=True).as_quat()
    dense, _ = densify(two_waypoints([0, 0, 0], q_b), step_m=0.01, step_deg=5)
    assert len(dense) == 7
    angles = np.degrees(Rotation.from_quat(dense[:, 6:]).as_euler("xyz")[:, 2])
    assert np.allclose(angles, np.linspace(0, 30, 7))  # slerp: equal angle steps about one axis
    steps = np.degrees(rotation_angles(dense[1:, 6:], dense[:-1, 6:]))
    assert np.allclose(steps, 5.0)


def test_densify_keeps_gripper_change_as_its_own_waypoint():
    dense, changes = densify(two_waypoints([0.03, 0, 0], g_a=0, g_b=1))
    assert changes.tolist() == [False, False, False, True]
    assert dense[:-1, 0].tolist() == [1, 1, 1] and dense[-1, 1] == 1


def _line(n=100, change_at=None):
    dense = np.zeros((n, 10))
    dense[:, 0] = 1
    dense[:, 3] = np.arange(n) * 0.01  # 1 cm apart: arc length 1 step each
    dense[:, 9] = 1
    changes = np.zeros(n, dtype=bool)
    if change_at is not None:
        dense[change_at:, 0], dense[change_at:, 1] = 0, 1
        changes[change_at] = True
    return dense, changes


def test_arc_length_counts_cm_and_degrees_alike():
    dense, _ = _line(3)
    dense[2, 3] = dense[1, 3]  # second step: no translation, a 10-degree turn instead
    dense[2, 6:] = Rotation.from_euler("z", 10, degrees=True).as_quat()
    assert np.allclose(arc_length(dense), [0.0, 1.0, 3.0])


def test_resample_arclength_even_spacing_keeps_ends_and_the_change_in_place():
    dense, changes = _line(100, change_at=50)
    out = resample_arclength(dense, changes, 15)
    assert out[0, 3] == 0 and np.isclose(out[-1, 3], 0.99)
    k = int(np.flatnonzero(np.isclose(out[:, 3], 0.50))[0])  # the change has a waypoint of its own
    assert (out[:k, 0] == 1).all() and (out[k:, 1] == 1).all()
    assert (np.diff(out[:, 3]) > 0).all()
    # evenly spaced between the anchors (start, change, end)
    assert np.allclose(np.diff(out[: k + 1, 3]), 0.5 / k) and np.allclose(np.diff(out[k:, 3]), 0.49 / (14 - k))


def test_short_path_is_interpolated_not_padded():
    dense, changes = _line(4)
    out = resample_arclength(dense, changes, 15)
    assert len(out) == 15 and np.allclose(out[:, 3], np.linspace(0, 0.03, 15))


def test_a_demonstration_that_stands_still_stays_still():
    dense, changes = _line(5)
    dense[:, 3] = 0.2
    out = resample_arclength(dense, changes, 25)
    assert np.allclose(out[:, 3:], dense[0, 3:]) and (out[:, 0] == 1).all()


def test_leading_copies_of_the_export_are_not_kept():
    """The DME export pads short sequences with copies of the first waypoint: those carry no
    arc length, so resampling spreads the 25 waypoints over the real motion only."""
    rng = np.random.default_rng(5)
    moving = random_traj(rng, 6)
    padded = np.concatenate([np.repeat(moving[:1], 9, axis=0), moving])
    assert np.allclose(resample(padded, 25), resample(moving, 25))


# Derandomized: a fresh draw per CI run found a real bug (below) after three green runs, and a
# test that fails one run in several blocks every landing without saying more than this one does.
@settings(max_examples=60, deadline=None, derandomize=True)
@given(seed=st.integers(0, 10_000), m=st.integers(3, 20), n=st.sampled_from([15, 25]), n_changes=st.integers(0, 3))
def test_property_no_repeated_waypoint_and_gripper_changes_kept(seed, m, n, n_changes):
    check_resampling(seed, m, n, n_changes)


def test_a_change_near_the_end_keeps_the_last_waypoint_at_the_end():
    """Found by hypothesis: a change whose nearest sample was the last one took it, so the last
    waypoint was the change's place, not the path's end."""
    check_resampling(seed=2537, m=19, n=15, n_changes=1)


def test_a_change_at_the_very_end_takes_the_last_waypoint():
    raw = random_traj(np.random.default_rng(4), 6)
    raw[:, :3] = np.eye(3)[[0, 0, 0, 0, 0, 1]]  # the gripper acts on arrival at the last waypoint
    out = resample(raw, 10)
    assert np.argmax(out[:, :3], axis=1).tolist() == [0] * 9 + [1]
    assert np.allclose(out[-1, 3:6], raw[-1, 3:6])


def check_resampling(seed, m, n, n_changes):
    rng = np.random.default_rng(seed)
    raw = random_traj(rng, m)
    status = np.zeros(m, dtype=int)
    for c in np.sort(rng.choice(np.arange(1, m), size=min(n_changes, m - 1), replace=False)):
        status[c:] = (status[c - 1] + 1) % 3
    raw[:, :3] = np.eye(3)[status]
    out = resample(raw, n)
    assert out.shape == (n, 10)
    assert (np.linalg.norm(np.diff(out, axis=0), axis=1) > 1e-9).all()  # a moving demo never repeats a waypoint
    raw_seq = [int(g) for i, g in enumerate(status) if i == 0 or g != status[i - 1]]
    out_status = np.argmax(out[:, :3], axis=1)
    out_seq = [int(g) for i, g in enumerate(out_status) if i == 0 or g != out_status[i - 1]]
    assert out_seq == raw_seq  # every change kept, in order
    assert np.allclose(out[0, 3:6], raw[0, 3:6]) and np.allclose(out[-1, 3:6], raw[-1, 3:6])


def test_resample_real_shape_and_unit_quaternions():
    traj = random_traj(np.random.default_rng(3), 7)
    for n in (15, 25):
        out = resample(traj, n)
        assert out.shape == (n, 10)
        assert np.allclose(np.linalg.norm(out[:, 6:], axis=1), 1)
        assert np.allclose(out[0, 3:6], traj[0, 3:6]) and np.allclose(out[-1, 3:6], traj[-1, 3:6])


@pytest.mark.parametrize("n", [2, 5])
def test_sign_continuity(n):
    q = np.tile([0.0, 0, 0, 1], (n, 1))
    q[1::2] *= -1
    assert (make_sign_continuous(q) == [0, 0, 0, 1]).all()
