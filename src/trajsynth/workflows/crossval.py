"""Stages crossval (one job per fold) and headline (the table over all folds)."""

from __future__ import annotations

import dataclasses
import io
import json
from collections import Counter
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
import pandas as pd

from ..config.schema import Config
from ..data.copies import copy_labels
from ..data.groups import grouped_folds, pair_groups, validation_split
from ..data.processed import ProcessedDataset
from ..errors import DamagedStageOutputError, MissingStageOutputError
from ..evaluation.crossval import run_fold
from ..evaluation.folds import FoldSettings, FoldSplit
from ..evaluation.headline import PAIRED_METRICS, headline_table, target_verdict, wide
from ..evaluation.methods import CHOSEN
from ..evaluation.scoring import HEADLINE_METRIC
from ..io import (
    atomic_path,
    check_manifest,
    describe_output,
    read_csv,
    read_json,
    write_json,
    write_manifest,
    write_parquet,
)
from ..models.decoder import decoder_config
from ..models.encoder import encoder_config
from ..plots.headline import plot_headline
from ..runtime import resolve_device
from .dtw import DTW_FILE, load_dtw_matrix
from .encoder import encoder_sizes

if TYPE_CHECKING:
    from ..stage import StageRunContext


# fold k of training draw d trains with seed + k + stride * d: draws never share a fold's seed
TRAINING_DRAW_STRIDE = 1000
SCORE_FORMAT = "%.6g"  # the folds' score tables keep 6 significant digits: what the headline pools
ROLES = ("train", "val", "test")


def fold_split(c: Config, ds: ProcessedDataset, fold: int) -> FoldSplit:
    groups = pair_groups(ds, c.evaluate.groups)
    folds = grouped_folds(groups, c.evaluate.n_folds, c.seed)
    train, val = validation_split(np.flatnonzero(folds != fold), groups, c.evaluate.val_fraction, c.seed + fold)
    return FoldSplit(
        fold=fold,
        train_pairs=train,
        val_pairs=val,
        test_pairs=np.flatnonzero(folds == fold),
        copy_labels=copy_labels(ds.traj15, c.evaluate.groups.copy_tolerance_m),
    )


def fold_settings(c: Config, ds: ProcessedDataset, fold: int) -> FoldSettings:
    """The fold's settings: the evaluate section as it is, the models the params file describes
    (each fold training at most evaluate.encoder_iterations / max_epochs), the fold's own seed (of
    the training draw ``evaluate.training_draw``)."""
    e = c.evaluate
    return FoldSettings(
        evaluate=e,
        encoder=encoder_config(c.encoder, **encoder_sizes(ds)),
        encoder_training=dataclasses.replace(c.train_encoder, iterations=e.encoder_iterations),
        decoder=decoder_config(c, context_dim=0),  # context_dim: set per variant
        decoder_training=dataclasses.replace(c.train_decoder, epochs=e.max_epochs),
        loss_weights=(c.alpha, c.beta, c.gamma),
        seed=c.seed + fold + TRAINING_DRAW_STRIDE * e.training_draw,  # each fold's training: its own draw
        device=str(resolve_device(c.device)),
    )


def run_crossval(c: Config, run: StageRunContext) -> dict:
    """Score fold ``evaluate.fold`` and write ``<paths.reports>/crossval/fold_<k>/`` (scores.csv,
    val_scores.csv, choices.json, split.json) as one folder, atomically; record the folder and each
    method's mean fair score in the stage's run. Returns those means (``fair/<method>/<metric>``)."""
    ds = ProcessedDataset.load(c.paths.processed)
    dtw15 = load_dtw_matrix(Path(c.paths.dtw) / DTW_FILE, ds.traj15)
    fold = c.evaluate.fold
    split = fold_split(c, ds, fold)
    result = run_fold(ds, dtw15, split, fold_settings(c, ds, fold), log=run.log_metrics)
    folder = Path(c.paths.reports) / "crossval" / f"fold_{fold}"
    with atomic_path(folder) as tmp:
        tmp.mkdir()
        result.scores.to_csv(tmp / "scores.csv", index=False, float_format=SCORE_FORMAT)
        result.val_scores.to_csv(tmp / "val_scores.csv", index=False, float_format=SCORE_FORMAT)
        (tmp / "choices.json").write_text(json.dumps(result.choices, indent=2, sort_keys=True) + "\n")
        pairs = {k: np.asarray(v).tolist() for k, v in dataclasses.asdict(split).items() if k.endswith("_pairs")}
        pairs["groups"] = pair_groups(ds, c.evaluate.groups).tolist()  # every pair's group, for folds.csv
        (tmp / "split.json").write_text(json.dumps(pairs) + "\n")
        write_manifest(tmp)  # the headline refuses a score changed by hand or by damage (text has no checksum)
    fair = result.scores.query("protocol == 'fair'").groupby(["method", "metric"])["value"].mean()
    metrics = {f"fair/{m}/{k}": float(v) for (m, k), v in fair.items()}
    # the fold's validation pairs, what every choice of the fold was made on (the sweep objective)
    val = result.val_scores.query("protocol == 'fair'").groupby(["method", "metric"])["value"].mean()
    metrics |= {f"val/{m}/{k}": float(v) for (m, k), v in val.items()}
    run.log_metrics(metrics)
    run.log_artifact(folder)
    return metrics


