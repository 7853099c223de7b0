"""The headline table: every method's mean and 95% interval per protocol and metric, pooled
over the folds, and each generator's paired differences from its strongest competitor.

The headline metric is ``dtw_mt_expert`` (DTW-MT with the expert's weights: standing away from
the part cannot win it) with ``success``; the published ``dtw_mt`` is kept beside them. A
generator's competitor on a metric is the best of every retrieval baseline and the
generator-free control ``random_replay_rmbr`` on that metric (chosen on the same pairs, which
only makes a win harder). ``generator_chosen`` is, in every fold, the generator that fold's own
validation pairs chose (nested: no fold's choice reads another fold's pairs).
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from .fold_scoring import GENERATOR_PREFIXES
from .methods import CHOSEN, CONTROLS, SCALES
from .scoring import HEADLINE_METRIC
from .statistics import mean_ci, paired_difference_ci

STRETCH_REDUCTION = 0.10  # the target's stretch: a mean this share below the best competitor's

COLUMNS = ["method", "protocol", "metric", "mean", "ci_low", "ci_high", "n_folds", "n_pairs"]
# The nearest-neighbour baselines: the learned and the unlearned neighbour, the k-NN medoid, and
# the neighbour replayed from the protocol's start pose (under the fair protocol the neighbour itself).
NEIGHBOUR_RETRIEVAL = ("dme_nn", "nn_replay", "knn_medoid", "raw_feature_nn")
# Every retrieval baseline, the pooled MBR pick included
RETRIEVAL = (*NEIGHBOUR_RETRIEVAL, "raw_pool_mbr")
# What a generator must beat: every retrieval baseline and the same selection without a generator
COMPETITORS = (*RETRIEVAL, *CONTROLS)
CONTROL = CONTROLS[0]  # random_replay_rmbr: each generator row also gets its paired difference to it
HIGHER_IS_BETTER = ("success", "accuracy", "gripper_agreement")
# metrics whose paired difference (model minus its best competitor) each generator row gets
PAIRED_METRICS = (HEADLINE_METRIC, "dtw_mt", "success")


def is_generator(method: str) -> bool:
    return method.startswith(GENERATOR_PREFIXES) or method == CHOSEN


def best_of(
    table: pd.DataFrame, protocol: str, candidates: tuple[str, ...] = COMPETITORS, metric: str = HEADLINE_METRIC
) -> str:
    """The method of ``candidates`` with the best mean ``metric`` under ``protocol``."""
    rows = table[(table.protocol == protocol) & (table.metric == metric) & table.method.isin(candidates)]
    rows = rows.sort_values("mean", ascending=metric not in HIGHER_IS_BETTER, kind="stable")
    return str(rows.iloc[0]["method"])  # the first of the given order on ties


def headline_table(scores: pd.DataFrame, *, n_resamples: int = 2000, seed: int = 0) -> pd.DataFrame:
    """``scores``: the folds' long tables (fold, pair_id, method, protocol, metric, value).
    A pair whose score is NaN for a method (``same_pair`` of a pair with one distinct
    demonstration) is left out of that method's mean; ``n_pairs`` says how many remain."""
    rows = []
    for (method, protocol, metric), g in scores.groupby(["method", "protocol", "metric"], sort=False):
        g = g[g["value"].notna()]
        mean, lo, hi, n = mean_ci(g["value"], n_resamples=n_resamples, seed=seed)
        rows.append((method, protocol, metric, mean, lo, hi, g["fold"].nunique(), n))
    table = pd.DataFrame(rows, columns=COLUMNS)
    diffs = []
    indexed = scores.set_index(["fold", "pair_id"])
    models = sorted(m for m in table.method.unique() if is_generator(m))
    for protocol in table.protocol.unique():
        for metric in PAIRED_METRICS:
            if not table[(table.metric == metric) & table.method.isin(COMPETITORS)].shape[0]:
                continue
            on = indexed[(indexed.protocol == protocol) & (indexed.metric == metric)]
            base = best_of(table, protocol, COMPETITORS, metric)
            for model in models:
                diffs += _paired(on, model, base, f"{metric}_paired_diff", protocol, n_resamples, seed)
                if metric == HEADLINE_METRIC:  # and against the control: the same selection without a generator
                    diffs += _paired(
                        on, model, CONTROL, f"{metric}_vs_control_paired_diff", protocol, n_resamples, seed
                    )
    return pd.concat([table, pd.DataFrame(diffs, columns=COLUMNS)], ignore_index=True)


def _paired(on: pd.DataFrame, model: str, base: str, name: str, protocol: str, n_resamples: int, seed: int) -> list:
    """[the row ``name``: ``model`` minus ``base`` paired over the pairs both answered], or [] if none."""
    a, b = on[on.method == model]["value"].align(on[on.method == base]["value"], join="inner")
    if a.empty:
        return []
    mean, lo, hi, n = paired_difference_ci(a.to_numpy(), b.to_numpy(), n_resamples=n_resamples, seed=seed)
    return [(model, protocol, name, mean, lo, hi, a.index.get_level_values(0).nunique(), n)]


