"""The headline table: every method's mean and 95% interval per protocol and metric, pooled
over the folds, and each model's paired DTW-MT difference from the best retrieval baseline."""

from __future__ import annotations

import numpy as np
import pandas as pd

from .statistics import mean_ci, paired_difference_ci

COLUMNS = ["method", "protocol", "metric", "mean", "ci_low", "ci_high", "n_folds", "n_pairs"]
# The nearest-neighbour baselines a generator must beat (issue 11's target names them): the
# learned and the unlearned neighbour, the k-NN medoid, and the neighbour replayed from the
# protocol's start pose (the fair match for a generator given a start pose; under the fair
# protocol it is the neighbour itself).
NEIGHBOUR_RETRIEVAL = ("dme_nn", "nn_replay", "knn_medoid", "raw_feature_nn")
# Every retrieval baseline, the pooled MBR pick included: the strictest competitor.
RETRIEVAL = (*NEIGHBOUR_RETRIEVAL, "raw_pool_mbr")
MODEL_PREFIX = "rnn_mdn_"
# metric name of each model's paired difference -> the baselines it is taken against
PAIRED_DIFFS = {"dtw_mt_paired_diff": RETRIEVAL, "dtw_mt_paired_diff_nn": NEIGHBOUR_RETRIEVAL}


def best_retrieval(table: pd.DataFrame, protocol: str, candidates: tuple[str, ...] = RETRIEVAL) -> str:
    """The baseline of ``candidates`` with the lowest mean DTW-MT under ``protocol`` (the
    strongest competitor of a generator; chosen on the same pairs, which only makes a win harder)."""
    rows = table[(table.protocol == protocol) & (table.metric == "dtw_mt") & table.method.isin(candidates)]
    return str(rows.sort_values("mean").iloc[0]["method"])


def best_generator(validation: pd.DataFrame) -> str:
    """The model (``rnn_mdn_*`` row) with the lowest mean validation DTW-MT: the one a user
    would deploy, chosen without the test pairs."""
    rows = validation[(validation.metric == "dtw_mt") & validation.method.str.startswith(MODEL_PREFIX)]
    return str(rows.sort_values("mean", kind="stable").iloc[0]["method"])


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
        for metric, candidates in PAIRED_DIFFS.items():
            if not table.method.isin(candidates).any():
                continue
            base = best_retrieval(table, protocol, candidates)
            b = dtw[(dtw.protocol == protocol) & (dtw.method == base)]["value"]
            for model in sorted(m for m in table.method.unique() if m.startswith(MODEL_PREFIX)):
                a = dtw[(dtw.protocol == protocol) & (dtw.method == model)]["value"]
                a, b_ = a.align(b, join="inner")
                mean, lo, hi, n = paired_difference_ci(a.to_numpy(), b_.to_numpy(), n_resamples=n_resamples, seed=seed)
                diffs.append((model, protocol, metric, mean, lo, hi, a.index.get_level_values("fold").nunique(), n))
    return pd.concat([table, pd.DataFrame(diffs, columns=COLUMNS)], ignore_index=True)


def wide(
    table: pd.DataFrame,
    protocol: str,
    metrics=("dtw_mt", "accuracy", "interaction_translation_cm", "interaction_rotation_deg"),
) -> pd.DataFrame:
    """One row per method, 'mean [low, high]' per metric, sorted by DTW-MT: for the report."""
    t = table[(table.protocol == protocol) & table.metric.isin(metrics)].copy()
    t["cell"] = [
        f"{m:.2f} [{lo:.2f}, {hi:.2f}]" if np.isfinite(lo) else f"{m:.2f}"
        for m, lo, hi in zip(t["mean"], t.ci_low, t.ci_high)
    ]
    out = t.pivot(index="method", columns="metric", values="cell")[list(metrics)]
    order = t[t.metric == "dtw_mt"].set_index("method")["mean"].sort_values().index
    return out.loc[order]


def target_verdict(table: pd.DataFrame, validation: pd.DataFrame, protocol: str = "fair") -> dict:
    """Issue 11's target for the model chosen on validation against the best nearest-neighbour
    baseline of the test table: DTW-MT at least 10% lower with the paired interval below 0,
    accuracy at least 5 points higher, interaction translation error no worse; and the same
    comparison against the strictest baseline (every retrieval row)."""
    model = best_generator(validation)
    t = table[table.protocol == protocol].set_index(["method", "metric"])
    out = {"model": model, "protocol": protocol}
    for metric, candidates in PAIRED_DIFFS.items():
        base = best_retrieval(table, protocol, candidates)
        diff = t.loc[(model, metric)]
        m, b = t.loc[(model, "dtw_mt"), "mean"], t.loc[(base, "dtw_mt"), "mean"]
        acc = t.loc[(model, "accuracy"), "mean"] - t.loc[(base, "accuracy"), "mean"]
        inter = (
            t.loc[(model, "interaction_translation_cm"), "mean"] - t.loc[(base, "interaction_translation_cm"), "mean"]
        )
        reduction = 1.0 - m / b
        out[metric] = {
            "baseline": base,
            "dtw_mt": float(m),
            "baseline_dtw_mt": float(b),
            "reduction": float(reduction),
            "paired_diff": float(diff["mean"]),
            "paired_ci": [float(diff["ci_low"]), float(diff["ci_high"])],
            "accuracy_gain": float(acc),
            "interaction_translation_cm_diff": float(inter),
            "met": bool(reduction >= 0.10 and diff["ci_high"] < 0 and acc >= 0.05 and inter <= 0),
        }
    return out
