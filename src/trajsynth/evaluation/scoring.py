"""Per-pair scores of every method: the rows the headline table is made of.

A method answers each test pair with a set of trajectories (k, T, 10); each metric is computed
for every trajectory of the set against the pair's expert and averaged over the set, so a
pair contributes one number per metric (accuracy: the share of the set below the threshold).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
import pandas as pd

from ..metrics import ACCURACY_THRESHOLD_GENERATED, dtw_mt
from ..metrics.interaction import gripper_agreement, interaction_error

METRICS = ("dtw_mt", "accuracy", "interaction_translation_cm", "interaction_rotation_deg", "gripper_agreement")


def score_set(candidates: np.ndarray, expert: np.ndarray) -> dict[str, float]:
    """The metrics of one pair: ``candidates`` (k, T, 10) against ``expert`` (T, 10); NaN for k = 0."""
    candidates = np.asarray(candidates, dtype=float)
    if len(candidates) == 0:
        return dict.fromkeys(METRICS, math.nan)
    d = np.array([dtw_mt(c, expert) for c in candidates])
    trans, rot = interaction_error(candidates[None], expert[None])
    return {
        "dtw_mt": float(d.mean()),
        "accuracy": float((d < ACCURACY_THRESHOLD_GENERATED).mean()),
        "interaction_translation_cm": float(trans.mean()),
        "interaction_rotation_deg": float(rot.mean()),
        "gripper_agreement": float(gripper_agreement(candidates[None], expert[None]).mean()),
    }


def score_method(
    candidate_sets: Sequence[np.ndarray] | np.ndarray,
    experts: np.ndarray,
    pair_ids: Sequence[int],
    method: str,
    protocol: str,
) -> pd.DataFrame:
    """Long table (pair_id, method, protocol, metric, value) of one method on n pairs.

    ``candidate_sets``: (n, T, 10) one trajectory per pair, (n, S, T, 10) samples, or a list of
    n arrays (k_i, T, 10)."""
    if isinstance(candidate_sets, np.ndarray) and candidate_sets.ndim == 3:
        candidate_sets = candidate_sets[:, None]
    rows = []
    for pair, cands, expert in zip(pair_ids, candidate_sets, experts):
        for metric, value in score_set(cands, expert).items():
            rows.append((int(pair), method, protocol, metric, value))
    return pd.DataFrame(rows, columns=["pair_id", "method", "protocol", "metric", "value"])
