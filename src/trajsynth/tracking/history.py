"""Read metric histories back from MLflow, e.g. for DVC plots and the report."""

from __future__ import annotations

import pandas as pd


def metric_history(client, run_id: str, keys: list[str]) -> pd.DataFrame:
    """One row per step, one column per metric key (the last value logged at each step)."""
    frames = []
    for key in keys:
        points = client.get_metric_history(run_id, key)
        if points:
            s = pd.Series({p.step: p.value for p in sorted(points, key=lambda p: p.timestamp)}, name=key)
            frames.append(s)
    if not frames:
        return pd.DataFrame(columns=["step", *keys])
    table = pd.concat(frames, axis=1).sort_index()
    table.index.name = "step"
    return table.reset_index()
