"""Groups of pairs that must stay on one side of a split, and grouped cross-validation folds.

With object ids (raw layout, synthetic data) a pair's group is its object. The DME export has
none, so :func:`export_groups` rebuilds them from what it has (rule and effect in docs/evaluation.md):

- *adjacent parts of one object*: the export is sorted by point-cloud file, so consecutive
  pair rows whose centred grids correlate at ``adjacent_corr`` or more are one object;
- *near-duplicate clouds*: any two pairs whose centred grids correlate at ``duplicate_corr``
  or more (the same part captured twice);
- *the same instruction*: pairs whose bag-of-words is identical (``same_instruction``), so a
  test instruction is never seen word for word in training.

Groups are the connected components of the union of those links (scipy.sparse.csgraph).
"""

from __future__ import annotations

import numpy as np
import pandas as pd
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components
from sklearn.model_selection import GroupKFold, GroupShuffleSplit


def export_groups(
    pc_grid: np.ndarray,
    bow: np.ndarray,
    *,
    adjacent_corr: float,
    duplicate_corr: float,
    same_instruction: bool,
) -> np.ndarray:
    """(P,) group label of every pair of the export (labels 0..G-1 in order of first appearance)."""
    pc = np.asarray(pc_grid, dtype=float)
    z = pc - pc.mean(axis=0)
    z /= np.maximum(np.linalg.norm(z, axis=1, keepdims=True), 1e-12)
    corr = z @ z.T  # (P, P)
    n = len(pc)
    links = corr >= duplicate_corr
    adjacent = np.flatnonzero(np.einsum("ij,ij->i", z[:-1], z[1:]) >= adjacent_corr)
    links[adjacent, adjacent + 1] = True
    if same_instruction:
        _, words = np.unique(np.asarray(bow), axis=0, return_inverse=True)
        links |= words.reshape(-1)[:, None] == words.reshape(-1)[None, :]
    rows, cols = np.nonzero(links)
    _, labels = connected_components(coo_matrix((np.ones(len(rows)), (rows, cols)), shape=(n, n)), directed=False)
    _, first = np.unique(labels, return_index=True)
    order = np.argsort(np.argsort(first))  # relabel by first appearance: stable, readable labels
    return order[labels]


def pair_groups(ds, groups) -> np.ndarray:
    """(P,) group of every pair of a ProcessedDataset: its object, or for the export (no object
    ids) the rule of :func:`export_groups` with the settings ``groups`` (``evaluate.groups``)."""
    if ds.meta.get("source") == "dme_npy":
        return export_groups(
            ds.pc_grid,
            ds.bow,
            adjacent_corr=groups.adjacent_corr,
            duplicate_corr=groups.duplicate_corr,
            same_instruction=groups.same_instruction,
        )
    return pd.factorize(ds.pairs["object_id"])[0]


def grouped_folds(groups, n_folds: int, seed: int) -> np.ndarray:
    """(P,) fold 0..n_folds-1 of every pair; no group in two folds, folds of similar size.

    GroupKFold balances fold sizes; the groups are shuffled by their seeded order first so that
    another seed gives other folds.
    """
    groups = np.asarray(groups)
    uniq, inverse = np.unique(groups, return_inverse=True)
    if len(uniq) < n_folds:
        raise ValueError(f"grouped_folds: {len(uniq)} groups cannot fill {n_folds} folds")
    shuffled = np.random.default_rng(seed).permutation(len(uniq))[inverse.reshape(-1)]
    folds = np.empty(len(groups), dtype=int)
    for k, (_, test) in enumerate(GroupKFold(n_splits=n_folds).split(np.zeros(len(groups)), groups=shuffled)):
        folds[test] = k
    return folds


def validation_split(train_idx: np.ndarray, groups, fraction: float, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """Carve a validation set out of the training pairs ``train_idx``, by group: (train, val)."""
    train_idx = np.asarray(train_idx)
    g = np.asarray(groups)[train_idx]
    splitter = GroupShuffleSplit(n_splits=1, test_size=fraction, random_state=seed)
    fit, val = next(splitter.split(np.zeros(len(train_idx)), groups=g))
    return np.sort(train_idx[fit]), np.sort(train_idx[val])
