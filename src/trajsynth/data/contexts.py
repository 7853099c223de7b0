"""The context vectors of thesis Section 3-2: what `export_contexts` writes under data/contexts/.

- ``pairs.parquet``: one row per pair (``pair_id`` = row of the processed pairs table):
  ``split, object_id, family, instruction``, the M-dimensional DME embedding ``e0 .. e{M-1}``,
  ``expert_demo_id`` (the pair's optimal demonstration: smallest mean DTW-MT to the pair's
  other demonstrations; -1 for a pair without demonstrations) and ``nn_demo_id`` (the
  training demonstration whose embedding is most similar: the DME nearest neighbour).
- ``demos.parquet``: one row per demonstration (``demo_id`` = row of the processed demos
  table): ``pair_id, split, family`` and its start pose ``px, py, pz, qx, qy, qz, qw``.

The context of a demonstration is its pair's embedding followed by its own start pose
(position 3 + quaternion 4), so c has M + 7 entries.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from ..io import atomic_path, read_parquet

POSE_COLUMNS = ["px", "py", "pz", "qx", "qy", "qz", "qw"]


@dataclass
class Contexts:
    pairs: pd.DataFrame
    demos: pd.DataFrame

    @property
    def embedding_columns(self) -> list[str]:
        return [c for c in self.pairs.columns if c.startswith("e") and c[1:].isdigit()]

    @property
    def pair_embedding(self) -> np.ndarray:
        """(P, M) float32."""
        return self.pairs[self.embedding_columns].to_numpy(np.float32)

    @property
    def start_pose(self) -> np.ndarray:
        """(D, 7) float64."""
        return self.demos[POSE_COLUMNS].to_numpy(np.float64)

    def demo_context(self, demo_ids: np.ndarray, pose_of: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
        """(embedding (n, M), start pose (n, 7)) for demonstrations ``demo_ids``; the start pose
        of ``pose_of`` demos instead where given (e.g. the nearest neighbour's)."""
        demo_ids = np.asarray(demo_ids)
        pair_ids = self.demos["pair_id"].to_numpy()[demo_ids]
        poses = self.start_pose[demo_ids if pose_of is None else np.asarray(pose_of)]
        return self.pair_embedding[pair_ids], poses

    def save(self, folder: str | Path) -> None:
        with atomic_path(folder) as tmp:
            tmp.mkdir()
            self.pairs.to_parquet(tmp / "pairs.parquet", index=False)
            self.demos.to_parquet(tmp / "demos.parquet", index=False)

    @classmethod
    def load(cls, folder: str | Path) -> Contexts:
        """A missing or damaged file is one line naming it and the export_contexts stage (trajsynth.io)."""
        folder = Path(folder)
        return cls(
            read_parquet(folder / "pairs.parquet", stage="export_contexts"),
            read_parquet(folder / "demos.parquet", stage="export_contexts"),
        )
