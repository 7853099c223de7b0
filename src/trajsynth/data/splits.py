"""Train/test splits by group (object, or pair where objects are unknown): no group in both."""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np
from sklearn.model_selection import GroupShuffleSplit


def split_groups(
    groups: Sequence, test_fraction: float, seed: int, folds: Mapping[str, int] | None = None
) -> np.ndarray:
    """Return a (n,) array of "train"/"test" for items labelled by ``groups``.

    With ``folds`` (object -> fold, from folds.json) one fold, drawn with the seed, is the
    test split, as in the dataset's own cross-validation; otherwise a seeded
    GroupShuffleSplit holds out about ``test_fraction`` of the groups.
    """
    groups = np.asarray([str(g) for g in groups])
    if folds and all(g in folds for g in groups):
        fold_of = np.array([folds[g] for g in groups])
        test_fold = np.random.default_rng(seed).choice(np.unique(fold_of))
        return np.where(fold_of == test_fold, "test", "train")
    splitter = GroupShuffleSplit(n_splits=1, test_size=test_fraction, random_state=seed)
    _, test_idx = next(splitter.split(np.zeros(len(groups)), groups=groups))
    out = np.full(len(groups), "train", dtype=object)
    out[test_idx] = "test"
    return out.astype(str)
