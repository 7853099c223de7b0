"""The retrieval baselines of thesis Section 5-5-3 (Tables 5-4 and 5-5), after Sung et al. [3].

- Expert: each test pair is scored against its optimal demonstration (the one with the
  smallest mean DTW-MT to the pair's other demonstrations), held out with the whole pair.
- Nearest neighbour: embed the test pair with the DME encoder and return the training
  demonstration whose embedding is most similar (dot product, Section 4-3).
- Chance: a random training demonstration, drawn ``n_draws`` times with a seed
  (:func:`chance_baseline`, the one place chance draws are made).

A retrieved demonstration per pair (the nearest neighbour) is scored like every other answer,
by :func:`trajsynth.evaluation.synthesis.summary_row`; :func:`evaluate_retrieval` scores the
chance draws over every (draw, pair) case: mean DTW-MT and accuracy, the share below the
threshold (10 for retrieval, Section 5-3). The gripper share differences of Table 5-5 are
:func:`trajsynth.metrics.gripper_share_difference`.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import torch

from ..data.records import GRIPPER_STATES
from ..metrics import ACCURACY_THRESHOLD_GENERATED, dtw_mt, gripper_share_difference, optimal_demos
from .synthesis import summary_row

CHANCE_DRAWS = 10  # random demonstrations per test pair in the thesis tables' chance rows


def expert_demos(dtw: np.ndarray, demo_pair: np.ndarray, pair_idx: np.ndarray) -> np.ndarray:
    """The expert (optimal) demonstration of every pair in ``pair_idx``: (n,) dataset demo indices.

    ``dtw`` (D, D) DTW-MT over all demonstrations, ``demo_pair`` (D,) the pair of each. A pair
    with one demonstration gets that one; a pair with none cannot be scored and is refused.
    """
    experts = optimal_demos(dtw, demo_pair, pair_idx)
    missing = np.asarray(pair_idx)[experts < 0]
    if missing.size:
        raise ValueError(
            f"pairs {missing[:10].tolist()} have no demonstration, so no expert; leave them out of the evaluation"
        )
    return experts


def nearest_neighbour(pair_emb: np.ndarray | torch.Tensor, train_traj_emb: np.ndarray | torch.Tensor) -> np.ndarray:
    """For each pair embedding (P, M) the row of the most similar training demo embedding (D_train, M).

    Similarity is the dot product (the DME's sim); ties go to the lower row. Returns (P,)
    indices into ``train_traj_emb``'s rows (map them to dataset demo indices with the
    caller's list of training demos).
    """
    pair_emb = torch.as_tensor(pair_emb, dtype=torch.float64)
    train_traj_emb = torch.as_tensor(train_traj_emb, dtype=torch.float64)
    if pair_emb.ndim != 2 or train_traj_emb.ndim != 2 or pair_emb.shape[1] != train_traj_emb.shape[1]:
        raise ValueError(
            f"nearest_neighbour: need (P, M) and (D, M) embeddings, got {tuple(pair_emb.shape)} and "
            f"{tuple(train_traj_emb.shape)}"
        )
    if train_traj_emb.shape[0] == 0:
        raise ValueError("nearest_neighbour: no training demonstration to retrieve")
    sims = pair_emb @ train_traj_emb.T  # (P, D_train)
    return sims.argmax(1).numpy()


def chance_baseline(
    n_queries: int, n_train: int, *, n_draws: int = CHANCE_DRAWS, seed: int = 0, pair_major: bool = False
) -> np.ndarray:
    """Random training demonstrations: (n_queries, n_draws) row indices in [0, n_train), each
    query pair's draws; every index uniformly at random, the same seed giving the same draws.

    The generator's numbers fill the draws draw by draw (every pair's first draw, then every
    pair's second, ...) or, with ``pair_major``, pair by pair. The published numbers were drawn
    both ways (the encoder's baselines and the cross-validation draw by draw, Table 5-5 pair by
    pair), so one order for all would change one of them.
    """
    if n_train < 1:
        raise ValueError("chance_baseline: no training demonstration to draw from")
    if n_draws < 1 or n_queries < 0:
        raise ValueError(f"chance_baseline: need n_draws >= 1 and n_queries >= 0, got {n_draws}, {n_queries}")
    rng = np.random.default_rng(seed)
    if pair_major:
        return rng.integers(0, n_train, size=(n_queries, n_draws))
    return rng.integers(0, n_train, size=(n_draws, n_queries)).T


def retrieval_distances(
    retrieved_trajs: np.ndarray,
    expert_trajs: np.ndarray,
    distance: Callable[[np.ndarray, np.ndarray], float] | None = None,
) -> np.ndarray:
    """DTW-MT of each retrieved trajectory to its expert: (n, T, 10) x (n, T', 10) -> (n,).

    ``retrieved_trajs`` may carry a leading draws axis, (n_draws, n, T, 10) -> (n_draws, n).
    ``distance`` defaults to :func:`trajsynth.metrics.dtw_mt`.
    """
    distance = dtw_mt if distance is None else distance
    retrieved = np.asarray(retrieved_trajs, dtype=np.float64)
    expert = np.asarray(expert_trajs, dtype=np.float64)
    if expert.ndim != 3 or retrieved.ndim not in (3, 4) or retrieved.shape[-3] != expert.shape[0]:
        raise ValueError(
            f"retrieval_distances: need experts (n, T, 10) and retrieved (n, T, 10) or (draws, n, T, 10) "
            f"with the same n, got {expert.shape} and {retrieved.shape}"
        )
    flat = retrieved.reshape(-1, *retrieved.shape[-2:])  # (draws * n, T, 10)
    n = expert.shape[0]
    out = np.array([distance(flat[i], expert[i % n]) for i in range(len(flat))], dtype=np.float64)
    return out.reshape(retrieved.shape[:-2])


def evaluate_retrieval(
    retrieved_trajs: np.ndarray,
    expert_trajs: np.ndarray,
    threshold: float = ACCURACY_THRESHOLD_GENERATED,
    distance: Callable[[np.ndarray, np.ndarray], float] | None = None,
) -> dict[str, float]:
    """Mean DTW-MT to the experts and accuracy, the share with DTW-MT < ``threshold``, over every
    retrieved trajectory (the chance row of :func:`retrieval_baselines`).

    With a draws axis (chance) both numbers are the mean over draws, which equals the mean
    over all (draw, pair) cases since every draw has the same pairs.
    """
    d = retrieval_distances(retrieved_trajs, expert_trajs, distance)
    if d.size == 0:
        raise ValueError("evaluate_retrieval: nothing to evaluate")
    return {"dtw_mt_mean": float(d.mean()), "accuracy": float((d < threshold).mean())}


def retrieval_baselines(nn_trajs: np.ndarray, chance_trajs: np.ndarray, expert_trajs: np.ndarray) -> dict[str, float]:
    """The nearest-neighbour and chance rows of Tables 5-4 and 5-5 as flat metrics
    (``nn/dtw_mt``, ``nn/accuracy``, ``nn/share_diff_open``, ..., ``chance/...``).

    ``nn_trajs`` (n, T, 10) one retrieved demonstration per pair, ``chance_trajs`` (n, draws, T, 10),
    ``expert_trajs`` (n, T, 10). The nearest neighbour is scored by the function that scores its
    row of Table 5-4 (:func:`~trajsynth.evaluation.synthesis.summary_row`); chance over every
    (draw, pair) case.
    """
    nn = summary_row("nearest_neighbour", nn_trajs, expert_trajs)
    chance = evaluate_retrieval(np.swapaxes(chance_trajs, 0, 1), expert_trajs)  # (draws, n, T, 10)
    out = {}
    for name, trajs, dtw_mt_mean, acc in (
        ("nn", nn_trajs, nn["dtw_mt"], nn["accuracy"]),
        ("chance", chance_trajs, chance["dtw_mt_mean"], chance["accuracy"]),
    ):
        out[f"{name}/dtw_mt"], out[f"{name}/accuracy"] = dtw_mt_mean, acc
        diff = gripper_share_difference(trajs, expert_trajs)
        out.update({f"{name}/share_diff_{s}": float(v) for s, v in zip(GRIPPER_STATES, diff)})
    return out
