"""One fold of the cross-validated evaluation: train on the fold's training pairs, choose on its
validation pairs, score every method on its test pairs under both protocols.

What each step may read (the fair protocol, checked by a test that replaces the test
demonstrations by NaN): training uses the training pairs' demonstrations, choices (the DME
snapshot, early stopping, the retrieved pool's size and temperature, the sampling bias, the
generator a user would deploy) the fold's own validation pairs'; test pairs contribute only
their point cloud and instruction until :func:`score_fold` compares the answers with their
demonstrations.

Copies (:mod:`trajsynth.data.copies`): a training demonstration that is a copy of a validation
or test demonstration, and a validation demonstration that is a copy of a test one, are left
out of the fold (:func:`fold_demos`), so no held-out expert can be looked up in training.
"""

from __future__ import annotations

import logging
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import pandas as pd
import torch

from ..data.processed import ProcessedDataset
from ..inference.flow import FlowGenerator
from ..inference.generator import Generator
from ..metrics import optimal_demos
from ..progress import Stopwatch
from .fold_answers import answers, choose_biases
from .fold_retrieval import Retrieval, choose_pool, leave_pair_out_picks, retrieve
from .fold_scoring import chosen_generator, score_fold, with_chosen
from .fold_training import fit_fold_flow, train_fold_decoder, train_fold_encoder
from .folds import FoldSettings, FoldSplit, demos_of, experts_with_copy, fold_demos, optimal_among, prefixed
from .methods import CHOSEN

logger = logging.getLogger(__name__)


@dataclass
class FoldResult:
    scores: pd.DataFrame  # long: pair_id, method, protocol, metric, value
    choices: dict  # per model: best epoch, chosen bias, validation DTW-MT per bias
    val_scores: pd.DataFrame  # the same long table on the validation pairs (fair protocol)


@dataclass
class FittedFold:
    """What a fold learned and chose, from its training and validation pairs only."""

    pair_emb: np.ndarray  # (P, M) every pair's embedding (from its point cloud and instruction)
    train_emb: np.ndarray  # (D_train, M) the training demonstrations' embeddings
    train_demos: np.ndarray
    generators: dict[str, Generator]
    bias: dict[str, float]
    choices: dict
    val_scores: pd.DataFrame  # every method on the validation pairs (fair protocol), CHOSEN included
    settings: FoldSettings  # the fold's settings with its chosen pool
    flow: FlowGenerator | None = None  # the whole-trajectory flow (s.flow set), else None


def fit_fold(
    ds: ProcessedDataset,
    dtw15: np.ndarray,
    split: FoldSplit,
    s: FoldSettings,
    log: Callable | None = None,
    stopwatch: Stopwatch | None = None,
) -> FittedFold:
    """Train the encoder and the decoders on the training pairs; on the validation pairs the DME
    snapshot, early stopping, the pool, the sampling biases, the generator to deploy and the
    validation scores of every method. ``stopwatch`` times each phase."""
    phase = (stopwatch or Stopwatch()).phase
    demo_pair = ds.demos["pair_id"].to_numpy()
    train_demos, val_demos = fold_demos(demo_pair, split)
    with phase("encoder"):
        encoder, encoder_choice = train_fold_encoder(ds, dtw15, split, s, log=prefixed(log, "encoder"))
    with torch.no_grad():
        pair_emb = encoder.embed_pairs(
            torch.as_tensor(ds.pc_grid, dtype=torch.float32), torch.as_tensor(ds.bow, dtype=torch.float32)
        ).numpy()
        train_emb = encoder.embed_trajs(torch.as_tensor(ds.traj15[train_demos], dtype=torch.float32)).numpy()
    with phase("pool"):
        val_pairs, val_experts, s, pool_choice = validation_pool(ds, dtw15, split, train_demos, val_demos, s)
    generators, bias, choices = {}, {}, {"dme": encoder_choice, "pool": pool_choice}
    choices["copies"] = {
        "train_demos_left_out": int(len(demos_of(demo_pair, split.train_pairs)) - len(train_demos)),
        "val_demos_left_out": int(len(demos_of(demo_pair, split.val_pairs)) - len(val_demos)),
    }
    val_r = retrieve(ds, dtw15, val_pairs, pair_emb, train_emb, train_demos, split.train_pairs, s)
    trained = {}
    for v in s.evaluate.models:
        with phase(f"decoder_{v}"):
            trained[v] = train_fold_decoder(
                v, ds, pair_emb, train_demos, val_demos, s, log=prefixed(log, f"rnn_mdn_{v}")
            )
    if s.evaluate.guided:  # the full context plus a retrieved trajectory: the pool pick of the demonstration's pair
        val_pick = dict(zip(val_pairs, val_r.pool_mbr))
        guides = np.concatenate(
            [
                leave_pair_out_picks(ds, train_demos, split.train_pairs, s),
                [val_pick[p] for p in demo_pair[val_demos]],
            ]
        ).astype(int)
        with phase("decoder_guided"):
            trained["guided"] = train_fold_decoder(
                "full", ds, pair_emb, train_demos, val_demos, s, log=prefixed(log, "rnn_mdn_guided"), guides=guides
            )
    for variant, (gen, final) in trained.items():
        with phase("biases"):
            generators[variant] = gen
            for name, (bias[name], per_bias) in choose_biases(
                variant, gen, ds, val_r, pair_emb[val_pairs], val_experts, s
            ).items():
                choices[f"rnn_mdn_{name}"] = {"bias": bias[name], "val_by_bias": per_bias}
            choices[f"rnn_mdn_{variant}"] = {
                "best_epoch": final.get("best_epoch"),
                "epochs_run": final.get("epochs_run"),
                "val_loss": final.get("test/loss"),
                **choices[f"rnn_mdn_{variant}"],
            }
    flow = None
    if s.flow is not None:
        with phase("flow"):
            flow, choices["flow"] = fit_fold_flow(ds, train_demos, split.train_pairs, val_r, val_experts, s, log)
        bias.update(choices["flow"]["noise_scale"])
    with phase("validation_answers"):
        val_answers = answers(ds, val_r, pair_emb[val_pairs], generators, bias, s, "fair", seed=s.seed, flow=flow)
        val_scores = score_fold(ds, {"fair": val_answers}, val_pairs, val_experts, train_demos, split.copy_labels)
    if generators or flow is not None:
        choices[CHOSEN] = chosen_generator(val_scores)
        val_scores = with_chosen(val_scores, choices[CHOSEN])
    return FittedFold(
        pair_emb=pair_emb,
        train_emb=train_emb,
        train_demos=train_demos,
        generators=generators,
        bias=bias,
        choices=choices,
        val_scores=val_scores,
        settings=s,
        flow=flow,
    )


