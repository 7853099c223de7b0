"""DTW-MT: hand-computed cases, agreement of the compiled kernel with the plain loop, errors."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

from trajsynth.metrics import (
    ALPHA_R,
    ALPHA_T,
    dtw_mt,
    dtw_mt_matrix,
    dtw_mt_reference,
    rotation_angle,
    validate_trajectory,
)
from trajsynth.metrics.dtw import SAME_ORIENTATION_TOLERANCE, unit_quaternions
from trajsynth.paths import DME_EXPORT_DIR

IDENTITY = (0.0, 0.0, 0.0, 1.0)
GRIPPER_INDEX = {"open": 0, "close": 1, "hold": 2}


def make_traj(positions, quats=None, grippers=None) -> np.ndarray:
    """(n, 10) trajectory from positions (n, 3), quaternions (n, 4) and gripper names."""
    positions = np.asarray(positions, dtype=float).reshape(-1, 3)
    n = len(positions)
    traj = np.zeros((n, 10))
    for k, name in enumerate(grippers or ["open"] * n):
        traj[k, GRIPPER_INDEX[name]] = 1.0
    traj[:, 3:6] = positions
    traj[:, 6:10] = IDENTITY if quats is None else quats
    return traj


def along_x(*xs) -> np.ndarray:
    """Positions on the x axis (metres)."""
    return np.array([[x, 0.0, 0.0] for x in xs])


def random_traj(rng: np.random.Generator, n: int) -> np.ndarray:
    """A trajectory with random gripper, positions within 0.3 m, non-unit random quaternions."""
    traj = np.zeros((n, 10))
    traj[np.arange(n), rng.integers(0, 3, n)] = 1.0
    traj[:, 3:6] = rng.uniform(-0.3, 0.3, (n, 3))
    traj[:, 6:10] = rng.normal(size=(n, 4)) * rng.uniform(0.5, 2.0, (n, 1))
    return traj


# ----------------------------------------------------------------------------- definition


def test_identical_trajectories_give_exactly_zero():
    rng = np.random.default_rng(0)
    for n in (1, 2, 7, 25):
        a = random_traj(rng, n)
        flipped = a.copy()
        flipped[:, 6:10] *= -3.0  # -q is the same orientation, and scale does not matter
        for variant in ("clean", "public"):
            assert dtw_mt(a, a, variant=variant) == 0.0
            assert dtw_mt(a, flipped, variant=variant) == 0.0
            assert dtw_mt_reference(a, flipped, variant=variant) == 0.0


def test_single_waypoint_translation_by_hand():
    # One waypoint at the origin (weight 1), the other ALPHA_T away along x.
    a = make_traj(along_x(0.0))
    b = make_traj(along_x(0.0075))
    assert dtw_mt(a, b) == pytest.approx(math.exp(-4 * 0.0075) * 1.0, rel=1e-12)


def test_pure_translation_by_hand():
    # Waypoints 0.1 m apart along x; the copy is shifted 1 cm along y. The diagonal is the
    # cheapest path (off-diagonal cells are >= 0.1 m apart), so the value is the mean of the
    # diagonal costs w(a_i) w(b_i) * 0.01 / ALPHA_T.
    a_pos = along_x(0.0, 0.1, 0.2)
    shift = np.array([0.0, 0.01, 0.0])
    a, b = make_traj(a_pos), make_traj(a_pos + shift)
    diagonal = [math.exp(-4 * x) * math.exp(-4 * math.hypot(x, 0.01)) * 0.01 / 0.0075 for x in (0.0, 0.1, 0.2)]
    expected = sum(diagonal) / 3
    assert dtw_mt(a, b) == pytest.approx(expected, rel=1e-12)
    assert dtw_mt(b, a) == pytest.approx(expected, rel=1e-12)
    # The edges are not on this path, so the public variant agrees.
    assert dtw_mt(a, b, variant="public") == pytest.approx(expected, rel=1e-12)


def test_pure_rotation_by_hand():
    # At the origin the weights are 1: a rotation of k * ALPHA_R about any axis costs k.
    a = make_traj(along_x(0.0), quats=[Rotation.from_euler("z", 10, degrees=True).as_quat()])
    for k in (1.0, 2.0, 5.5):
        rotated = Rotation.from_euler("x", k * ALPHA_R, degrees=True) * Rotation.from_euler("z", 10, degrees=True)
        b = make_traj(along_x(0.0), quats=[rotated.as_quat()])
        assert dtw_mt(a, b) == pytest.approx(k, rel=1e-9)


def test_alpha_r_is_in_degrees_and_overridable():
    a = make_traj(along_x(0.0))
    b = make_traj(along_x(0.0), quats=[Rotation.from_euler("y", 30, degrees=True).as_quat()])
    assert dtw_mt(a, b, alpha_r=30.0) == pytest.approx(1.0, rel=1e-9)
    assert dtw_mt(a, b, alpha_r=15.0) == pytest.approx(2.0, rel=1e-9)


def test_gripper_mismatch_doubles_the_cost_of_those_waypoints():
    a_pos = along_x(0.0, 0.1, 0.2)
    shift = np.array([0.0, 0.01, 0.0])
    a = make_traj(a_pos, grippers=["open", "close", "close"])
    b_same = make_traj(a_pos + shift, grippers=["open", "close", "close"])
    b_diff = make_traj(a_pos + shift, grippers=["open", "hold", "close"])  # waypoint 1 differs
    diagonal = [math.exp(-4 * x) * math.exp(-4 * math.hypot(x, 0.01)) * 0.01 / 0.0075 for x in (0.0, 0.1, 0.2)]
    assert dtw_mt(a, b_same) == pytest.approx(sum(diagonal) / 3, rel=1e-12)
    assert dtw_mt(a, b_diff) == pytest.approx((diagonal[0] + 2 * diagonal[1] + diagonal[2]) / 3, rel=1e-12)
    # beta sets the factor to 1 + beta.
    single_a, single_b = a[:1], make_traj(along_x(0.0075), grippers=["hold"])
    matching = dtw_mt(single_a, make_traj(along_x(0.0075)))
    assert dtw_mt(single_a, single_b) == pytest.approx(2.0 * matching, rel=1e-12)
    assert dtw_mt(single_a, single_b, beta=0.5) == pytest.approx(1.5 * matching, rel=1e-12)


def test_distance_weighting():
    delta = np.array([0.0, 0.0075, 0.0])
    p = np.array([0.1, 0.0, 0.0])
    a, b = make_traj(p), make_traj(p + delta)
    w_a, w_b = math.exp(-4 * 0.1), math.exp(-4 * math.hypot(0.1, 0.0075))
    assert dtw_mt(a, b) == pytest.approx(w_a * w_b * 1.0, rel=1e-12)
    assert dtw_mt(a, b, gamma=0.0) == pytest.approx(1.0, rel=1e-12)
    assert dtw_mt(a, b, gamma=2.0) == pytest.approx(math.sqrt(w_a * w_b), rel=1e-12)
    # The same offset far from the part counts less.
    far = np.array([0.4, 0.0, 0.0])
    assert dtw_mt(make_traj(far), make_traj(far + delta)) < dtw_mt(a, b)


def test_weightings_by_hand():
    # Two still trajectories at the part's origin: every weight is exp(0) = 1, so the three
    # weightings agree: yaw 7.5 degrees apart is 7.5 / ALPHA_R = 2.0 under each.
    yawed = make_traj(np.zeros((3, 3)), quats=[Rotation.from_euler("z", 7.5, degrees=True).as_quat()] * 3)
    origin = make_traj(np.zeros((3, 3)))
    for weighting in ("both", "expert", "none"):
        assert dtw_mt(yawed, origin, weighting=weighting) == pytest.approx(2.0, rel=1e-12)
        assert dtw_mt_reference(yawed, origin, weighting=weighting) == pytest.approx(2.0, rel=1e-12)
    # One waypoint each, ALPHA_T apart (d = 1) at 0.1 m from the part: the weight goes where asked.
    p = np.array([0.1, 0.0, 0.0])
    a, b = make_traj(p), make_traj(p + [0.0, 0.0075, 0.0])
    w_a, w_b = math.exp(-4 * 0.1), math.exp(-4 * math.hypot(0.1, 0.0075))
    assert dtw_mt(a, b, weighting="both") == pytest.approx(w_a * w_b, rel=1e-12)
    assert dtw_mt(a, b, weighting="expert") == pytest.approx(w_b * w_b, rel=1e-12)  # the second one's, squared
    assert dtw_mt(b, a, weighting="expert") == pytest.approx(w_a * w_a, rel=1e-12)
    assert dtw_mt(a, b, weighting="none") == pytest.approx(1.0, rel=1e-12)
    assert dtw_mt(a, b) == dtw_mt(a, b, weighting="both")  # the published metric is the default


def test_a_candidate_far_from_the_part_cannot_opt_out_under_expert_weighting():
    # The expert stands at the part (weight 1). A candidate 1 m out (weight exp(-4)) is
    # 1 / ALPHA_T = 133.3 away per cell; one 10 cm out (weight exp(-0.4)) 13.3.
    expert = make_traj(np.zeros((4, 3)))
    far = make_traj(np.tile([1.0, 0.0, 0.0], (4, 1)))
    near = make_traj(np.tile([0.1, 0.0, 0.0], (4, 1)))
    # published: the far candidate's own weight shrinks its cost to ~2.4, below the near one's 8.9
    assert dtw_mt(far, expert) == pytest.approx(math.exp(-4) / ALPHA_T, rel=1e-12)
    assert dtw_mt(near, expert) == pytest.approx(math.exp(-0.4) * 0.1 / ALPHA_T, rel=1e-12)
    assert dtw_mt(far, expert) < dtw_mt(near, expert)
    # expert-weighted: only the expert's weight (1) counts, so distance is paid in full
    for fn in (dtw_mt, dtw_mt_reference):
        assert fn(far, expert, weighting="expert") == pytest.approx(1.0 / ALPHA_T, rel=1e-12)
        assert fn(near, expert, weighting="expert") == pytest.approx(0.1 / ALPHA_T, rel=1e-12)
        assert fn(far, expert, weighting="none") == pytest.approx(1.0 / ALPHA_T, rel=1e-12)
    assert dtw_mt(near, expert, weighting="expert") < dtw_mt(far, expert, weighting="expert")
    # with the far trajectory as the reference its squared weight exp(-8) counts instead
    assert dtw_mt(expert, far, weighting="expert") == pytest.approx(math.exp(-8) / ALPHA_T, rel=1e-12)
    m = dtw_mt_matrix([far, near], [expert], weighting="expert")
    np.testing.assert_allclose(m[:, 0], [1.0 / ALPHA_T, 0.1 / ALPHA_T], rtol=1e-12)


def test_different_lengths():
    # A single waypoint against three: the path has every cell of the one row.
    a = make_traj(along_x(0.0))
    b = make_traj(along_x(1.0, 2.0, 4.0))
    params = dict(alpha_t=1.0, gamma=0.0)
    assert dtw_mt(a, b, **params) == pytest.approx((1 + 2 + 4) / 3, rel=1e-12)
    assert dtw_mt(b, a, **params) == pytest.approx((1 + 2 + 4) / 3, rel=1e-12)
    # A time-stretched copy costs nothing: waypoints may match several others.
    c = make_traj(along_x(0.0, 0.1, 0.3))
    stretched = make_traj(along_x(0.0, 0.0, 0.1, 0.1, 0.1, 0.3))
    assert dtw_mt(c, stretched) == 0.0
    d = make_traj(along_x(0.0, 2.0))
    e = make_traj(along_x(1.0, 0.0, 3.0))
    # 2 against 3: C = [[1, 0, 3], [1, 2, 1]], D = [[1, 1, 4], [2, 3, 2]];
    # backtrack (1, 2) -> diagonal (0, 1) -> (0, 0): 3 cells, D[1, 2] / 3 = 2 / 3.
    assert dtw_mt(d, e, **params) == pytest.approx(2 / 3, rel=1e-12)


def test_path_length_normalisation_diagonal_wins_a_tie():
    # Costs (alpha_t = 1, gamma = 0, positions in metres) C = [[1, 0], [3, 4]], so
    # D = [[1, 1], [4, 5]]. From (1, 1) the diagonal D[0, 0] = 1 ties with (0, 1); the diagonal
    # wins: path of 2 cells, 5 / 2. The other choice would give 5 / 3.
    a = make_traj(along_x(0.0, 4.0))
    b = make_traj(along_x(1.0, 0.0))
    assert dtw_mt(a, b, alpha_t=1.0, gamma=0.0) == pytest.approx(2.5, rel=1e-12)
    assert dtw_mt_reference(a, b, alpha_t=1.0, gamma=0.0) == pytest.approx(2.5, rel=1e-12)


def test_path_length_normalisation_up_before_left():
    # C = |a_i - b_j| with a = (2, 0, 1), b = (1, 1, 2, 1):
    #   C = [[1, 1, 0, 1], [1, 1, 2, 1], [0, 0, 1, 0]]
    #   D = [[1, 2, 2, 3], [2, 2, 4, 3], [2, 2, 3, 3]]
    # From (2, 3), (i-1, j) = D[1, 3] = 3 ties with (i, j-1) = D[2, 2] = 3 (diagonal D[1, 2] = 4).
    # (i-1, j) wins: (2,3) (1,3) (0,2) (0,1) (0,0), 5 cells, 3 / 5; (i, j-1) would give
    # (2,3) (2,2) (1,1) (0,0), 3 / 4.
    a = make_traj(along_x(2.0, 0.0, 1.0))
    b = make_traj(along_x(1.0, 1.0, 2.0, 1.0))
    params = dict(alpha_t=1.0, gamma=0.0)
    assert dtw_mt(a, b, **params) == pytest.approx(0.6, rel=1e-12)
    assert dtw_mt_reference(a, b, **params) == pytest.approx(0.6, rel=1e-12)
    assert dtw_mt_matrix([a], [b], **params)[0, 0] == pytest.approx(0.6, rel=1e-12)
    # Swapped, the grid is transposed and the tie order picks the other step: 3 / 4. So DTW-MT
    # is not symmetric where such ties decide; the symmetric matrix uses (trajs[i], trajs[j]), i < j.
    assert dtw_mt(b, a, **params) == pytest.approx(0.75, rel=1e-12)
    assert dtw_mt_reference(b, a, **params) == pytest.approx(0.75, rel=1e-12)
    square = dtw_mt_matrix([a, b], **params)
    assert square[0, 1] == square[1, 0] == pytest.approx(0.6, rel=1e-12)


def test_public_variant_accumulates_the_first_row_and_column():
    # One waypoint against four, alpha_t = 1, gamma = 0: costs C = (1, 2, 4, 8).
    # clean:  D[0, 3] = 1 + 2 + 4 + 8 = 15.
    # public: D[0, j] = D[0, 0] + ... + D[0, j-1] + C[0, j]: 1, 1+2 = 3, 1+3+4 = 8, 1+3+8+8 = 20.
    a = make_traj(along_x(0.0))
    b = make_traj(along_x(1.0, 2.0, 4.0, 8.0))
    params = dict(alpha_t=1.0, gamma=0.0)
    assert dtw_mt(a, b, **params) == pytest.approx(15 / 4, rel=1e-12)
    assert dtw_mt(a, b, variant="public", **params) == pytest.approx(20 / 4, rel=1e-12)
    assert dtw_mt(b, a, variant="public", **params) == pytest.approx(20 / 4, rel=1e-12)  # first column
    assert dtw_mt_reference(b, a, variant="public", **params) == pytest.approx(20 / 4, rel=1e-12)
    assert dtw_mt_matrix([a], [b], variant="public", **params)[0, 0] == pytest.approx(20 / 4, rel=1e-12)


def test_rotation_angle_never_nan_and_zero_for_equal_orientations():
    rng = np.random.default_rng(1)
    q = rng.normal(size=(10_000, 4))
    assert np.all(rotation_angle(q, q) == 0.0)
    assert np.all(rotation_angle(q, -2.5 * q) == 0.0)
    half_turn = Rotation.from_euler("z", 180, degrees=True).as_quat()
    assert rotation_angle(np.array(IDENTITY), half_turn) == pytest.approx(math.pi)
    angles = rotation_angle(q[:-1], q[1:])
    assert np.all(np.isfinite(angles)) and np.all((angles >= 0) & (angles <= math.pi))
    # Agrees with scipy's magnitude of q_b * q_a^-1.
    expected = (Rotation.from_quat(q[1:]) * Rotation.from_quat(q[:-1]).inv()).magnitude()
    np.testing.assert_allclose(angles, expected, atol=1e-7)


# ----------------------------------------------------------------------------- kernel vs loop


def test_inlined_arccos_is_within_one_ulp():
    from trajsynth.metrics.dtw import _acos_unit

    rng = np.random.default_rng(9)
    xs = np.concatenate([rng.uniform(0, 1, 20_000), np.linspace(0, 1, 20_001), 1 - np.logspace(-16, 0, 2_000)])
    mine = np.array([_acos_unit(x) for x in xs])
    exact = np.arccos(xs)
    assert np.all(np.abs(mine - exact) <= np.spacing(exact) + 1e-300)


def test_compiled_kernel_matches_plain_loop_on_random_trajectories():
    rng = np.random.default_rng(2)
    for k in range(150):
        a, b = random_traj(rng, int(rng.integers(1, 13))), random_traj(rng, int(rng.integers(1, 13)))
        params = dict(
            alpha_t=float(rng.choice([ALPHA_T, 0.02])),
            alpha_r=float(rng.choice([ALPHA_R, 10.0])),
            beta=float(rng.choice([1.0, 0.3])),
            gamma=float(rng.choice([4.0, 0.0, 1.5])),
            variant=str(rng.choice(["clean", "public"])),
            weighting=str(rng.choice(["both", "expert", "none"])),
        )
        expected = dtw_mt_reference(a, b, **params)
        assert dtw_mt(a, b, **params) == pytest.approx(expected, rel=1e-9, abs=1e-12), (k, params)


def test_matrix_matches_plain_loop_with_variable_lengths():
    rng = np.random.default_rng(3)
    set_a = [random_traj(rng, int(n)) for n in rng.integers(1, 10, 7)]
    set_b = [random_traj(rng, int(n)) for n in rng.integers(1, 10, 5)]
    for variant in ("clean", "public"):
        expected = np.array([[dtw_mt_reference(a, b, variant=variant) for b in set_b] for a in set_a])
        np.testing.assert_allclose(dtw_mt_matrix(set_a, set_b, variant=variant), expected, rtol=1e-9, atol=1e-12)
        square = dtw_mt_matrix(set_a, variant=variant)
        upper = np.triu_indices(len(set_a), 1)
        expected_sq = np.array([[dtw_mt_reference(a, b, variant=variant) for b in set_a] for a in set_a])
        np.testing.assert_allclose(square[upper], expected_sq[upper], rtol=1e-9, atol=1e-12)


def test_matrix_with_other_weightings_matches_plain_loop_on_every_ordered_pair():
    rng = np.random.default_rng(13)
    set_a = [random_traj(rng, int(n)) for n in rng.integers(1, 9, 6)]
    set_b = [random_traj(rng, int(n)) for n in rng.integers(1, 9, 4)]
    for weighting in ("expert", "none"):
        expected = np.array([[dtw_mt_reference(a, b, weighting=weighting) for b in set_b] for a in set_a])
        np.testing.assert_allclose(dtw_mt_matrix(set_a, set_b, weighting=weighting), expected, rtol=1e-9, atol=1e-12)
        # against itself: not symmetric, so every ordered pair (a_i against a_j as reference) is its own
        square = dtw_mt_matrix(set_a, weighting=weighting)
        expected_sq = np.array([[dtw_mt_reference(a, b, weighting=weighting) for b in set_a] for a in set_a])
        np.testing.assert_allclose(square, expected_sq, rtol=1e-9, atol=1e-12)
        assert np.all(np.diag(square) == 0.0)
    assert not np.allclose(dtw_mt_matrix(set_a, weighting="expert"), dtw_mt_matrix(set_a, weighting="expert").T)


def test_matrix_symmetric_case_fills_both_triangles():
    rng = np.random.default_rng(4)
    trajs = np.stack([random_traj(rng, 6) for _ in range(9)])  # (K, n, 10) array input
    m = dtw_mt_matrix(trajs)
    assert m.shape == (9, 9) and m.dtype == np.float64
    assert np.all(np.diag(m) == 0.0)
    np.testing.assert_array_equal(m, m.T)
    for i, j in [(0, 1), (2, 7), (8, 3)]:
        lo, hi = min(i, j), max(i, j)
        assert m[i, j] == pytest.approx(dtw_mt(trajs[lo], trajs[hi]), rel=1e-12)
    np.testing.assert_array_equal(dtw_mt_matrix(list(trajs)), m)
    # Enough pairs for several chunks (the progress-bar steps) give the same values.
    many = [random_traj(rng, 15) for _ in range(300)]
    big = dtw_mt_matrix(many, progress=False)
    rows = [0, 57, 123, 298]
    np.testing.assert_allclose(big[rows][:, rows], dtw_mt_matrix([many[r] for r in rows]), rtol=1e-12)


def test_matrix_rectangular_and_empty_shapes():
    rng = np.random.default_rng(5)
    set_a = [random_traj(rng, 4) for _ in range(3)]
    assert dtw_mt_matrix(set_a, set_a[:2]).shape == (3, 2)
    assert dtw_mt_matrix([], set_a).shape == (0, 3)
    assert dtw_mt_matrix([]).shape == (0, 0)
    assert dtw_mt_matrix(set_a[:1]).tolist() == [[0.0]]


def test_matrix_progress_bar_when_asked(capsys):
    rng = np.random.default_rng(6)
    dtw_mt_matrix([random_traj(rng, 5) for _ in range(4)], progress=True)
    assert "DTW-MT" in capsys.readouterr().err


@pytest.mark.real_data
@pytest.mark.skipif(not DME_EXPORT_DIR.exists(), reason="needs ../shared/data/robobarista-dme")
def test_matrix_matches_plain_loop_on_real_export():
    trajs = np.load(DME_EXPORT_DIR / "traj_data_1225.npy").reshape(-1, 15, 10)
    pick = np.random.default_rng(7).choice(len(trajs), 15, replace=False)  # 105 pairs
    sample = trajs[pick]
    upper = np.triu_indices(len(sample), 1)
    for variant in ("clean", "public"):
        fast = dtw_mt_matrix(sample, variant=variant)[upper]
        slow = np.array([dtw_mt_reference(sample[i], sample[j], variant=variant) for i, j in zip(*upper)])
        np.testing.assert_allclose(fast, slow, rtol=1e-9, atol=1e-12)


def unit(q: np.ndarray) -> np.ndarray:
    return q / np.linalg.norm(q, axis=-1, keepdims=True)


def kernel_dots(set_a: np.ndarray, set_b: np.ndarray) -> np.ndarray:
    """|q_a . q_b| of every waypoint pair (K_a, K_b, n, m) as the kernel sees them: after its
    own normalisation (unit_quaternions), summed in its order."""
    ua, ub = unit_quaternions(set_a[..., 6:10]), unit_quaternions(set_b[..., 6:10])
    dot = sum(ua[:, None, :, None, c] * ub[None, :, None, :, c] for c in range(4))
    return np.abs(dot)


def near_identity(dots: np.ndarray) -> np.ndarray:
    """The dots the near-identity branch reads as angle 0 although they are not exactly 1."""
    return (dots > 1.0 - SAME_ORIENTATION_TOLERANCE) & (dots < 1.0)


def export_like_set(rng: np.random.Generator, k: int, n_copies: int = 2) -> np.ndarray:
    """(k + n_copies, 15, 10) trajectories built like the DME export's: one-hot grippers, positions
    within 0.45 m of the part, orientations drawn from a few shared ones and held for three
    waypoints at a time, each stored either normalised once (from another scale), normalised
    twice, or perturbed by ~1e-16 and normalised again; so the same orientation recurs a few
    ulps apart within and across trajectories. The last ``n_copies`` rows repeat the first
    rows with their quaternions scaled to a norm up to 1e-7 off 1 (as the export's are)."""
    traj = np.zeros((k, 15, 10))
    traj[np.arange(k)[:, None], np.arange(15)[None], rng.integers(0, 3, (k, 15))] = 1.0
    direction = unit(rng.normal(size=(k, 15, 3)))
    traj[..., 3:6] = direction * rng.uniform(0.0, 0.45, (k, 15, 1))
    shared = rng.normal(size=(5, 4)) * rng.uniform(0.5, 2.0, (5, 1))
    q = shared[np.repeat(rng.integers(0, 5, (k, 5)), 3, axis=1)]  # (k, 15, 4), runs of 3
    once = unit(q * rng.uniform(0.5, 2.0, (k, 15, 1)))
    twice = unit(unit(q))
    perturbed = unit(unit(q) + rng.normal(scale=1e-16, size=q.shape))
    kind = rng.integers(0, 3, (k, 15, 1))
    traj[..., 6:10] = np.where(kind == 0, once, np.where(kind == 1, twice, perturbed))
    copies = traj[:n_copies].copy()
    copies[..., 6:10] *= 1.0 + rng.uniform(-1e-7, 1e-7, (n_copies, 15, 1))
    return np.concatenate([traj, copies])


def test_matrix_matches_plain_loop_on_fabricated_export_like_data():
    # The twin of the real-export test: same comparison, on data that reaches the same branch.
    sample = export_like_set(np.random.default_rng(7), 8)  # 10 trajectories, 45 pairs
    upper = np.triu_indices(len(sample), 1)
    dots = kernel_dots(sample, sample)[upper]  # (45, 15, 15): the waypoint pairs the matrix compares
    assert near_identity(dots).sum() >= 50, "the near-identity branch must be exercised"
    assert (dots == 1.0).any() and (dots > 1.0).any()  # dots at, and rounded above, 1 too
    copy_pairs = [(0, 8), (1, 9)]
    assert all(near_identity(kernel_dots(sample[[i]], sample[[j]])).any() for i, j in copy_pairs)
    for variant in ("clean", "public"):
        matrix = dtw_mt_matrix(sample, variant=variant)
        fast = matrix[upper]
        slow = np.array([dtw_mt_reference(sample[i], sample[j], variant=variant) for i, j in zip(*upper)])
        np.testing.assert_allclose(fast, slow, rtol=1e-9, atol=1e-12)
        assert np.all(np.isfinite(fast)) and fast.min() >= 0.0
        for i, j in copy_pairs:  # a trajectory and its renormalised copy: exactly 0 in both
            assert matrix[i, j] == matrix[j, i] == 0.0
            assert dtw_mt_reference(sample[i], sample[j], variant=variant) == 0.0
        others = np.ones(len(fast), dtype=bool)
        others[[np.flatnonzero((upper[0] == i) & (upper[1] == j))[0] for i, j in copy_pairs]] = False
        assert fast[others].min() > 1.0  # the rest are different trajectories


@pytest.mark.parametrize("how", ["normalised_twice", "perturbed", "norm_off_by_1e-7"])
def test_copy_with_quaternions_a_few_ulps_off_is_exactly_zero(how):
    # The same orientations stored a few ulps apart (normalised twice, nudged by 1e-16, or
    # renormalised from a norm 1e-7 off): the dots fall a few ulps below 1 (or round above it)
    # and are read as angle 0, so the distance is exactly 0 in all three implementations.
    # Without the tolerance a cell whose dot is 1 - 2e-16 would cost 2 * acos(1 - 2e-16) / ALPHA_R
    # ~ 4e-7, and a dot above 1 would make the compiled arccos NaN.
    rng = np.random.default_rng(11)
    a = random_traj(rng, 30)  # quaternions of norm 0.5 to 2
    b = a.copy()
    if how == "normalised_twice":
        b[:, 6:10] = unit(unit(a[:, 6:10]))
    elif how == "perturbed":
        b[:, 6:10] = unit(unit(a[:, 6:10]) + rng.normal(scale=1e-16, size=(30, 4)))
    else:
        b[:, 6:10] = unit(unit(a[:, 6:10]) * (1.0 + rng.uniform(-1e-7, 1e-7, (30, 1))))
    diagonal = np.diagonal(kernel_dots(a[None], b[None])[0, 0])  # the cells of the diagonal path
    assert near_identity(diagonal).any(), "the near-identity branch must be reached"
    assert 2.0 * math.acos(diagonal[near_identity(diagonal)].min()) > 1e-8  # the angle it throws away
    for variant in ("clean", "public"):
        assert dtw_mt(a, b, variant=variant) == 0.0
        assert dtw_mt(b, a, variant=variant) == 0.0
        assert dtw_mt_reference(a, b, variant=variant) == 0.0
        assert dtw_mt_reference(b, a, variant=variant) == 0.0
        assert dtw_mt_matrix([a], [b], variant=variant)[0, 0] == 0.0
        assert dtw_mt_matrix(np.stack([a, b]), variant=variant)[0, 1] == 0.0
    np.testing.assert_array_equal(rotation_angle(a[:, 6:10], b[:, 6:10]), 0.0)


# ----------------------------------------------------------------------------- properties


@st.composite
def trajectories(draw, min_len=1, max_len=8):
    n = draw(st.integers(min_len, max_len))
    grip = draw(st.lists(st.integers(0, 2), min_size=n, max_size=n))
    coord = st.floats(-0.5, 0.5, allow_nan=False)
    pos = draw(st.lists(st.tuples(coord, coord, coord), min_size=n, max_size=n))
    comp = st.floats(-1.0, 1.0, allow_nan=False)
    quat = draw(
        st.lists(
            st.tuples(comp, comp, comp, comp).filter(lambda q: math.sqrt(sum(c * c for c in q)) > 1e-3),
            min_size=n,
            max_size=n,
        )
    )
    traj = np.zeros((n, 10))
    traj[np.arange(n), grip] = 1.0
    traj[:, 3:6] = pos
    traj[:, 6:10] = quat
    return traj


@settings(max_examples=60, deadline=None)
@given(
    a=trajectories(),
    b=trajectories(),
    variant=st.sampled_from(["clean", "public"]),
    weighting=st.sampled_from(["both", "expert", "none"]),
)
def test_property_non_negative_zero_on_diagonal_matches_loop(a, b, variant, weighting):
    value = dtw_mt(a, b, variant=variant, weighting=weighting)
    assert value >= 0.0 and math.isfinite(value)
    assert dtw_mt(a, a, variant=variant, weighting=weighting) == 0.0
    assert value == pytest.approx(dtw_mt_reference(a, b, variant=variant, weighting=weighting), rel=1e-9, abs=1e-12)


@settings(max_examples=25, deadline=None)
@given(trajs=st.lists(trajectories(), min_size=1, max_size=5))
def test_property_matrix_diagonal_zero_symmetric_non_negative(trajs):
    m = dtw_mt_matrix(trajs)
    assert np.all(np.diag(m) == 0.0)
    assert np.all(m >= 0.0)
    np.testing.assert_array_equal(m, m.T)


# ----------------------------------------------------------------------------- errors


def good_traj(n: int = 6) -> np.ndarray:
    return random_traj(np.random.default_rng(8), n)


def with_value(row: int, col: int, value: float, n: int = 6) -> np.ndarray:
    traj = good_traj(n)
    traj[row, col] = value
    return traj


def with_gripper(row: int, grip, n: int = 6) -> np.ndarray:
    traj = good_traj(n)
    traj[row, 0:3] = grip
    return traj


def with_quaternion(row: int, quat, n: int = 6) -> np.ndarray:
    traj = good_traj(n)
    traj[row, 6:10] = quat
    return traj


@pytest.mark.parametrize(
    "bad, message",
    [
        (np.zeros((5, 9)), r"trajectory b: expected an array of shape \(n, 10\).*got shape \(5, 9\)"),
        (np.zeros(10), r"trajectory b: expected an array of shape \(n, 10\).*got shape \(10,\)"),
        (np.zeros((2, 3, 10)), r"trajectory b: expected an array.*got shape \(2, 3, 10\)"),
        (np.zeros((0, 10)), r"trajectory b: is empty \(0 waypoints\)"),
        (with_value(2, 4, np.nan), r"trajectory b: waypoint 2 has a non-finite value nan in column 4 \(ty\)"),
        (with_value(5, 9, np.inf), r"trajectory b: waypoint 5 has a non-finite value inf in column 9 \(qw\)"),
        (with_gripper(3, [1, 1, 0]), r"trajectory b: waypoint 3 gripper is not one-hot: \[1, 1, 0\]"),
        (with_gripper(0, [0, 0, 0]), r"trajectory b: waypoint 0 gripper is not one-hot: \[0, 0, 0\]"),
        (with_gripper(1, [0.5, 0.5, 0]), r"trajectory b: waypoint 1 gripper is not one-hot: \[0.5, 0.5, 0\]"),
        (with_gripper(1, [0, 2, 0]), r"trajectory b: waypoint 1 gripper is not one-hot: \[0, 2, 0\]"),
        (
            with_quaternion(4, [0, 0, 0, 0]),
            r"trajectory b: waypoint 4 quaternion has \(near\) zero norm 0: \[0, 0, 0, 0\]",
        ),
        (with_quaternion(2, [1e-13, 0, 0, 0]), r"trajectory b: waypoint 2 quaternion has \(near\) zero norm 1e-13"),
        ([["a"] * 10], r"trajectory b: cannot be read as a float array"),
    ],
)
def test_bad_input_says_which_trajectory_and_what(bad, message):
    with pytest.raises(ValueError, match=message):
        dtw_mt(good_traj(), bad)
    with pytest.raises(ValueError, match=message.replace("trajectory b", "trajectory a")):
        dtw_mt_reference(bad, good_traj())


def test_one_hot_tolerance_accepts_rounding():
    traj = with_gripper(2, [1 - 1e-9, 1e-9, 0.0])
    assert validate_trajectory(traj).shape == (6, 10)


def test_matrix_errors_name_the_set_and_index():
    trajs = [good_traj() for _ in range(5)]
    trajs[3] = with_gripper(5, [1, 1, 0])
    with pytest.raises(ValueError) as info:
        dtw_mt_matrix(trajs)
    assert str(info.value) == "trajectory 3 (trajs_a[3]): waypoint 5 gripper is not one-hot: [1, 1, 0]"
    other = [good_traj(), with_value(0, 3, np.nan, n=4)]
    with pytest.raises(ValueError, match=r"trajectory 1 \(trajs_b\[1\]\): waypoint 0 has a non-finite value nan"):
        dtw_mt_matrix(trajs[:2], other)
    with pytest.raises(ValueError, match=r"trajectory 1 \(trajs_a\[1\]\): is empty"):
        dtw_mt_matrix([good_traj(), np.zeros((0, 10))])
    with pytest.raises(ValueError, match=r"trajs_a: .*got an array of shape \(6, 10\) \(wrap a single trajectory"):
        dtw_mt_matrix(good_traj())
    array = np.stack(trajs[:3])
    array[2, 1, 7] = np.inf
    with pytest.raises(
        ValueError, match=r"trajectory 2 \(trajs_a\[2\]\): waypoint 1 has a non-finite value inf in column 7"
    ):
        dtw_mt_matrix(array)


def test_bad_parameters_are_refused():
    a = good_traj()
    with pytest.raises(ValueError, match="variant must be one of"):
        dtw_mt(a, a, variant="paper")
    for fn in (dtw_mt, dtw_mt_reference):
        with pytest.raises(ValueError, match="weighting must be one of"):
            fn(a, a, weighting="candidate")
    with pytest.raises(ValueError, match="weighting must be one of"):
        dtw_mt_matrix([a], weighting="published")
    with pytest.raises(ValueError, match="alpha_t and alpha_r must be > 0"):
        dtw_mt_matrix([a], alpha_t=0.0)
    with pytest.raises(ValueError, match="beta and gamma must be >= 0"):
        dtw_mt(a, a, gamma=-1.0)
    with pytest.raises(ValueError, match="gamma must be finite"):
        dtw_mt(a, a, gamma=float("nan"))
