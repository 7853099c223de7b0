"""Copies among demonstrations: the same path recorded (or exported) more than once.

The DME export holds many: 440 of its 1225 demonstrations repeat another's path (every
waypoint's position equal to 1e-9 m, most of them bit for bit), and 123 sets of copies span
more than one pair. A copy on both sides of a split lets retrieval look the answer up, so
:func:`trajsynth.evaluation.folds.fold_demos` keeps every copy of a held-out demonstration
out of the data a fold learns from, and ``same_pair`` compares only distinct demonstrations.

Two demonstrations are copies when every waypoint's position is within ``tolerance_m`` of the
other's in each coordinate (the Chebyshev distance of the flattened paths); orientation and
gripper are not compared, since a path repeated to the micrometre with another orientation is an
edit of one demonstration, not a second person's. On the export the count is the same for any
tolerance from 1e-9 m to 1 mm (440), and grows from 2 mm on (447), so the default 1 mm sits on
that plateau. Copy sets are the connected components of the relation (scipy's KD-tree finds the
pairs, scipy.sparse.csgraph the components).
"""

from __future__ import annotations

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components
from scipy.spatial import cKDTree

from .records import POSITION


def copy_labels(trajs: np.ndarray, tolerance_m: float) -> np.ndarray:
    """(D,) copy-set label of every demonstration of ``trajs`` (D, T, 10): equal labels are
    copies of each other; a demonstration without a copy has a label of its own."""
    if not tolerance_m >= 0:
        raise ValueError(f"evaluate.groups.copy_tolerance_m must be >= 0, got {tolerance_m!r}")
    trajs = np.asarray(trajs, dtype=np.float64)
    paths = trajs[..., POSITION].reshape(len(trajs), trajs.shape[1] * 3)  # (D, T * 3); -1 fails for D = 0
    n = len(paths)
    if n == 0:
        return np.zeros(0, dtype=int)
    links = np.array(sorted(cKDTree(paths).query_pairs(tolerance_m, p=np.inf)), dtype=int).reshape(-1, 2)
    graph = coo_matrix((np.ones(len(links)), (links[:, 0], links[:, 1])), shape=(n, n))
    return connected_components(graph, directed=False)[1]


def copies_of(labels: np.ndarray, demos: np.ndarray) -> np.ndarray:
    """Every demonstration (sorted ids) that is a copy of one of ``demos``, ``demos`` included."""
    labels = np.asarray(labels)
    return np.flatnonzero(np.isin(labels, labels[np.asarray(demos, dtype=int)]))


def distinct(labels: np.ndarray, demos: np.ndarray) -> np.ndarray:
    """``demos`` with copies left out: the first of each copy set, in the given order."""
    demos = np.asarray(demos, dtype=int)
    _, first = np.unique(np.asarray(labels)[demos], return_index=True)
    return demos[np.sort(first)]