def validation_pool(
    ds: ProcessedDataset,
    dtw15: np.ndarray,
    split: FoldSplit,
    train_demos: np.ndarray,
    val_demos: np.ndarray,
    s: FoldSettings,
) -> tuple[np.ndarray, np.ndarray, FoldSettings, dict]:
    """The fold's validation pairs that have demonstrations, their experts (among the validation
    demonstrations), ``s`` with the pool its validation pairs choose, and that choice."""
    demo_pair = ds.demos["pair_id"].to_numpy()
    val_pairs = split.val_pairs[np.isin(split.val_pairs, demo_pair[val_demos])]
    val_experts = optimal_among(dtw15, demo_pair, val_pairs, val_demos)
    s, pool_choice = choose_pool(ds, val_pairs, val_experts, train_demos, split.train_pairs, s)
    return val_pairs, val_experts, s, pool_choice


def fair_answers(
    ds: ProcessedDataset, dtw15: np.ndarray, fitted: FittedFold, split: FoldSplit, pairs: np.ndarray
) -> tuple[Retrieval, dict[str, np.ndarray]]:
    """Every method's answer for ``pairs`` under the fair protocol: from their point clouds and
    instructions and the training data only."""
    s = fitted.settings
    r = retrieve(ds, dtw15, pairs, fitted.pair_emb, fitted.train_emb, fitted.train_demos, split.train_pairs, s)
    return r, answers(
        ds, r, fitted.pair_emb[pairs], fitted.generators, fitted.bias, s, "fair", seed=s.seed + 1000, flow=fitted.flow
    )


def score_test_pairs(
    ds: ProcessedDataset, dtw15: np.ndarray, fitted: FittedFold, split: FoldSplit
) -> tuple[pd.DataFrame, np.ndarray]:
    """Every method's scores on the fold's test pairs (those with demonstrations) under both
    protocols, and the pairs' experts. The test demonstrations are read only once the fair
    protocol's answers are made."""
    demo_pair = ds.demos["pair_id"].to_numpy()
    test_pairs = split.test_pairs[np.isin(split.test_pairs, demo_pair)]
    r, fair = fair_answers(ds, dtw15, fitted, split, test_pairs)
    experts = optimal_demos(dtw15, demo_pair, test_pairs)  # the test demonstrations are read from here on
    thesis = answers(
        ds,
        r,
        fitted.pair_emb[test_pairs],
        fitted.generators,
        fitted.bias,
        fitted.settings,
        "thesis",
        ds.traj25[experts],
        seed=fitted.settings.seed + 2000,
    )
    thesis.update({name: fair[name] for name in fair if name.startswith("flow_")})  # no start pose: alike
    scores = score_fold(
        ds, {"fair": fair, "thesis": thesis}, test_pairs, experts, fitted.train_demos, split.copy_labels
    )
    return scores, experts


def run_fold(
    ds: ProcessedDataset, dtw15: np.ndarray, split: FoldSplit, s: FoldSettings, log: Callable | None = None
) -> FoldResult:
    """Train, choose on validation, answer and score the test pairs of one fold."""
    stopwatch = Stopwatch()
    fitted = fit_fold(ds, dtw15, split, s, log, stopwatch)
    with stopwatch.phase("test_answers"):
        scores, experts = score_test_pairs(ds, dtw15, fitted, split)
    if CHOSEN in fitted.choices:
        scores = with_chosen(scores, fitted.choices[CHOSEN])
    scores.insert(0, "fold", split.fold)
    choices = dict(fitted.choices)
    choices["copies"] = {
        **choices["copies"],
        "test_experts_with_copy_in_training": experts_with_copy(split.copy_labels, experts, fitted.train_demos),
    }
    val_scores = fitted.val_scores.copy()
    val_scores.insert(0, "fold", split.fold)
    logger.info(f"fold {split.fold}: {stopwatch.summary()}")
    if log is not None:
        log(stopwatch.metrics(), 0)
    return FoldResult(scores=scores, choices=choices, val_scores=val_scores)
