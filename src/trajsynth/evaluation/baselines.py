"""The retrieval baselines of thesis Section 5-5-3 (Tables 5-4 and 5-5), after Sung et al. [3].

- Expert: each test pair is scored against its optimal demonstration (the one with the
  smallest mean DTW-MT to the pair's other demonstrations), held out with the whole pair.
- Nearest neighbour: embed the test pair with the DME encoder and return the training
  demonstration whose embedding is most similar (dot product, Section 4-3).
- Chance: a random training demonstration, drawn ``n_draws`` times with a seed.

:func:`evaluate_retrieval` scores retrieved trajectories against the experts: mean
DTW-MT and accuracy, the share below a threshold (10 for retrieval, Section 5-3). The gripper
share differences of Table 5-5 are left to the caller.
"""

from __future__ import annotations

from typing import Callable

import numpy as np
import torch

from ..metrics import ACCURACY_THRESHOLD_GENERATED, dtw_mt
from ..training.encoder_training import optimal_demos



def expert_demos(dtw: np.ndarray, demo_pair: np.ndarray, pair_idx: np.ndarray) -> np.ndarray:
    """The expert (optimal) demonstration of every pair in ``pair_idx``: (n,) dataset demo indices.

    ``dtw`` (D, D) DTW-MT over all demonstrations, ``demo_pair`` (D,) the pair of each. A pair
    with one demonstration gets that one; a pair with none cannot be scored and is refused.
    """
    experts = optimal_demos(dtw, demo_pair, pair_idx)
    missing = np.asarray(pair_idx)[experts < 0]
    if missing.size:
        raise ValueError(f"pairs {missing[:10].tolist()} have no demonstration, so no expert; leave them out of the evaluation")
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
        raise ValueError(f"nearest_neighbour: need (P, M) and (D, M) embeddings, got {tuple(pair_emb.shape)} and {tuple(train_traj_emb.shape)}")
    if train_traj_emb.shape[0] == 0:
        raise ValueError("nearest_neighbour: no training demonstration to retrieve")
    sims = pair_emb @ train_traj_emb.T  # (P, D_train)
    return sims.argmax(1).numpy()


def chance_baseline(n_queries: int, n_train: int, *, n_draws: int = 10, seed: int = 0) -> np.ndarray:
    """Random training demonstrations: (n_draws, n_queries) row indices in [0, n_train).

    Each draw picks, for every query pair, one training demonstration uniformly at random;
    the same seed gives the same draws. Score every draw and average (``evaluate_retrieval``
    accepts the (n_draws, n_queries, T, 10) stack directly).
    """
    if n_train < 1:
        raise ValueError("chance_baseline: no training demonstration to draw from")
    if n_draws < 1 or n_queries < 0:
        raise ValueError(f"chance_baseline: need n_draws >= 1 and n_queries >= 0, got {n_draws}, {n_queries}")
    return np.random.default_rng(seed).integers(0, n_train, size=(n_draws, n_queries))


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
    """Mean DTW-MT to the experts and accuracy, the share with DTW-MT < ``threshold`` (Table 5-4).

    With a draws axis (chance) both numbers are the mean over draws, which equals the mean
    over all (draw, pair) cases since every draw has the same pairs.
    """
    d = retrieval_distances(retrieved_trajs, expert_trajs, distance)
    if d.size == 0:
        raise ValueError("evaluate_retrieval: nothing to evaluate")
    return {"dtw_mt_mean": float(d.mean()), "accuracy": float((d < threshold).mean())}
