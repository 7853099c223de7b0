"""The DME's training data: a split's pairs (point-cloud grids, bags of words) and
demonstrations (15-waypoint trajectories), as index arrays into one processed dataset."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np


@dataclass(frozen=True)
class EncoderData:
    """The arrays the encoder trains on and the split, as dataset row indices."""

    pc_grid: np.ndarray  # (P, G)
    bow: np.ndarray  # (P, V)
    traj15: np.ndarray  # (D, 15, 10) absolute trajectories
    demo_pair: np.ndarray  # (D,) pair index of every demonstration
    train_pairs: np.ndarray  # (P_train,)
    test_pairs: np.ndarray  # (P_test,)
    train_demos: np.ndarray  # (D_train,)
    test_demos: np.ndarray  # (D_test,)

    def __post_init__(self) -> None:
        n_pairs, n_demos = len(self.pc_grid), len(self.traj15)
        if self.pc_grid.ndim != 2 or self.bow.ndim != 2 or len(self.bow) != n_pairs:
            raise ValueError(
                f"EncoderData: pc_grid {self.pc_grid.shape} and bow {self.bow.shape} must be (P, G) and (P, V)"
            )
        if self.traj15.ndim != 3 or self.traj15.shape[2] != 10:
            raise ValueError(f"EncoderData: traj15 must be (D, T, 10), got {self.traj15.shape}")
        if self.demo_pair.shape != (n_demos,):
            raise ValueError(f"EncoderData: demo_pair must be ({n_demos},), got {self.demo_pair.shape}")
        bad = np.flatnonzero((self.demo_pair < 0) | (self.demo_pair >= n_pairs))
        if bad.size:
            raise ValueError(
                f"EncoderData: demonstration {bad[0]} has pair index {self.demo_pair[bad[0]]}, not in [0, {n_pairs})"
            )
        for name, size in (
            ("train_pairs", n_pairs),
            ("test_pairs", n_pairs),
            ("train_demos", n_demos),
            ("test_demos", n_demos),
        ):
            idx = getattr(self, name)
            if idx.ndim != 1 or (idx.size and (idx.min() < 0 or idx.max() >= size)):
                raise ValueError(f"EncoderData: {name} must be indices in [0, {size})")
        for name in ("pc_grid", "bow", "traj15"):
            values = getattr(self, name)
            if not np.all(np.isfinite(values)):
                row = np.argwhere(~np.isfinite(values))[0][0]
                raise ValueError(f"EncoderData: {name} row {row} is not finite")

    @classmethod
    def from_processed(cls, dataset: Any) -> EncoderData:
        """From a :class:`~trajsynth.data.processed.ProcessedDataset` (or anything with its fields).

        Demonstrations must share their pair's split (the split is by pair), so a test
        pair's demonstrations are all held out.
        """
        demo_pair = dataset.demos["pair_id"].to_numpy().astype(np.int64)
        pair_split = dataset.pairs["split"].to_numpy()
        demo_split = dataset.demos["split"].to_numpy()
        if len(demo_pair) and (demo_pair.min() < 0 or demo_pair.max() >= len(pair_split)):
            raise ValueError(f"demos.pair_id must lie in [0, {len(pair_split)})")
        wrong = np.flatnonzero(demo_split != pair_split[demo_pair])
        if wrong.size:
            d = wrong[0]
            raise ValueError(
                f"demo {d} is in split {demo_split[d]!r} but its pair {demo_pair[d]} is in "
                f"{pair_split[demo_pair[d]]!r} "
                f"({wrong.size} such demos); the split must be by pair"
            )
        return cls(
            pc_grid=np.asarray(dataset.pc_grid, dtype=np.float32),
            bow=np.asarray(dataset.bow, dtype=np.float32),
            traj15=np.asarray(dataset.traj15, dtype=np.float32),
            demo_pair=demo_pair,
            train_pairs=np.flatnonzero(pair_split == "train"),
            test_pairs=np.flatnonzero(pair_split == "test"),
            train_demos=np.flatnonzero(demo_split == "train"),
            test_demos=np.flatnonzero(demo_split == "test"),
        )
