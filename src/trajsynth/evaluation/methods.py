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
- ``hover_far``: one constant pose ``FAR_M`` (1 m) from the part along the training
  demonstrations' mean start direction, identity orientation, gripper closed: no input used.
  It games the published DTW-MT (whose weights make every cost far from the part near zero);
- ``stand_still_far``: the protocol's start waypoint moved out along its own direction to
  ``FAR_M`` from the part and held;
- ``raw_pool_mbr_x2`` / ``_x3``: the ``raw_pool_mbr`` answer with its positions scaled away from
  the part by 2 / 3 (same shape, further out): on an honest metric no better than unscaled;
- ``random_replay_rmbr``: the generator-free control of the pool decodings: ``n_candidates``
  random training demonstrations, each replayed from the pool pick's start, and of them the one
  the retrieved pool agrees with most (the selection of ``rnn_mdn_*_rstart_rmbr`` without a model);
- ``oracle_retrieval``: the training demonstration closest to the expert (reads the expert: the
  ceiling of any retrieval);
- ``same_pair``: every two distinct demonstrations of the test pair (copies left out), one scored
  against the other: how much people differ on one task;
- ``same_pair_medoid``: the pair's other demonstrations against its expert (the first version's
  ``same_pair``; the expert minimises exactly that sum, so it is a lower bound, not the human level).
"""

from __future__ import annotations

import numpy as np

from ..data.offsets import integrate_offsets, to_offsets
from ..data.records import POSE, POSITION, QUATERNION
from ..metrics import dtw_mt_matrix

PROTOCOLS = ("fair", "thesis")
FLOORS = ("stand_still", "nn_replay", "knn_medoid", "raw_feature_nn", "raw_pool_mbr", "dme_nn", "chance")
# Answers that game a metric instead of doing the task: an honest metric ranks them at or below chance
GAMING_FLOORS = ("hover_far", "stand_still_far", "raw_pool_mbr_x2", "raw_pool_mbr_x3")
CONTROLS = ("random_replay_rmbr",)  # the pool selection without a generator
CEILINGS = ("oracle_retrieval", "same_pair", "same_pair_medoid")
FAR_M = 1.0  # metres from the part of the far-away floors
SCALES = (2.0, 3.0)  # the scaled-away floors' factors
PROTOCOL_DEPENDENT = ("stand_still", "nn_replay")  # the other baselines ignore the start pose


def medoid(candidates: np.ndarray, dtw: np.ndarray) -> np.ndarray:
    """For each row of ``candidates`` (n, k) indices into ``dtw`` (D, D), the candidate with the
    smallest mean DTW-MT to the other k-1 (the first of them on ties): (n,)."""
    candidates = np.asarray(candidates)
    sub = dtw[candidates[:, :, None], candidates[:, None, :]]  # (n, k, k), zero diagonal
    return candidates[np.arange(len(candidates)), np.argmin(sub.sum(axis=2), axis=1)]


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


def hover_far(n: int, steps: int, direction: np.ndarray) -> np.ndarray:
    """(n, steps, 10): one constant pose ``FAR_M`` from the part along ``direction`` (3,),
    identity orientation, gripper closed; the same for every pair."""
    d = np.asarray(direction, dtype=float)
    if not np.linalg.norm(d) > 1e-12:  # no direction to go out along: straight up
        d = np.array([0.0, 0.0, 1.0])
    wp = np.zeros(10)
    wp[1] = 1.0  # closed
    wp[POSITION] = FAR_M * d / np.linalg.norm(d)
    wp[QUATERNION] = (0.0, 0.0, 0.0, 1.0)
    return np.broadcast_to(wp, (n, steps, 10)).copy()


def pushed_out(start: np.ndarray, distance: float = FAR_M) -> np.ndarray:
    """(n, 10) ``start`` waypoints with their positions moved along their own direction from
    the part to ``distance`` metres; orientation and gripper kept."""
    out = np.array(start, dtype=float, copy=True)
    p = out[:, POSITION]
    norm = np.linalg.norm(p, axis=1, keepdims=True)
    p = np.where(norm > 1e-12, p, [0.0, 0.0, 1.0])  # a start at the part itself goes out straight up
    out[:, POSITION] = distance * p / np.linalg.norm(p, axis=1, keepdims=True)
    return out


def scaled_away(trajs: np.ndarray, factor: float) -> np.ndarray:
    """``trajs`` (..., T, 10) with every position multiplied by ``factor`` (the part is the origin)."""
    out = np.array(trajs, dtype=float, copy=True)
    out[..., POSITION] *= factor
    return out


def replay(source: np.ndarray, start: np.ndarray) -> np.ndarray:
    """The offsets of ``source`` (n, T, 10) applied from ``start`` (n, 10)'s pose; gripper
    statuses are the source's."""
    offsets = to_offsets(source)  # (n, T, 10), each trajectory's own
    return integrate_offsets(offsets, start[:, POSITION], start[:, QUATERNION])


def oracle(expert: np.ndarray, train_traj: np.ndarray) -> np.ndarray:
    """(n,) row of ``train_traj`` with the smallest DTW-MT to each expert."""
    return np.argmin(dtw_mt_matrix(list(train_traj), list(expert), progress=False).T, axis=1)


CHOSEN = "generator_chosen"  # the row of the generator each fold's validation pairs chose
