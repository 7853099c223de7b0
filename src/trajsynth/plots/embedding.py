"""The t-SNE map of the pair embeddings (thesis Figure 5-16) and the training curves."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
from matplotlib import pyplot as plt

from .trajectories import save_figure


def plot_tsne(table: pd.DataFrame, colour_by: str, path: str | Path) -> Path:
    """Scatter of the 2-D t-SNE coordinates, one colour per label (family or gripper status)."""
    fig, ax = plt.subplots(figsize=(7, 6))
    labels = sorted(set(table["label"]))
    colours = plt.cm.tab10(np.linspace(0, 1, max(len(labels), 1), endpoint=False))
    for colour, label in zip(colours, labels):
        sel = table["label"] == label
        for split, marker in (("train", "o"), ("test", "^")):
            s = sel & (table["split"] == split)
            ax.scatter(
                table.loc[s, "x"],
                table.loc[s, "y"],
                color=colour,
                marker=marker,
                s=18,
                alpha=0.8,
                label=f"{label or 'no demos'}" if split == "train" else None,
            )
    ax.set_title(
        f"t-SNE of the pair embeddings, coloured by {colour_by.replace('_', ' ')} (triangles: test pairs)", fontsize=9
    )
    ax.legend(fontsize=7, markerscale=1.2)
    ax.set_xticks([])
    ax.set_yticks([])
    return save_figure(fig, path)


def plot_curves(history: pd.DataFrame, x: str, groups: dict[str, list[str]], path: str | Path) -> Path:
    """One panel per group of metric columns against ``x`` (e.g. loss train/test)."""
    fig, axes = plt.subplots(1, len(groups), figsize=(4.5 * len(groups), 3.4))
    axes = np.atleast_1d(axes)
    for ax, (title, columns) in zip(axes, groups.items()):
        for col in columns:
            if col in history and history[col].notna().any():
                ax.plot(history[x], history[col], label=col)
        ax.set_title(title, fontsize=9)
        ax.set_xlabel(x)
        ax.legend(fontsize=7)
    fig.tight_layout()
    return save_figure(fig, path)
