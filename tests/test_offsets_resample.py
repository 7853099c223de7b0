"""Offsets and their integration, interpolation, slerp and fixed-length resampling."""

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from trajsynth.data.offsets import integrate_offsets, make_sign_continuous, to_offsets
from trajsynth.data.resample import densify, resample, resample_windows, rotation_angles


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


def test_resample_windows_keeps_ends_and_change_and_pads_short():
    dense = np.zeros((100, 10))
    dense[:, 0] = 1
    dense[:, 3] = np.arange(100)
    dense[:, 9] = 1
    changes = np.zeros(100, dtype=bool)
    changes[50] = True
    out = resample_windows(dense, changes, 15)
    assert out[0, 3] == 0 and out[-1, 3] == 99
    assert 50 in out[:, 3]
    assert (np.diff(out[:, 3]) > 0).all()
    short = resample_windows(dense[:4], changes[:4], 15)
    assert len(short) == 15 and (short[:12, 3] == 0).all() and short[-3:, 3].tolist() == [1, 2, 3]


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
