"""Trajectories in 3-D with the gripper status marked (thesis Figures 5-12 to 5-15, 5-20 to 5-25)."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np
from matplotlib import pyplot as plt

from ..data.records import GRIPPER, POSITION
from ..io import atomic_path

MARKERS = {0: ("+", "open"), 1: ("*", "closed"), 2: ("o", "holding")}


def _draw(ax, traj: np.ndarray, color: str, label: str, style: str = "-") -> None:
    pos = traj[:, POSITION]
    ax.plot(pos[:, 0], pos[:, 1], pos[:, 2], style, color=color, label=label, linewidth=1.2)
    status = np.argmax(traj[:, GRIPPER], axis=1)
    for k, (marker, _) in MARKERS.items():
        sel = status == k
        if sel.any():
            ax.scatter(pos[sel, 0], pos[sel, 1], pos[sel, 2], marker=marker, color=color, s=22)


def save_figure(fig, path: str | Path) -> Path:
    path = Path(path)
    with atomic_path(path) as tmp:
        fig.savefig(tmp, format=path.suffix.lstrip(".") or "png", dpi=90, bbox_inches="tight")
    plt.close(fig)
    return path


def plot_synthesis(panels: Sequence[dict], path: str | Path) -> Path:
    """One 3-D panel per test pair: expert (black), generated (blue), nearest neighbour (green),
    the translation mixture means of the generated trajectory in red.

    Each panel: {"title", "expert", "generated", "nn", "means" (T-1, M, 3) or None, "weights"}.
    """
    n = len(panels)
    cols = min(n, 3)
    rows = int(np.ceil(n / cols))
    fig = plt.figure(figsize=(5 * cols, 4.4 * rows))
    for i, p in enumerate(panels):
        ax = fig.add_subplot(rows, cols, i + 1, projection="3d")
        _draw(ax, p["expert"], "black", "expert", "--")
        _draw(ax, p["generated"], "tab:blue", "generated")
        if p.get("nn") is not None:
            _draw(ax, p["nn"], "tab:green", "nearest neighbour", ":")
        if p.get("means") is not None:
            m = p["means"].reshape(-1, 3)
            # more probable components drawn larger, as the thesis draws them more opaque
            size = 2 + 18 * p["weights"].reshape(-1) if p.get("weights") is not None else 6
            ax.scatter(m[:, 0], m[:, 1], m[:, 2], color="red", s=size, alpha=0.5, label="mixture means")
        ax.set_title(p["title"], fontsize=8)
        ax.set_xlabel("x")
        ax.set_ylabel("y")
        ax.set_zlabel("z")
        if i == 0:
            ax.legend(fontsize=7, loc="upper left")
    fig.suptitle("markers: + open, * closed, o holding", fontsize=9)
    return save_figure(fig, path)


def plot_hallucinated(samples: dict[str, np.ndarray], path: str | Path, per_status: int = 4) -> Path:
    """A row of hallucinated trajectories per initial gripper status (Figures 5-12 to 5-15)."""
    fig = plt.figure(figsize=(4 * len(samples), 4))
    colors = plt.cm.viridis(np.linspace(0, 0.9, per_status))
    for i, (status, trajs) in enumerate(samples.items()):
        ax = fig.add_subplot(1, len(samples), i + 1, projection="3d")
        for k, traj in enumerate(trajs[:per_status]):
            _draw(ax, traj, colors[k], f"sample {k}")
        ax.set_title(f"hallucinated, starting {status}", fontsize=9)
    fig.suptitle("markers: + open, * closed, o holding", fontsize=9)
    return save_figure(fig, path)


GRID_CELL_M = 0.025  # the export's grid cells (and the synthetic data's coarser grid): 2.5 cm


def grid_points(pc_grid: np.ndarray, cells: int = 10, cell_m: float = GRID_CELL_M) -> tuple[np.ndarray, np.ndarray]:
    """The occupied cells of a pair's point-cloud grid as (k, 3) cell centres in the part frame
    and (k,) values. The grid's last ``cells^3`` entries are read as one block (C order, x then y
    then z) of ``cell_m`` cells centred on the part: :func:`trajsynth.data.features.occupancy_grids`
    puts its coarser grid last and centres it on the points' mean; the export's README describes
    one such block."""
    g = np.asarray(pc_grid, dtype=float).ravel()
    if len(g) < cells**3:
        raise ValueError(f"a point-cloud grid of {len(g)} numbers has no {cells}^3 block")
    block = g[-(cells**3) :].reshape(cells, cells, cells)
    idx = np.argwhere(block > 0)
    return (idx - (cells - 1) / 2.0) * cell_m, block[block > 0]


def plot_answers(panels: Sequence[dict], path: str | Path, generated_label: str = "generated") -> Path:
    """One 3-D panel per pair: the part's point cloud (grey cells, larger where denser), the
    expert (black, dashed), the retrieved answer (green, dotted) and generated answers (blue):
    whether the generated trajectories reach the part the expert reaches.

    Each panel: {"title", "pc_grid", "expert" (T, 10), "retrieved" (T, 10), "generated" (n, T, 10)}.
    """
    n = len(panels)
    cols = min(n, 3)
    rows = int(np.ceil(n / cols))
    fig = plt.figure(figsize=(5.2 * cols, 4.6 * rows))
    for i, p in enumerate(panels):
        ax = fig.add_subplot(rows, cols, i + 1, projection="3d")
        pts, val = grid_points(p["pc_grid"])
        if len(pts):
            ax.scatter(pts[:, 0], pts[:, 1], pts[:, 2], color="0.35", s=8 + 40 * val / val.max(), alpha=0.55)
        ax.scatter([0], [0], [0], color="grey", marker="x", s=40, label="part (its point cloud)")
        _draw(ax, p["expert"], "black", "expert", "--")
        _draw(ax, p["retrieved"], "tab:green", "retrieved (raw_pool_mbr)", ":")
        for k, g in enumerate(p["generated"]):
            _draw(ax, g, "tab:blue", generated_label if k == 0 else None)
        ax.set_title(p["title"], fontsize=8, pad=2)
        ax.set_xlabel("x (m)")
        ax.set_ylabel("y (m)")
        ax.set_zlabel("z (m)")
        if i == 0:
            ax.legend(fontsize=7, loc="upper left")
    fig.suptitle("markers: + open, * closed, o holding; the part frame (the part at the origin)", fontsize=9)
    fig.tight_layout()
    return save_figure(fig, path)
