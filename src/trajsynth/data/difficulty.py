"""How hard retrieval is on a processed dataset, cheaply, for synthetic and real data alike
(the data card's ``difficulty`` entry).

- How far apart the demonstrations of one pair are (mean per-waypoint distance at 25
  waypoints, metres and degrees) against those of two different pairs (a seeded sample), and
  their ratio: near 0, one pair's demonstrations are all alike and retrieval is easy.
- Where task families are known (synthetic data), how often a pair's nearest other pair by
  words or by shape (scikit-learn NearestNeighbors) is of its own family: near 1, the inputs
  give the family away. The synthetic difficulty knobs raise the first and lower the second.
"""

from __future__ import annotations

import numpy as np
import pandas as pd
from sklearn.neighbors import NearestNeighbors

from .processed import ProcessedDataset
from .records import POSITION, QUATERNION


def _spread(ds: ProcessedDataset, a: np.ndarray, b: np.ndarray) -> tuple[float, float]:
    pos, quat = ds.traj25[..., POSITION], ds.traj25[..., QUATERNION]
    metres = np.linalg.norm(pos[a] - pos[b], axis=-1).mean()
    dot = np.clip(np.abs(np.sum(quat[a] * quat[b], axis=-1)), 0.0, 1.0)
    return float(metres), float(np.degrees(2 * np.arccos(dot)).mean())


def difficulty(ds: ProcessedDataset, n_between: int = 4000, seed: int = 0) -> dict:
    d, p = ds.demos, ds.pairs
    out: dict = {}
    demo_pair = d["pair_id"].to_numpy()
    same = [
        (i, j)
        for members in pd.Series(np.arange(len(d))).groupby(demo_pair).agg(list)
        for k, i in enumerate(members)
        for j in members[k + 1 :]
    ]
    a, b = np.random.default_rng(seed).integers(len(d), size=(2, n_between)) if len(d) else (np.zeros(0, int),) * 2
    other = demo_pair[a] != demo_pair[b]
    if same and other.any():
        (w_m, w_deg), (b_m, b_deg) = _spread(ds, *map(np.array, zip(*same))), _spread(ds, a[other], b[other])
        out.update(
            {
                "within_pair_m": w_m,
                "between_pairs_m": b_m,
                "within_pair_deg": w_deg,
                "between_pairs_deg": b_deg,
                "spread_ratio_m": w_m / b_m if b_m else None,
            }
        )
    families = p["family"].to_numpy()
    if (families != "").all() and len(p) > 1:
        for name, features in (("words", ds.bow), ("shape", ds.pc_grid)):
            # the nearest pair other than itself: ask for two neighbours, drop the pair itself
            idx = NearestNeighbors(n_neighbors=2).fit(features).kneighbors(features, return_distance=False)
            nearest = np.where(idx[:, 0] == np.arange(len(p)), idx[:, 1], idx[:, 0])
            out[f"nearest_pair_same_family_{name}"] = float(np.mean(families[nearest] == families))
    return out
