"""The retrieval baselines of thesis Section 5-5-3: expert, nearest neighbour, chance."""

from __future__ import annotations

import numpy as np
import pytest

from trajsynth.evaluation.baselines import (
    chance_baseline,
    evaluate_retrieval,
    expert_demos,
    nearest_neighbour,
    retrieval_distances,
)


def mean_abs_distance(a: np.ndarray, b: np.ndarray) -> float:
    """A stand-in for DTW-MT on equal-length trajectories."""
    return float(np.abs(a - b).mean())


def straight_trajectory(direction: int, length: float = 0.1, gripper: int = 0, T: int = 15) -> np.ndarray:
    traj = np.zeros((T, 10))
    traj[:, gripper] = 1
    traj[:, 3 + direction] = np.linspace(0, length, T)
    traj[:, 9] = 1  # identity quaternion
    return traj


def test_expert_is_the_demo_closest_on_average_to_its_pair():
    # pair 0: demos 0, 1, 2 with demo 2 in the middle; pair 1: demo 3 alone; pair 2: demos 4, 5
    dtw = np.array(
        [
            [0, 9, 4, 30, 30, 30],
            [9, 0, 5, 30, 30, 30],
            [4, 5, 0, 30, 30, 30],
            [30, 30, 30, 0, 30, 30],
            [30, 30, 30, 30, 0, 2],
            [30, 30, 30, 30, 3, 0],
        ],
        dtype=float,
    )
    demo_pair = np.array([0, 0, 0, 1, 2, 2])
    # row sums within the pair: demo 0: 13, demo 1: 14, demo 2: 9; demo 4: 2, demo 5: 3
    assert expert_demos(dtw, demo_pair, np.array([0, 1, 2])).tolist() == [2, 3, 4]
    assert expert_demos(dtw, demo_pair, np.array([2, 0])).tolist() == [4, 2]  # follows the order asked
    with pytest.raises(ValueError, match=r"pairs \[7\] have no demonstration"):
        expert_demos(dtw, demo_pair, np.array([1, 7]))


def test_nearest_neighbour_takes_the_largest_dot_product():
    train_traj_emb = np.array([[1.0, 0.0], [0.0, 1.0], [3.0, 3.0], [-5.0, 0.0]])
    pair_emb = np.array(
        [
            [1.0, -1.0],  # sims 1, -1, 0, -5 -> row 0
            [-1.0, 0.2],  # sims -1, 0.2, -2.4, 5 -> row 3
            [0.5, 0.5],  # sims 0.5, 0.5, 3, -2.5 -> row 2 (largest dot product, not the closest direction)
        ]
    )
    assert nearest_neighbour(pair_emb, train_traj_emb).tolist() == [0, 3, 2]
    # ties go to the lower row
    assert nearest_neighbour(np.array([[1.0, 1.0]]), np.array([[1.0, 0.0], [0.0, 1.0]])).tolist() == [0]
    with pytest.raises(ValueError, match=r"\(P, M\) and \(D, M\)"):
        nearest_neighbour(pair_emb, np.zeros((4, 3)))


def test_chance_is_seeded_reproducible_and_in_range():
    a = chance_baseline(60, 980, n_draws=10, seed=5)
    assert a.shape == (60, 10)  # each pair's draws
    assert a.min() >= 0 and a.max() < 980
    np.testing.assert_array_equal(a, chance_baseline(60, 980, n_draws=10, seed=5))
    assert not np.array_equal(a, chance_baseline(60, 980, n_draws=10, seed=6))
    # the draws differ from one another and cover the training set
    assert not np.array_equal(a[:, 0], a[:, 1])
    assert len(np.unique(chance_baseline(200, 7, n_draws=5, seed=0))) == 7
    with pytest.raises(ValueError, match="no training demonstration"):
        chance_baseline(3, 0)


def test_evaluate_retrieval_with_a_stand_in_distance():
    experts = np.zeros((4, 15, 10))
    retrieved = np.zeros((4, 15, 10))
    retrieved[1] += 4.0  # mean |difference| 4
    retrieved[2] += 12.0
    retrieved[3] += 10.0  # exactly at the threshold: not counted as right
    d = retrieval_distances(retrieved, experts, mean_abs_distance)
    np.testing.assert_allclose(d, [0, 4, 12, 10])
    out = evaluate_retrieval(retrieved, experts, threshold=10, distance=mean_abs_distance)
    assert out == {"dtw_mt_mean": pytest.approx(6.5), "accuracy": pytest.approx(0.5)}
    # a stack of draws (chance) is averaged over draws
    stack = np.stack([retrieved, np.zeros_like(retrieved)])  # second draw: all perfect
    out = evaluate_retrieval(stack, experts, threshold=10, distance=mean_abs_distance)
    assert out == {"dtw_mt_mean": pytest.approx(3.25), "accuracy": pytest.approx(0.75)}
    with pytest.raises(ValueError, match="same n"):
        evaluate_retrieval(retrieved[:3], experts, distance=mean_abs_distance)


def test_baselines_end_to_end_with_dtw_mt():
    """Two task kinds; the nearest neighbour in a made-up embedding retrieves the right kind, chance does not."""
    rng = np.random.default_rng(0)
    # training demos: 5 "push along +y" (close gripper), 5 "lift along +z" (hold gripper)
    train = np.stack(
        [straight_trajectory(1, 0.10 + 0.002 * i, gripper=1) for i in range(5)]
        + [straight_trajectory(2, 0.10 + 0.002 * i, gripper=2) for i in range(5)]
    )
    train_emb = np.concatenate([np.tile([1.0, 0.0], (5, 1)), np.tile([0.0, 1.0], (5, 1))]) + rng.normal(
        0, 0.01, (10, 2)
    )
    # test pairs: two pushes, one lift; their embeddings point at their kind
    experts = np.stack(
        [straight_trajectory(1, 0.105, 1), straight_trajectory(1, 0.095, 1), straight_trajectory(2, 0.1, 2)]
    )
    pair_emb = np.array([[2.0, 0.1], [1.0, -0.2], [0.0, 1.0]])
    nn = nearest_neighbour(pair_emb, train_emb)
    assert (nn[:2] < 5).all() and nn[2] >= 5
    nn_score = evaluate_retrieval(train[nn], experts)
    assert nn_score["accuracy"] == 1.0 and nn_score["dtw_mt_mean"] < 2
    draws = chance_baseline(len(experts), len(train), n_draws=10, seed=0)  # (n, draws)
    chance_score = evaluate_retrieval(train[draws.T], experts)
    assert chance_score["dtw_mt_mean"] > 5 * nn_score["dtw_mt_mean"]
    assert chance_score["accuracy"] < 1.0
    # identical trajectories score 0
    assert evaluate_retrieval(experts, experts) == {"dtw_mt_mean": 0.0, "accuracy": 1.0}


def test_the_thesis_tables_draw_ten_chance_demonstrations_per_pair():
    """Tables 5-4/5-5's and the encoder's chance rows draw 10 random training demonstrations per
    test pair (the default the train_encoder and train_decoder stages use); each index a row of
    the training set."""
    draws = chance_baseline(7, 40, seed=3)
    assert draws.shape == (7, 10)
    assert draws.min() >= 0 and draws.max() < 40
    assert chance_baseline(7, 40, seed=3, pair_major=True).shape == (7, 10)
