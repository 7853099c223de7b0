"""The headline table: every method's mean and 95% interval per protocol and metric, pooled
over the folds, and each model's paired DTW-MT difference from the best retrieval baseline."""

from __future__ import annotations

import numpy as np
import pandas as pd

from .statistics import mean_ci, paired_difference_ci

COLUMNS = ["method", "protocol", "metric", "mean", "ci_low", "ci_high", "n_folds", "n_pairs"]
# The retrieval baselines a generator must beat: the learned and the unlearned ones, and the
# neighbour replayed from the protocol's start pose (the fair match for a generator given a start
# pose; under the fair protocol it is the neighbour itself).
RETRIEVAL = ("dme_nn", "nn_replay", "knn_medoid", "raw_feature_nn")
MODEL_PREFIX = "rnn_mdn_"


def best_retrieval(table: pd.DataFrame, protocol: str) -> str:
    """The retrieval baseline with the lowest mean DTW-MT under ``protocol`` (the strongest
    competitor of a generator; chosen on the same pairs, which only makes a win harder)."""
    rows = table[(table.protocol == protocol) & (table.metric == "dtw_mt") & table.method.isin(RETRIEVAL)]
    return str(rows.sort_values("mean").iloc[0]["method"])


def headline_table(scores: pd.DataFrame, *, n_resamples: int = 2000, seed: int = 0) -> pd.DataFrame:
    """``scores``: the folds' long tables (fold, pair_id, method, protocol, metric, value)."""
    rows = []
    for (method, protocol, metric), g in scores.groupby(["method", "protocol", "metric"], sort=False):
        mean, lo, hi, n = mean_ci(g["value"], n_resamples=n_resamples, seed=seed)
        rows.append((method, protocol, metric, mean, lo, hi, g["fold"].nunique(), n))
    table = pd.DataFrame(rows, columns=COLUMNS)
    diffs = []
    dtw = scores[scores.metric == "dtw_mt"].set_index(["fold", "pair_id"])
    for protocol in table.protocol.unique():
        base = best_retrieval(table, protocol)
        b = dtw[(dtw.protocol == protocol) & (dtw.method == base)]["value"]
        for model in sorted(m for m in table.method.unique() if m.startswith(MODEL_PREFIX)):
            a = dtw[(dtw.protocol == protocol) & (dtw.method == model)]["value"]
            a, b_ = a.align(b, join="inner")
            mean, lo, hi, n = paired_difference_ci(a.to_numpy(), b_.to_numpy(), n_resamples=n_resamples, seed=seed)
            diffs.append((model, protocol, "dtw_mt_paired_diff", mean, lo, hi,
                          a.index.get_level_values("fold").nunique(), n))
    return pd.concat([table, pd.DataFrame(diffs, columns=COLUMNS)], ignore_index=True)


def wide(table: pd.DataFrame, protocol: str, metrics=("dtw_mt", "accuracy", "interaction_translation_cm",
                                                     "interaction_rotation_deg")) -> pd.DataFrame:
    """One row per method, 'mean [low, high]' per metric, sorted by DTW-MT: for the report."""
    t = table[(table.protocol == protocol) & table.metric.isin(metrics)].copy()
    t["cell"] = [f"{m:.2f} [{lo:.2f}, {hi:.2f}]" if np.isfinite(lo) else f"{m:.2f}"
                 for m, lo, hi in zip(t["mean"], t.ci_low, t.ci_high)]
    out = t.pivot(index="method", columns="metric", values="cell")[list(metrics)]
    order = t[t.metric == "dtw_mt"].set_index("method")["mean"].sort_values().index
    return out.loc[order]
