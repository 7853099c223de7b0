"""The headline rows that need no trained model, recomputed for one fold from the processed data.

A fold's floors, gaming floors, control and ceilings that read neither the DME encoder nor a
generator (:data:`MODEL_FREE`) depend only on the data, the grouping, the folds and the fixed
rules of retrieval and scoring. Recomputing them is how the committed headline is checked
against what the code computes today (``trajsynth.workflows.golden``): a changed grouping
threshold, resampling detail or retrieval weight changes them, with no model to train.

They are computed by the very functions :func:`trajsynth.evaluation.crossval.run_fold` uses
(:func:`~trajsynth.evaluation.crossval.validation_pool` for the pool the validation pairs choose,
:func:`~trajsynth.evaluation.crossval.score_test_pairs` for the answers and scores), with a
constant embedding standing in for the encoder; the rows that read it (``dme_nn``,
``nn_replay``, ``knn_medoid``, ``stand_still`` and ``stand_still_far``, whose start waypoint is
the DME neighbour's) are dropped.
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from ..data.processed import ProcessedDataset
from .crossval import FittedFold, score_test_pairs, validation_pool
from .folds import FoldSettings, FoldSplit, fold_demos
from .methods import CEILINGS, CONTROLS, SCALES

MODEL_FREE = (
    "raw_feature_nn",
    "raw_pool_mbr",
    "chance",
    "hover_far",
    *(f"raw_pool_mbr_x{f:g}" for f in SCALES),
    *CONTROLS,
    *CEILINGS,
)


def model_free_scores(ds: ProcessedDataset, dtw15: np.ndarray, split: FoldSplit, s: FoldSettings) -> pd.DataFrame:
    """The long score table (fold, pair_id, method, protocol, metric, value) of the
    :data:`MODEL_FREE` methods on the fold's test pairs, both protocols, as ``run_fold`` scores them."""
    demo_pair = ds.demos["pair_id"].to_numpy()
    train_demos, val_demos = fold_demos(demo_pair, split)
    _, _, chosen, _ = validation_pool(ds, dtw15, split, train_demos, val_demos, s)
    no_encoder = FittedFold(
        pair_emb=np.zeros((len(ds.pc_grid), 1)),  # (P, 1): every pair alike, the rows reading it dropped
        train_emb=np.zeros((len(train_demos), 1)),
        train_demos=train_demos,
        generators={},
        bias={},
        choices={},
        val_scores=pd.DataFrame(),
        settings=chosen,
    )
    scores, _ = score_test_pairs(ds, dtw15, no_encoder, split)
    scores = scores[scores.method.isin(MODEL_FREE)].reset_index(drop=True)
    scores.insert(0, "fold", split.fold)
    return scores
