"""Fixed-size inputs of the encoder: point-cloud occupancy grids and bag-of-words (thesis 4-1)."""

from __future__ import annotations

import re
from collections.abc import Iterable, Sequence

import numpy as np

_TOKEN = re.compile(r"[a-z0-9]+(?:'[a-z]+)?")


def occupancy_grids(points: np.ndarray, cells: int, voxel_sizes: Sequence[float]) -> np.ndarray:
    """Point-cloud (k, >=3) -> concatenated occupancy grids, (len(voxel_sizes) * cells^3,) float32.

    Thesis 4-1-1: two 10x10x10 grids of 1 cm and 2.5 cm voxels centred on the part, colour
    ignored; each voxel counts its points; each grid is divided by its maximum count. The
    fine grid misses far points, the coarse one keeps them at lower precision.
    """
    xyz = np.asarray(points, dtype=float)[:, :3]
    centre = xyz.mean(axis=0) if len(xyz) else np.zeros(3)
    grids = []
    for size in voxel_sizes:
        idx = np.floor((xyz - centre) / size + cells / 2.0).astype(int)  # (k, 3) voxel of each point
        inside = np.all((idx >= 0) & (idx < cells), axis=1)
        grid = np.zeros((cells, cells, cells))
        np.add.at(grid, tuple(idx[inside].T), 1.0)
        peak = grid.max()
        grids.append((grid / peak if peak > 0 else grid).ravel())
    return np.concatenate(grids).astype(np.float32)


def tokenize(text: str) -> list[str]:
    return _TOKEN.findall(text.lower())


def build_vocabulary(instructions: Iterable[str]) -> list[str]:
    """Sorted distinct words of all instructions (the thesis's dataset has 230)."""
    return sorted({w for text in instructions for w in tokenize(text)})


def bag_of_words(instructions: Sequence[str], vocabulary: Sequence[str]) -> np.ndarray:
    """(n, V) float32: 1 where the word occurs in the instruction, else 0 (thesis 4-1-2)."""
    index = {w: i for i, w in enumerate(vocabulary)}
    out = np.zeros((len(instructions), len(vocabulary)), dtype=np.float32)
    for row, text in enumerate(instructions):
        cols = [index[w] for w in tokenize(text) if w in index]
        out[row, cols] = 1.0
    return out
