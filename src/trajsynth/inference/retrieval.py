"""Retrieval: the training demonstrations and pairs nearest to a query, and the retrieved pool.

Shared by the evaluation's floors (``dme_nn``, ``raw_feature_nn``, ``raw_pool_mbr``), the
decodings that start from or select against the pool, and the bundle that answers a new query,
so a deployed model retrieves exactly as its scores were computed.

- the DME's neighbours: dot-product similarity of a pair's embedding to the training
  demonstrations' embeddings;
- raw features: the bag of words and the point-cloud grid, each L2-normalised, compared by cosine;
- the retrieved pool: the demonstrations of the ``pool_pairs`` raw-feature nearest training
  pairs, each weighted ``exp((cosine - best cosine) / temperature)``, and its minimum-Bayes-risk
  pick.
"""

from __future__ import annotations

import numpy as np

from .selection import risk_matrix


def neighbours(pair_emb: np.ndarray, train_demo_emb: np.ndarray, k: int) -> np.ndarray:
    """(n, k) rows of ``train_demo_emb`` most similar (dot product, the DME's sim) to each pair
    embedding, most similar first; ties go to the lower row."""
    sims = np.asarray(pair_emb, dtype=np.float64) @ np.asarray(train_demo_emb, dtype=np.float64).T  # (n, D)
    return np.argsort(-sims, axis=1, kind="stable")[:, :k]


def raw_features(pc_grid: np.ndarray, bow: np.ndarray) -> np.ndarray:
    """Bag-of-words and grid, each L2-normalised so both count alike, side by side: (P, V + G)."""

    def unit(a):
        a = np.asarray(a, dtype=np.float64)
        return a / np.maximum(np.linalg.norm(a, axis=1, keepdims=True), 1e-12)

    return np.concatenate([unit(bow), unit(pc_grid)], axis=1)


def raw_feature_nn(test_features: np.ndarray, train_features: np.ndarray) -> np.ndarray:
    """(n,) row of the most cosine-similar training pair for each test pair (a query's own norm
    scales its whole row of similarities, so only the training rows are normalised)."""
    b = train_features / np.maximum(np.linalg.norm(train_features, axis=1, keepdims=True), 1e-12)
    return np.argmax(test_features @ b.T, axis=1)


def raw_feature_neighbours(
    test_features: np.ndarray, train_features: np.ndarray, k: int, temperature: float
) -> tuple[np.ndarray, np.ndarray]:
    """(n, k) rows of the k most cosine-similar training pairs for each test pair, most similar
    first (ties: the lower row), and (n, k) their weights exp((sim - best sim) / temperature),
    so the nearest pair weighs 1 and a pair ``temperature`` less similar 1/e."""
    if not temperature > 0:
        raise ValueError(f"evaluate.pool_temperature must be > 0, got {temperature!r}")
    b = train_features / np.maximum(np.linalg.norm(train_features, axis=1, keepdims=True), 1e-12)
    a = test_features / np.maximum(np.linalg.norm(test_features, axis=1, keepdims=True), 1e-12)
    sims = a @ b.T  # (n, P_train) cosine
    rows = np.argsort(-sims, axis=1, kind="stable")[:, :k]
    near = np.take_along_axis(sims, rows, axis=1)
    return rows, np.exp((near - near[:, :1]) / temperature)


def pool_medoid(pool: np.ndarray, weights: np.ndarray, dtw: np.ndarray) -> int:
    """The member of ``pool`` (indices into ``dtw``, (D, D) candidate x reference) with the
    smallest weighted DTW-MT to the whole pool (its own zero included); the first on ties."""
    pool = np.asarray(pool)
    return int(pool[np.argmin(dtw[np.ix_(pool, pool)] @ np.asarray(weights, dtype=np.float64))])


def pool_mbr_pick(pool_trajs: np.ndarray, weights: np.ndarray) -> int:
    """Row of ``pool_trajs`` (R, T, 10) with the smallest weighted risk (the selection's
    expert-weighted DTW-MT, :func:`trajsynth.inference.selection.risk_matrix`) to the pool."""
    return int(np.argmin(risk_matrix(pool_trajs) @ np.asarray(weights, dtype=np.float64)))
