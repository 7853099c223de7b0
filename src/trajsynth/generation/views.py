"""Pictures of generated trajectories with their point cloud: a 3-D matplotlib figure and an
interactive, self-contained HTML page (plotly, its script inlined: rotate, zoom, and toggle each
trajectory from the legend, no server and no network)."""

from __future__ import annotations

import numpy as np

from ..data.records import GRIPPER, GRIPPER_STATES, POSITION
from .query import Query

EXPORT_EXTENT_M = 0.25  # the export's grid: 100^3 cells of 2.5 mm averaged into 10^3 blocks


def cloud_points(query: Query, max_points: int = 4000) -> tuple[np.ndarray, str]:
    """(k, 3) points to draw and what they are: the cloud itself, or the occupied cells of an
    export grid placed at their (approximate, centred) block positions."""
    if query.points is not None:
        pts = query.points
        if len(pts) > max_points:  # an even thinning keeps the page small and the shape intact
            pts = pts[np.linspace(0, len(pts) - 1, max_points).astype(int)]
        return pts, "point cloud"
    side = round(len(query.pc_grid) ** (1 / 3))
    cells = np.argwhere(query.pc_grid.reshape(side, side, side) > 0)
    return ((cells + 0.5) / side - 0.5) * EXPORT_EXTENT_M, "occupied grid cells (approximate positions)"


def trajectory_colour(i: int) -> str:
    """Trajectory ``i``'s colour in both pictures (matplotlib's default cycle, tab10), so the PNG
    and the HTML page of one answer show each trajectory in the same colour."""
    # lazy: matplotlib and plotly load only when figures are asked for
    from matplotlib.colors import to_hex

    return to_hex(f"C{i % 10}")


def trajectory_figure(trajs: np.ndarray, query: Query, title: str):
    """A 3-D matplotlib figure: the cloud in grey, each trajectory a coloured line from a dot (start)."""
    # lazy: matplotlib and plotly load only when figures are asked for
    import matplotlib

    matplotlib.use("Agg")
    # lazy: matplotlib and plotly load only when figures are asked for
    import matplotlib.pyplot as plt

    pts, label = cloud_points(query)
    fig = plt.figure(figsize=(7, 6))
    ax = fig.add_subplot(projection="3d")
    ax.scatter(*pts.T, s=2, c="0.6", alpha=0.5, label=label)
    for i, t in enumerate(trajs):
        ax.plot(*t[:, POSITION].T, lw=1.5, color=trajectory_colour(i), label=f"trajectory {i}")
        ax.scatter(*t[0, POSITION], s=25, color=trajectory_colour(i))
    ax.set(xlabel="x (m)", ylabel="y (m)", zlabel="z (m)")
    ax.set_title(title[:80], fontsize=10)
    ax.legend(fontsize=7, loc="upper left")
    fig.tight_layout()
    return fig


def interactive_view(trajs: np.ndarray, log_likelihood: np.ndarray, query: Query, title: str) -> str:
    """The same scene as a standalone HTML page (plotly.js inlined)."""
    fig = interactive_figure(trajs, log_likelihood, query, title)
    return fig.to_html(include_plotlyjs=True, full_html=True, div_id="trajectories")


def interactive_figure(trajs: np.ndarray, log_likelihood: np.ndarray, query: Query, title: str):
    """The plotly figure of :func:`interactive_view`: the cloud, then one trace per trajectory."""
    # lazy: matplotlib and plotly load only when figures are asked for
    import plotly.graph_objects as go

    pts, label = cloud_points(query)
    fig = go.Figure()
    fig.add_trace(
        go.Scatter3d(
            x=pts[:, 0],
            y=pts[:, 1],
            z=pts[:, 2],
            mode="markers",
            name=label,
            marker={"size": 2, "color": "grey", "opacity": 0.5},
        )
    )
    for i, (t, ll) in enumerate(zip(trajs, log_likelihood)):
        grip = np.array(GRIPPER_STATES)[np.argmax(t[:, GRIPPER], axis=1)]
        fig.add_trace(
            go.Scatter3d(
                x=t[:, 3],
                y=t[:, 4],
                z=t[:, 5],
                mode="lines+markers",
                name=f"trajectory {i}" + ("" if np.isnan(ll) else f" (log-lik {ll:.2f})"),  # the flow has none
                text=grip,
                hovertemplate="%{text}<br>x %{x:.3f} y %{y:.3f} z %{z:.3f}<extra></extra>",
                marker={"size": 3, "color": trajectory_colour(i)},
                line={"width": 4, "color": trajectory_colour(i)},
            )
        )
    fig.update_layout(
        title=title[:120],
        scene={"aspectmode": "data", "xaxis_title": "x (m)", "yaxis_title": "y (m)", "zaxis_title": "z (m)"},
        margin={"l": 0, "r": 0, "t": 40, "b": 0},
        legend={"itemclick": "toggle"},
    )
    return fig