def wide(
    table: pd.DataFrame,
    protocol: str,
    metrics=(HEADLINE_METRIC, "success", "dtw_mt", "interaction_translation_cm", "interaction_rotation_deg"),
) -> pd.DataFrame:
    """One row per method, 'mean [low, high]' per metric, sorted by the headline metric: for the report."""
    t = table[(table.protocol == protocol) & table.metric.isin(metrics)].copy()
    t["cell"] = [
        f"{m:.2f} [{lo:.2f}, {hi:.2f}]" if np.isfinite(lo) else f"{m:.2f}"
        for m, lo, hi in zip(t["mean"], t.ci_low, t.ci_high)
    ]
    out = t.pivot(index="method", columns="metric", values="cell")[[m for m in metrics if m in set(t.metric)]]
    order = t[t.metric == metrics[0]].set_index("method")["mean"].sort_values().index
    return out.loc[order]


def metric_checks(table: pd.DataFrame, protocol: str = "fair") -> dict:
    """Whether a gaming floor wins the headline metric or the success rate (each must be False
    for the metric to be trusted): hovering beats chance, the pool pick scaled away beats the pick,
    standing still (near or far) beats the best retrieval baseline; on success, hovering or
    standing still scores above chance."""
    t = table[table.protocol == protocol].set_index(["method", "metric"])["mean"]

    def m(method, metric=HEADLINE_METRIC):
        if (method, metric) not in t.index:  # a missing floor must not read as "not gamed"
            raise ValueError(f"metric_checks: the headline table has no {method} row for {metric} ({protocol})")
        return float(t[(method, metric)])

    best = best_of(table, protocol, RETRIEVAL)
    scaled = [f"raw_pool_mbr_x{f:g}" for f in SCALES]
    checks = {
        "hover_far_beats_chance": m("hover_far") < m("chance"),
        **{f"{name}_beats_raw_pool_mbr": m(name) < m("raw_pool_mbr") for name in scaled},
        "stand_still_beats_best_retrieval": m("stand_still") < m(best),
        "stand_still_far_beats_best_retrieval": m("stand_still_far") < m(best),
        "success_hover_far_above_chance": m("hover_far", "success") > m("chance", "success"),
        "success_stand_still_above_chance": m("stand_still", "success") > m("chance", "success"),
    }
    return {"best_retrieval": best, **{k: bool(v) for k, v in checks.items()}, "gamed": any(checks.values())}


def target_verdict(table: pd.DataFrame, protocol: str = "fair") -> dict:
    """The generator issue's target for ``generator_chosen`` (each fold's own validation choice),
    part by part: a paired 95% interval below 0 against its best competitor (every retrieval
    baseline and ``random_replay_rmbr``) on the headline metric and on the published DTW-MT; an
    interaction translation and rotation error no worse than the best retrieval baseline's;
    the stretch (:data:`STRETCH_REDUCTION` below that competitor, interaction within ``same_pair``'s)."""
    t = table[table.protocol == protocol].set_index(["method", "metric"])
    out: dict = {"model": CHOSEN, "protocol": protocol}
    for metric in (HEADLINE_METRIC, "dtw_mt"):
        base = best_of(table, protocol, COMPETITORS, metric)
        diff = t.loc[(CHOSEN, f"{metric}_paired_diff")]
        m, b = float(t.loc[(CHOSEN, metric), "mean"]), float(t.loc[(base, metric), "mean"])
        out[metric] = {
            "competitor": base,
            "model": m,
            "competitor_mean": b,
            "reduction": 1.0 - m / b,
            "paired_diff": float(diff["mean"]),
            "paired_ci": [float(diff["ci_low"]), float(diff["ci_high"])],
            "met": bool(diff["ci_high"] < 0),
            "stretch_met": bool(diff["ci_high"] < 0 and 1.0 - m / b >= STRETCH_REDUCTION),
        }
    if (CHOSEN, f"{HEADLINE_METRIC}_vs_control_paired_diff") in t.index:  # not a part of the target: context
        c = t.loc[(CHOSEN, f"{HEADLINE_METRIC}_vs_control_paired_diff")]
        out[HEADLINE_METRIC]["vs_control"] = {
            "control": CONTROL,
            "paired_diff": float(c["mean"]),
            "paired_ci": [float(c["ci_low"]), float(c["ci_high"])],
        }
    best = best_of(table, protocol, RETRIEVAL, HEADLINE_METRIC)
    for metric in ("interaction_translation_cm", "interaction_rotation_deg"):
        m, b = float(t.loc[(CHOSEN, metric), "mean"]), float(t.loc[(best, metric), "mean"])
        out[metric] = {"retrieval": best, "model": m, "retrieval_mean": b, "met": bool(m <= b)}
    same = float(t.loc[("same_pair", "interaction_translation_cm"), "mean"])
    out["interaction_translation_cm"]["same_pair"] = same
    out["interaction_translation_cm"]["stretch_met"] = bool(out["interaction_translation_cm"]["model"] <= same)
    out["met"] = all(out[k]["met"] for k in (HEADLINE_METRIC, "dtw_mt", "interaction_translation_cm"))
    out["met"] = out["met"] and out["interaction_rotation_deg"]["met"]
    out["metric_checks"] = metric_checks(table, protocol)
    return out