def as_written(scores: pd.DataFrame) -> pd.DataFrame:
    """``scores`` as the headline reads them back from a fold's scores.csv (:data:`SCORE_FORMAT`)."""
    return pd.read_csv(io.StringIO(scores.to_csv(index=False, float_format=SCORE_FORMAT)))


def fold_assignment(splits: dict[int, dict], groups) -> pd.DataFrame:
    """(fold, pair_id, group, role) for every fold and every pair in it: ``splits`` maps each fold
    to its ``train_pairs``, ``val_pairs`` and ``test_pairs``; ``groups`` (P,) every pair's group."""
    groups = np.asarray(groups)
    rows = [
        (int(k), int(p), int(groups[p]), role)
        for k, split in sorted(splits.items())
        for role in ROLES
        for p in split[f"{role}_pairs"]
    ]
    table = pd.DataFrame(rows, columns=["fold", "pair_id", "group", "role"])
    return table.sort_values(["fold", "pair_id"], kind="stable").reset_index(drop=True)


def load_folds(crossval_dir: Path, n_folds: int, name: str = "scores.csv") -> pd.DataFrame:
    missing = [k for k in range(n_folds) if not (Path(crossval_dir) / f"fold_{k}" / name).exists()]
    if missing:
        raise MissingStageOutputError(
            f"{crossval_dir}: no {name} for folds {missing} of evaluate.n_folds={n_folds} "
            "(run the crossval stage: python src/crossval.py)"
        )
    for k in range(n_folds):
        check_manifest(Path(crossval_dir) / f"fold_{k}", "crossval")
    return pd.concat(
        [read_csv(Path(crossval_dir) / f"fold_{k}" / name, stage="crossval") for k in range(n_folds)], ignore_index=True
    )


def run_headline(c: Config, run: StageRunContext) -> dict:
    """headline.csv, validation.csv, target.json, the figure and a small metrics file from the
    folds under ``<paths.reports>/crossval``, each recorded in the stage's run. Returns the tables,
    the metrics and the target's verdict."""
    reports = Path(c.paths.reports)
    crossval_dir = reports / "crossval"
    n = c.evaluate.n_folds
    scores = load_folds(crossval_dir, n)
    table = headline_table(scores, n_resamples=c.evaluate.bootstrap_resamples, seed=c.seed)
    val = headline_table(
        load_folds(crossval_dir, n, "val_scores.csv"), n_resamples=c.evaluate.bootstrap_resamples, seed=c.seed
    )
    choices = {k: read_json(Path(crossval_dir) / f"fold_{k}" / "choices.json", stage="crossval") for k in range(n)}
    splits = {k: read_json(Path(crossval_dir) / f"fold_{k}" / "split.json", stage="crossval") for k in range(n)}
    if "groups" not in splits[0]:  # written before split.json held the groups
        shown, rerun = describe_output(Path(crossval_dir) / "fold_0" / "split.json", "crossval")
        raise DamagedStageOutputError(
            f"{shown} has no groups (an older crossval wrote it): run {rerun}", reason="stale"
        )
    with atomic_path(reports / "headline.csv") as tmp:  # every digit: the golden test compares to 1e-9
        table.to_csv(tmp, index=False)
    with atomic_path(reports / "pair_scores.parquet") as tmp:  # what the headline aggregates, pair by pair
        write_parquet(scores, tmp, compression="zstd")
    with atomic_path(reports / "folds.csv") as tmp:
        fold_assignment(splits, splits[0]["groups"]).to_csv(tmp, index=False)
    with atomic_path(reports / "validation.csv") as tmp:
        val.to_csv(tmp, index=False, float_format="%.4f")
    picked = Counter(ch.get(CHOSEN) for ch in choices.values() if ch.get(CHOSEN))
    chosen = ", ".join(f"{m} in {k} of {n} folds" for m, k in picked.most_common()) or None
    figure = plot_headline(table, reports / "figures" / "headline.png", chosen=chosen)
    fair = table[table.protocol == "fair"].set_index(["method", "metric"])["mean"]
    kept = (HEADLINE_METRIC, "success", "dtw_mt", "accuracy", *(f"{m}_paired_diff" for m in PAIRED_METRICS))
    metrics = {f"{m}/{k}": float(v) for (m, k), v in fair.items() if k in kept}
    write_json(reports / "metrics" / "headline.json", metrics)
    verdict = target_verdict(table) if (table.method == CHOSEN).any() else None
    if verdict is not None:  # what each fold chose on its own validation pairs, and its copies
        verdict["folds"] = {
            str(k): {key: ch.get(key) for key in (CHOSEN, "pool", "copies")} for k, ch in choices.items()
        }
    write_json(reports / "target.json", verdict or {})
    run.log_metrics(metrics)
    for path in (
        reports / "headline.csv",
        reports / "validation.csv",
        reports / "target.json",
        figure,
        reports / "folds.csv",
    ):
        run.log_artifact(path)
    return {
        "table": table,
        "validation": val,
        "choices": choices,
        "figure": figure,
        "metrics": metrics,
        "target": verdict,
        "wide": {p: wide(table, p) for p in ("fair", "thesis")},
    }
