"""The processed dataset: what `preprocess` writes under data/processed/ and every later stage reads.

Files (written together into one folder, atomically):

- ``pairs.parquet``: one row per point-cloud/language pair, ``pair_id`` = row index:
  ``object_id, part_id, step, instruction`` ("" where the words are unknown), ``family``
  (task family, or "" where unknown), ``split`` ("train" / "test").
- ``demos.parquet``: one row per demonstration, ``demo_id`` = row index:
  ``uuid, pair_id, object_id, user, family, split, n_raw`` (raw waypoint count, -1 where lost).
- ``arrays.npz``:
  ``pc_grid`` (P, G) float32 point-cloud grids; ``bow`` (P, V) float32 bag-of-words;
  ``traj15`` (D, 15, 10) and ``traj25`` (D, 25, 10) float64 absolute trajectories
  ``[open, close, hold, tx, ty, tz, qx, qy, qz, qw]``; ``dec_inputs`` (D, 25, 10) float32:
  gripper one-hot, translation offset, rotation offset, the offsets z-normalised with
  ``norm_mean`` / ``norm_std`` (7,) computed on the training split only.
- ``meta.json``: source, vocabulary, grid description, normalisation statistics, seed.
"""

from __future__ import annotations

import hashlib
import json
import zipfile
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pandas as pd

from ..io import atomic_path, load_arrays, read_json, read_parquet, reading, sealed, write_parquet
from .records import N_FEATURES, POSE

ARRAY_KEYS = ("pc_grid", "bow", "traj15", "traj25", "dec_inputs", "norm_mean", "norm_std")
PAIR_COLUMNS = ("object_id", "instruction", "split")  # what the later stages read
DEMO_COLUMNS = ("pair_id", "split")
# The fingerprint's precision: values rounded to this many decimals before hashing, so a last-bit
# difference (another CPU's vector kernels) moves no hash unless it crosses a rounding edge, while a
# changed rule (a resampling step, a grid) changes digits far above it.
FINGERPRINT_DECIMALS = 9


def save_npz(path: Path, arrays: dict[str, np.ndarray]) -> None:
    """Like ``np.savez``, but with fixed zip timestamps: the same arrays give the same bytes,
    so a rerun leaves the DVC hash of the output unchanged."""
    with zipfile.ZipFile(path, "w", compression=zipfile.ZIP_STORED) as zf:
        for name, array in arrays.items():
            info = zipfile.ZipInfo(f"{name}.npy", date_time=(1980, 1, 1, 0, 0, 0))
            with zf.open(info, "w", force_zip64=True) as fh:
                np.lib.format.write_array(fh, np.ascontiguousarray(array), allow_pickle=False)


def fingerprint(arrays: dict[str, np.ndarray], tables: dict[str, pd.DataFrame]) -> dict[str, str]:
    """sha256 (first 16 hex digits) of each array's shape and values rounded to
    :data:`FINGERPRINT_DECIMALS` decimals, and of each table's columns and values: what the
    data card records, so that processed data recomputed elsewhere can be checked against it."""
    out = {}
    for name, a in arrays.items():
        a = np.asarray(a)
        values = np.round(a.astype(np.float64), FINGERPRINT_DECIMALS) if a.dtype.kind == "f" else a
        values = np.where(values == 0, 0.0, values) if values.dtype.kind == "f" else values  # -0.0 is 0.0
        h = hashlib.sha256(repr(a.shape).encode())
        h.update(np.ascontiguousarray(values).tobytes())
        out[name] = h.hexdigest()[:16]
    for name, df in tables.items():
        h = hashlib.sha256(repr(list(df.columns)).encode())
        h.update(pd.util.hash_pandas_object(df, index=True).to_numpy().tobytes())
        out[name] = h.hexdigest()[:16]
    return out


