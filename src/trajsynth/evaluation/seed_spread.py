"""How far the cross-validated headline moves when only the folds' training randomness changes.

The pair-bootstrap interval says how much a mean would move with other test pairs; it says nothing
of how much it moves when the same folds are trained again with other seeds (another machine's last
bits take training down another path in the same way). The seed spread reruns every fold with
other training draws (``evaluate.training_draw``; the folds and their pairs stay as they are) and
reports, per headline row, each draw's mean and their standard deviation and range.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np
import pandas as pd

KEY = ["method", "protocol", "metric"]
# A rerun is a new draw: its difference from the committed draw has sd sqrt(2) * sd(draws); three of
# those sds is what a reproduction check lets a learned number move before it says "differs"
SPREAD_SDS = 3.0


def seed_spread(tables: Mapping[int, pd.DataFrame]) -> pd.DataFrame:
    """``tables``: the headline table (:func:`~trajsynth.evaluation.headline.headline_table`) of each
    training draw, draw 0 (the committed headline) among them. One row per (method, protocol, metric)
    every draw has: ``draw_<d>`` each draw's mean, ``n_draws``, ``sd`` their standard deviation
    (ddof 1), ``range`` (max - min) and ``tolerance``, how far a rerun's mean may move from draw 0's
    within the spread (:data:`SPREAD_SDS` sds of a difference of two draws)."""
    if 0 not in tables or len(tables) < 2:
        raise ValueError(f"a seed spread needs draw 0 and at least one other, got draws {sorted(tables)}")
    means = pd.concat(
        {d: t.set_index(KEY)["mean"] for d, t in sorted(tables.items())}, axis=1, join="inner"
    )  # (rows, draws)
    means.columns = [f"draw_{d}" for d in means.columns]
    values = means.to_numpy(dtype=float)
    out = means.reset_index()
    out["n_draws"] = values.shape[1]
    out["sd"] = values.std(axis=1, ddof=1)
    out["range"] = values.max(axis=1) - values.min(axis=1)
    out["tolerance"] = SPREAD_SDS * np.sqrt(2.0) * out["sd"]
    return out
