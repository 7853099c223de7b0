"""The headline figure: each method's mean with its 95% interval, per metric (fair protocol)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
from matplotlib import pyplot as plt

from .trajectories import save_figure

PANELS = (
    ("dtw_mt", "DTW-MT (lower is better)"),
    ("accuracy", "accuracy, DTW-MT < 10"),
    ("interaction_translation_cm", "interaction-pose error, cm"),
)
CEILINGS = ("oracle_retrieval", "same_pair")


def plot_headline(table: pd.DataFrame, path: str | Path, protocol: str = "fair") -> Path:
    t = table[table.protocol == protocol]
    order = t[t.metric == "dtw_mt"].sort_values("mean", ascending=False)["method"].tolist()
    fig, axes = plt.subplots(1, len(PANELS), figsize=(4.2 * len(PANELS), 0.35 * len(order) + 1.6), sharey=True)
    for ax, (metric, title) in zip(axes, PANELS):
        rows = t[t.metric == metric].set_index("method").reindex(order)
        y = np.arange(len(order))
        colours = [
            "tab:red" if m.startswith("rnn_mdn_") else "tab:green" if m in CEILINGS else "tab:blue" for m in order
        ]
        err = np.vstack([rows["mean"] - rows.ci_low, rows.ci_high - rows["mean"]]).clip(min=0)
        for yi, (m, lo, hi, c) in enumerate(zip(rows["mean"], err[0], err[1], colours)):
            ax.errorbar(m, yi, xerr=[[lo], [hi]], fmt="o", color=c, capsize=3)
        ax.set_yticks(y)
        ax.set_yticklabels(order, fontsize=8)
        ax.set_title(title, fontsize=9)
        ax.grid(axis="x", alpha=0.3)
    n_pairs = int(t[t.metric == "dtw_mt"]["n_pairs"].max())
    n_folds = int(t["n_folds"].max())
    fig.suptitle(
        f"{protocol} protocol: mean and 95% bootstrap interval over {n_pairs} test pairs, {n_folds} folds "
        "(red: generators, blue: floors and retrieval, green: ceilings)",
        fontsize=9,
    )
    fig.tight_layout()
    return save_figure(fig, path)