@dataclass
class ProcessedDataset:
    pairs: pd.DataFrame
    demos: pd.DataFrame
    pc_grid: np.ndarray  # (P, G)
    bow: np.ndarray  # (P, V)
    traj15: np.ndarray  # (D, 15, 10) absolute
    traj25: np.ndarray  # (D, 25, 10) absolute
    dec_inputs: np.ndarray  # (D, 25, 10) normalised offsets
    norm_mean: np.ndarray  # (7,) translation (3) then rotation (4) offset means
    norm_std: np.ndarray  # (7,)
    meta: dict = field(default_factory=dict)

    @property
    def start_pose(self) -> np.ndarray:
        """(D, 7) position + quaternion of every demonstration's first waypoint."""
        return self.traj25[:, 0, POSE]

    def fingerprint(self) -> dict[str, str]:
        """:func:`fingerprint` of every array and of the pair and demonstration tables."""
        return fingerprint({k: getattr(self, k) for k in ARRAY_KEYS}, {"pairs": self.pairs, "demos": self.demos})

    def split_index(self, split: str, of: str = "demos") -> np.ndarray:
        table = self.demos if of == "demos" else self.pairs
        return np.flatnonzero(table["split"].to_numpy() == split)

    def denormalise(self, offsets: np.ndarray) -> np.ndarray:
        """Undo the z-normalisation of ``dec_inputs``-like arrays (..., 10)."""
        out = np.array(offsets, dtype=float, copy=True)
        out[..., POSE] = out[..., POSE] * self.norm_std + self.norm_mean
        return out

    def save(self, folder: str | Path) -> None:
        with atomic_path(folder) as tmp:
            tmp.mkdir()
            write_parquet(self.pairs, tmp / "pairs.parquet")
            write_parquet(self.demos, tmp / "demos.parquet")
            save_npz(tmp / "arrays.npz", {k: getattr(self, k) for k in ARRAY_KEYS})
            (tmp / "meta.json").write_text(json.dumps(sealed(self.meta), indent=2, sort_keys=True) + "\n")

    @classmethod
    def load(cls, folder: str | Path) -> ProcessedDataset:
        """A missing or damaged file is one line naming it and the preprocess stage (trajsynth.io)."""
        folder = Path(folder)
        arrays = load_arrays(folder / "arrays.npz", ARRAY_KEYS, stage="preprocess")
        ds = cls(
            pairs=read_parquet(folder / "pairs.parquet", stage="preprocess", columns=PAIR_COLUMNS),
            demos=read_parquet(folder / "demos.parquet", stage="preprocess", columns=DEMO_COLUMNS),
            meta=read_json(folder / "meta.json", stage="preprocess", keys=("source",), seal=True),
            **arrays,
        )
        with reading(folder / "arrays.npz", "preprocess"):
            ds.check_shapes()
        return ds

    def check_shapes(self) -> None:
        """ValueError unless the arrays have the shapes of the module docstring, one row per pair
        of ``pairs`` or demonstration of ``demos``, and every demonstration a pair that is there."""
        n_pairs, n_demos = len(self.pairs), len(self.demos)
        n_pose = len(range(N_FEATURES)[POSE])  # position 3 + quaternion 4
        expected = {
            "pc_grid": (n_pairs, None),
            "bow": (n_pairs, None),
            "traj15": (n_demos, None, N_FEATURES),
            "traj25": (n_demos, None, N_FEATURES),
            "dec_inputs": self.traj25.shape,
            "norm_mean": (n_pose,),
            "norm_std": (n_pose,),
        }
        for key, shape in expected.items():
            got = getattr(self, key).shape
            if len(got) != len(shape) or any(e is not None and g != e for g, e in zip(got, shape, strict=True)):
                wanted = tuple("*" if e is None else e for e in shape)
                raise ValueError(f"array {key} has shape {got}, expected {wanted} ({n_pairs} pairs, {n_demos} demos)")
        pair_id = self.demos["pair_id"].to_numpy()
        if n_demos and (pair_id.min() < 0 or pair_id.max() >= n_pairs):
            raise ValueError(f"demos.parquet's pair_id outside 0 to {n_pairs - 1}")
