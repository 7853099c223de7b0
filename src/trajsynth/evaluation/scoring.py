"""Per-pair scores of every method: the rows the headline table is made of.

A method answers each test pair with a set of trajectories (k, T, 10); each metric is computed
for every trajectory of the set against the pair's expert and averaged over the set, so a
pair contributes one number per metric (accuracy and success: the share of the set).

The headline metric is ``dtw_mt_expert``: DTW-MT with the expert's distance weights only
(:mod:`trajsynth.metrics.dtw`), which standing away from the part cannot win, and ``success``
(:mod:`trajsynth.metrics.success`). ``dtw_mt`` and ``accuracy`` are the published DTW-MT and its
share below 10, kept for the thesis's tables; ``dtw_mt_unweighted`` weighs every waypoint alike.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
import pandas as pd

from ..metrics import ACCURACY_THRESHOLD_GENERATED, dtw_mt_matrix
from ..metrics.interaction import gripper_agreement, interaction_error
from ..metrics.success import success

HEADLINE_METRIC = "dtw_mt_expert"
METRICS = (
    "dtw_mt_expert",
    "success",
    "dtw_mt",
    "accuracy",
    "dtw_mt_unweighted",
    "interaction_translation_cm",
    "interaction_rotation_deg",
    "gripper_agreement",
)


def score_set(candidates: np.ndarray, expert: np.ndarray) -> dict[str, float]:
    """The metrics of one pair: ``candidates`` (k, T, 10) against ``expert`` (T, 10); NaN for k = 0."""
    candidates = np.asarray(candidates, dtype=float)
    if len(candidates) == 0:
        return dict.fromkeys(METRICS, math.nan)
    ref = [np.asarray(expert, dtype=float)]
    d = {w: dtw_mt_matrix(list(candidates), ref, weighting=w, progress=False)[:, 0] for w in ("both", "expert", "none")}
    trans, rot = interaction_error(candidates[None], expert[None])  # (1, k)
    return {
        "dtw_mt_expert": float(d["expert"].mean()),
        "success": float(success(trans[0], rot[0], d["expert"]).mean()),
        "dtw_mt": float(d["both"].mean()),
        "accuracy": float((d["both"] < ACCURACY_THRESHOLD_GENERATED).mean()),
        "dtw_mt_unweighted": float(d["none"].mean()),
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


def pairwise_scores(trajs: np.ndarray) -> dict[str, float]:
    """The metrics of a set of demonstrations against each other: every ordered pair (a, b) of
    two different members, ``a`` scored against ``b`` as the expert, averaged; NaN for fewer
    than two (the ``same_pair`` ceiling over distinct demonstrations)."""
    trajs = np.asarray(trajs, dtype=float)
    if len(trajs) < 2:
        return dict.fromkeys(METRICS, math.nan)
    per_ref = [score_set(np.delete(trajs, r, axis=0), trajs[r]) for r in range(len(trajs))]
    return {m: float(np.mean([s[m] for s in per_ref])) for m in METRICS}
