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

from ..io import atomic_path, check_finite_arrays, read_parquet, reading, write_parquet

POSE_COLUMNS = ["px", "py", "pz", "qx", "qy", "qz", "qw"]
PAIR_COLUMNS = ["pair_id", "split", "expert_demo_id", "nn_demo_id"]  # what the later stages read
DEMO_COLUMNS = ["pair_id", "split", *POSE_COLUMNS]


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
            write_parquet(self.pairs, tmp / "pairs.parquet")
            write_parquet(self.demos, tmp / "demos.parquet")

    @classmethod
    def load(cls, folder: str | Path) -> Contexts:
        """A missing or damaged file is one line naming it and the export_contexts stage
        (trajsynth.io); so is one without the columns the later stages read, with embedding
        columns other than ``e0`` to ``e{M-1}`` or with a NaN among its embeddings or poses."""
        folder = Path(folder)
        pairs_path, demos_path = folder / "pairs.parquet", folder / "demos.parquet"
        out = cls(
            read_parquet(pairs_path, stage="export_contexts", columns=PAIR_COLUMNS),
            read_parquet(demos_path, stage="export_contexts", columns=DEMO_COLUMNS),
        )
        with reading(pairs_path, "export_contexts"):
            m = len(out.embedding_columns)
            if m == 0 or out.embedding_columns != [f"e{i}" for i in range(m)]:
                raise ValueError(f"{m} embedding columns {out.embedding_columns[:3]}, expected e0 to e{max(m - 1, 0)}")
            check_finite_arrays({"embedding": out.pair_embedding})
        with reading(demos_path, "export_contexts"):
            check_finite_arrays({"start pose": out.start_pose})
        return out
