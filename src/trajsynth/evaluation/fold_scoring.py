"""A fold's answers scored against its experts (long table), the same-pair ceilings, and the
generator a fold's validation pairs choose."""

from __future__ import annotations

import numpy as np
import pandas as pd

from ..data.copies import distinct
from ..data.processed import ProcessedDataset
from . import methods
from .methods import CHOSEN
from .scoring import HEADLINE_METRIC, pairwise_scores, score_method


def same_pair_scores(
    ds: ProcessedDataset, pairs: np.ndarray, copy_labels: np.ndarray | None, protocol: str
) -> pd.DataFrame:
    """The ``same_pair`` ceiling: for each pair, every two distinct demonstrations (copies left
    out), one scored against the other; NaN rows for a pair with fewer than two."""
    demo_pair = ds.demos["pair_id"].to_numpy()
    labels = np.arange(len(demo_pair)) if copy_labels is None else copy_labels
    rows = []
    for p in pairs:
        own = distinct(labels, np.flatnonzero(demo_pair == p))
        for metric, value in pairwise_scores(ds.traj25[own]).items():
            rows.append((int(p), "same_pair", protocol, metric, value))
    return pd.DataFrame(rows, columns=["pair_id", "method", "protocol", "metric", "value"])


def score_fold(
    ds: ProcessedDataset,
    answers_by_protocol: dict[str, dict[str, np.ndarray]],
    pairs: np.ndarray,
    experts: np.ndarray,
    oracle_pool: np.ndarray,
    copy_labels: np.ndarray | None = None,
) -> pd.DataFrame:
    """The long score table of every method on ``pairs`` (their experts ``experts``), plus the
    ceilings, which read the pairs' demonstrations by definition."""
    t25, demo_pair = ds.traj25, ds.demos["pair_id"].to_numpy()
    expert_traj = t25[experts]
    frames = [
        score_method(trajs, expert_traj, pairs, method, protocol)
        for protocol, by_method in answers_by_protocol.items()
        for method, trajs in by_method.items()
    ]
    oracle = t25[oracle_pool[methods.oracle(expert_traj, t25[oracle_pool])]]
    others = [t25[np.setdiff1d(np.flatnonzero(demo_pair == p), [e])] for p, e in zip(pairs, experts)]
    same_pair = same_pair_scores(ds, pairs, copy_labels, "fair")
    for protocol in answers_by_protocol:
        frames.append(score_method(oracle, expert_traj, pairs, "oracle_retrieval", protocol))
        frames.append(score_method(others, expert_traj, pairs, "same_pair_medoid", protocol))
        frames.append(same_pair.assign(protocol=protocol))
    return pd.concat(frames, ignore_index=True)


GENERATOR_PREFIXES = ("rnn_mdn_", "flow_")  # the thesis's RNN-MDN rows, the flow's rows


def chosen_generator(val_scores: pd.DataFrame) -> str:
    """The generator row (``rnn_mdn_*`` or ``flow_*``) with the lowest mean headline metric on
    the fold's own validation pairs (fair protocol): the one a user would deploy; the first name
    on ties."""
    v = val_scores[
        (val_scores.protocol == "fair")
        & (val_scores.metric == HEADLINE_METRIC)
        & val_scores.method.str.startswith(GENERATOR_PREFIXES)
    ]
    means = v.groupby("method")["value"].mean().sort_index()
    return str(means.idxmin())


def with_chosen(scores: pd.DataFrame, method: str) -> pd.DataFrame:
    """``scores`` plus a copy of ``method``'s rows named :data:`CHOSEN`."""
    return pd.concat([scores, scores[scores.method == method].assign(method=CHOSEN)], ignore_index=True)
