"""Retrieval for a fold's pairs from its training demonstrations: the DME neighbours, the
raw-feature neighbour, the retrieved pool (its size and temperature chosen on validation)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..data.processed import ProcessedDataset
from ..data.records import POSITION
from ..inference import retrieval
from . import methods
from .baselines import chance_baseline
from .folds import FoldSettings, optimal_among
from .scoring import HEADLINE_METRIC, score_method


@dataclass
class Retrieval:
    """What retrieval answers for a set of pairs (demo indices into the dataset)."""

    nn: np.ndarray  # (n,) DME nearest neighbour
    knn_medoid: np.ndarray  # (n,)
    raw_nn: np.ndarray  # (n,)
    chance: np.ndarray  # (n, draws)
    pool: list[np.ndarray]  # n arrays of demo ids: the retrieved pool
    pool_weights: list[np.ndarray]  # n arrays, each summing to 1
    pool_mbr: np.ndarray  # (n,) the pool's weighted medoid
    random_demos: np.ndarray  # (n, control_candidates) random training demonstrations (the control)
    far_direction: np.ndarray  # (3,) the training demonstrations' mean start direction (hover_far)
    raw_feats: np.ndarray | None = None  # (n, F) the pairs' raw features (what the flow is conditioned on)


def retrieve(
    ds: ProcessedDataset,
    dtw15: np.ndarray,
    pairs: np.ndarray,
    pair_emb: np.ndarray,
    train_demo_emb: np.ndarray,
    train_demos: np.ndarray,
    train_pairs: np.ndarray,
    s: FoldSettings,
) -> Retrieval:
    demo_pair = ds.demos["pair_id"].to_numpy()
    near = train_demos[retrieval.neighbours(pair_emb[pairs], train_demo_emb, s.evaluate.k)]  # (n, k) dataset demo ids
    feats = retrieval.raw_features(ds.pc_grid, ds.bow)
    train_pairs = train_pairs[np.isin(train_pairs, demo_pair[train_demos])]  # pairs with demonstrations
    nearest_pair = train_pairs[retrieval.raw_feature_nn(feats[pairs], feats[train_pairs])]
    raw_nn = optimal_among(dtw15, demo_pair, nearest_pair, train_demos)
    chance = train_demos[chance_baseline(len(pairs), len(train_demos), n_draws=s.evaluate.chance_draws, seed=s.seed)]
    pool, pool_w, pool_mbr = retrieved_pools(ds, pairs, train_demos, train_pairs, s)
    rng = np.random.default_rng(s.seed + 7)  # its own stream: the chance draws stay as they were
    return Retrieval(
        nn=near[:, 0],
        knn_medoid=methods.medoid(near, dtw15),
        raw_nn=raw_nn,
        chance=chance,
        pool=pool,
        pool_weights=pool_w,
        pool_mbr=pool_mbr,
        random_demos=train_demos[rng.integers(0, len(train_demos), size=(len(pairs), s.evaluate.control_candidates))],
        far_direction=ds.traj25[train_demos, 0][:, POSITION].mean(axis=0),
        raw_feats=feats[pairs],
    )


def retrieved_pools(
    ds: ProcessedDataset,
    pairs: np.ndarray,
    train_demos: np.ndarray,
    train_pairs: np.ndarray,
    s: FoldSettings,
) -> tuple[list[np.ndarray], list[np.ndarray], np.ndarray]:
    """For each of ``pairs``: the demonstrations of its ``pool_pairs`` raw-feature nearest
    ``train_pairs`` (dataset demo ids), their weights (each demo its pair's, summing to 1) and
    the pool's MBR pick (the member with the smallest weighted expert-weighted DTW-MT to the pool)."""
    demo_pair = ds.demos["pair_id"].to_numpy()
    feats = retrieval.raw_features(ds.pc_grid, ds.bow)
    rows, pair_w = retrieval.raw_feature_neighbours(
        feats[pairs], feats[train_pairs], s.evaluate.pool_pairs, s.evaluate.pool_temperature
    )
    pool, pool_w = [], []
    for near_pairs, w in zip(train_pairs[rows], pair_w):
        members = train_demos[np.isin(demo_pair[train_demos], near_pairs)]
        weight = np.array([w[list(near_pairs).index(p)] for p in demo_pair[members]])  # each demo its pair's weight
        pool.append(members)
        pool_w.append(weight / weight.sum())
    pool_mbr = np.array([p[retrieval.pool_mbr_pick(ds.traj15[p], w)] for p, w in zip(pool, pool_w)], dtype=int)
    return pool, pool_w, pool_mbr


def choose_pool(
    ds: ProcessedDataset,
    val_pairs: np.ndarray,
    val_experts: np.ndarray,
    train_demos: np.ndarray,
    train_pairs: np.ndarray,
    s: FoldSettings,
) -> tuple[FoldSettings, dict]:
    """The (pool_pairs, pool_temperature) of ``s.pool_grid`` whose ``raw_pool_mbr`` answers score
    best (mean headline metric) on the fold's validation pairs; ``s`` with it, and every score.
    An empty grid keeps ``s``'s values (fixed before any fold ran)."""
    if not s.pool_grid:
        return s, {}
    demo_pair = ds.demos["pair_id"].to_numpy()
    train_pairs = train_pairs[np.isin(train_pairs, demo_pair[train_demos])]
    val = {}
    for n_pairs, temperature in s.pool_grid:
        trial = s.with_pool(int(n_pairs), float(temperature))
        pick = retrieved_pools(ds, val_pairs, train_demos, train_pairs, trial)[2]
        scores = score_method(ds.traj25[pick], ds.traj25[val_experts], val_pairs, "raw_pool_mbr", "fair")
        val[f"{int(n_pairs)}/{float(temperature):g}"] = float(
            scores.loc[scores.metric == HEADLINE_METRIC, "value"].mean()
        )
    best = min(val, key=val.get)  # the first of the grid on ties
    n_pairs, temperature = s.pool_grid[list(val).index(best)]
    chosen = s.with_pool(int(n_pairs), float(temperature))
    return chosen, {"pool_pairs": int(n_pairs), "pool_temperature": float(temperature), "val_by_setting": val}


def leave_pair_out_picks(ds: ProcessedDataset, train_demos: np.ndarray, train_pairs: np.ndarray, s: FoldSettings):
    """(len(train_demos),) the pool pick of each training demonstration's pair, retrieved from
    the *other* training pairs: a guided decoder trained on its own pair's pick could learn to copy."""
    demo_pair = ds.demos["pair_id"].to_numpy()
    train_pairs = train_pairs[np.isin(train_pairs, demo_pair[train_demos])]
    pick = {}
    for p in train_pairs:
        others = train_demos[demo_pair[train_demos] != p]
        pick[p] = retrieved_pools(ds, np.array([p]), others, train_pairs[train_pairs != p], s)[2][0]
    return np.array([pick[p] for p in demo_pair[train_demos]], dtype=int)
