"""The headline figure: each method's mean with its 95% interval, per metric (fair protocol)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
from matplotlib import pyplot as plt
from matplotlib.lines import Line2D

from ..evaluation.methods import CEILINGS, CHOSEN, CONTROLS, GAMING_FLOORS
from .trajectories import save_figure

PANELS = (
    ("dtw_mt_expert", "DTW-MT, expert's weights (headline; lower is better)"),
    ("success", "success rate (reaches the expert's interaction pose)"),
    ("dtw_mt", "published DTW-MT (both weights)"),
    ("interaction_translation_cm", "interaction-pose error, cm"),
)


def _colour(method: str) -> str:
    if method.startswith(("rnn_mdn_", "flow_")) or method == CHOSEN:
        return "tab:red"
    if method in CEILINGS:
        return "tab:green"
    if method in GAMING_FLOORS:
        return "tab:grey"
    if method in CONTROLS:
        return "tab:orange"
    return "tab:blue"


LEGEND = (
    ("tab:red", "generators"),
    ("tab:blue", "floors and retrieval"),
    ("tab:orange", "generator-free control"),
    ("tab:grey", "answers that game a metric"),
    ("tab:green", "ceilings"),
)


def plot_headline(table: pd.DataFrame, path: str | Path, protocol: str = "fair", chosen: str | None = None) -> Path:
    """``chosen``: what the folds chose on their validation pairs (``flow_rmbr in 5 of 5 folds``),
    written beside the ``generator_chosen`` row, which is drawn as a star and named in bold."""
    t = table[table.protocol == protocol]
    order = t[t.metric == PANELS[0][0]].sort_values("mean", ascending=False)["method"].tolist()
    fig, axes = plt.subplots(1, len(PANELS), figsize=(4.2 * len(PANELS), 0.35 * len(order) + 1.6), sharey=True)
    for ax, (metric, title) in zip(axes, PANELS):
        rows = t[t.metric == metric].set_index("method").reindex(order)
        y = np.arange(len(order))
        colours = [_colour(m) for m in order]
        err = np.vstack([rows["mean"] - rows.ci_low, rows.ci_high - rows["mean"]]).clip(min=0)
        for yi, (name, m, lo, hi, c) in enumerate(zip(order, rows["mean"], err[0], err[1], colours)):
            marker, size = ("*", 12) if name == CHOSEN else ("o", 6)
            ax.errorbar(m, yi, xerr=[[lo], [hi]], fmt=marker, markersize=size, color=c, capsize=3)
        ax.set_yticks(y)
        labels = [f"{m} ({chosen})" if m == CHOSEN and chosen else m for m in order]
        ax.set_yticklabels(labels, fontsize=8)
        for tick, name in zip(ax.get_yticklabels(), order):
            if name == CHOSEN:
                tick.set_fontweight("bold")
        ax.set_title(title, fontsize=9)
        ax.grid(axis="x", alpha=0.3)
        if metric.startswith("dtw_mt") and np.nanmax(rows["mean"]) > 40:  # hover_far's 100+ would squash the rest
            ax.set_xlim(0, 40)
    n_pairs = int(t[t.metric == "dtw_mt"]["n_pairs"].max())
    n_folds = int(t["n_folds"].max())
    fig.suptitle(
        f"{protocol} protocol: mean and 95% bootstrap interval over {n_pairs} test pairs, {n_folds} folds",
        fontsize=9,
    )
    handles = [Line2D([], [], marker="o", linestyle="", color=c, label=label) for c, label in LEGEND]
    handles.append(Line2D([], [], marker="*", markersize=12, linestyle="", color="tab:red", label="each fold's choice"))
    fig.legend(handles=handles, loc="lower center", ncol=len(handles), fontsize=8, frameon=False)
    fig.tight_layout(rect=(0, 0.06, 1, 1))  # room for the legend below the panels
    return save_figure(fig, path)
