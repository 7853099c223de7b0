"""Floors, ceilings and the two protocols of the cross-validated evaluation.

Every method answers a test pair with a set of trajectories at the decoder's resolution
(``(k, T, 10)``; one for retrieval, ``n_samples`` for a generator, the other demonstrations
for the same-pair spread), scored against the pair's expert by :mod:`.scoring`.

Protocols (the start waypoint a method that needs one is given):

- ``fair``: a method sees the test pair's point cloud and instruction and the training data.
  The start waypoint (pose and gripper status) is the retrieved (DME nearest-neighbour)
  demonstration's first waypoint.
- ``thesis``: Table 5-3 as published: the expert's start pose is given (part of the answer),
  the first gripper status is still the retrieved one (never the expert's).

Floors and ceilings (names as in headline.csv):

- ``stand_still``: the start waypoint held for every step;
- ``dme_nn``: the DME nearest neighbour as it is (the thesis's state of the art);
- ``nn_replay``: the nearest neighbour's offsets applied from the protocol's start pose;
- ``knn_medoid``: of the k nearest training demonstrations, the one with the smallest mean
  DTW-MT to the other k-1;
- ``raw_feature_nn``: the optimal demonstration of the training pair most similar by cosine on
  bag-of-words and point-cloud grid (each L2-normalised), no learned encoder;
- ``raw_pool_mbr``: the demonstrations of the ``pool_pairs`` raw-feature nearest training pairs
  (the retrieved pool; each weighted by its pair's similarity), and of them the one with the
  smallest weighted DTW-MT to the others (minimum Bayes risk among retrieved demonstrations);
- ``chance``: random training demonstrations;
- ``oracle_retrieval``: the training demonstration closest to the expert (reads the expert: the
  ceiling of any retrieval);
- ``same_pair``: the test pair's other demonstrations (reads them: the human level).
"""

from __future__ import annotations

import numpy as np

from ..data.offsets import integrate_offsets, to_offsets
from ..data.records import POSE, POSITION, QUATERNION
from ..metrics import dtw_mt_matrix

PROTOCOLS = ("fair", "thesis")
FLOORS = ("stand_still", "nn_replay", "knn_medoid", "raw_feature_nn", "raw_pool_mbr", "dme_nn", "chance")
CEILINGS = ("oracle_retrieval", "same_pair")
PROTOCOL_DEPENDENT = ("stand_still", "nn_replay")  # the other baselines ignore the start pose


def neighbours(pair_emb: np.ndarray, train_demo_emb: np.ndarray, k: int) -> np.ndarray:
    """(n, k) rows of ``train_demo_emb`` most similar (dot product, the DME's sim) to each pair
    embedding, most similar first; ties go to the lower row."""
    sims = np.asarray(pair_emb, dtype=np.float64) @ np.asarray(train_demo_emb, dtype=np.float64).T  # (n, D)
    return np.argsort(-sims, axis=1, kind="stable")[:, :k]


def medoid(candidates: np.ndarray, dtw: np.ndarray) -> np.ndarray:
    """For each row of ``candidates`` (n, k) indices into ``dtw`` (D, D), the candidate with the
    smallest mean DTW-MT to the other k-1 (the first of them on ties): (n,)."""
    candidates = np.asarray(candidates)
    sub = dtw[candidates[:, :, None], candidates[:, None, :]]  # (n, k, k), zero diagonal
    return candidates[np.arange(len(candidates)), np.argmin(sub.sum(axis=2), axis=1)]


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
    """The member of ``pool`` (indices into ``dtw``) with the smallest weighted DTW-MT to the
    whole pool (its own zero included); the first on ties."""
    pool = np.asarray(pool)
    return int(pool[np.argmin(dtw[np.ix_(pool, pool)] @ np.asarray(weights, dtype=np.float64))])


def start_waypoints(protocol: str, retrieved: np.ndarray, expert: np.ndarray | None = None) -> np.ndarray:
    """(n, 10) start waypoint each method is given: the retrieved trajectories' first waypoint;
    under ``thesis`` with the expert's pose (``expert`` (n, T, 10) is read only then)."""
    if protocol not in PROTOCOLS:
        raise ValueError(f"unknown protocol {protocol!r}; choose one of {PROTOCOLS}")
    start = np.array(retrieved[:, 0], dtype=float, copy=True)
    if protocol == "thesis":
        start[:, POSE] = expert[:, 0, POSE]
    return start


def stand_still(start: np.ndarray, steps: int) -> np.ndarray:
    """(n, steps, 10): each start waypoint (n, 10) held for every step."""
    return np.repeat(np.asarray(start, dtype=float)[:, None, :], steps, axis=1)


def replay(source: np.ndarray, start: np.ndarray) -> np.ndarray:
    """The offsets of ``source`` (n, T, 10) applied from ``start`` (n, 10)'s pose; gripper
    statuses are the source's."""
    offsets = np.stack([to_offsets(t) for t in source])
    return integrate_offsets(offsets, start[:, POSITION], start[:, QUATERNION])


def oracle(expert: np.ndarray, train_traj: np.ndarray) -> np.ndarray:
    """(n,) row of ``train_traj`` with the smallest DTW-MT to each expert."""
    return np.argmin(dtw_mt_matrix(list(train_traj), list(expert), progress=False).T, axis=1)
