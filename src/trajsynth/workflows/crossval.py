"""Stages crossval (one job per fold) and headline (the table over all folds)."""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path
from typing import Callable

import numpy as np
import pandas as pd

from ..config.schema import Config
from ..device import resolve_device
from ..data.groups import export_groups, grouped_folds, validation_split
from ..data.processed import ProcessedDataset
from ..evaluation.crossval import FoldResult, FoldSettings, FoldSplit, run_fold
from ..evaluation.decoding import Decoding
from ..evaluation.headline import MODEL_PREFIX, headline_table, target_verdict, wide
from ..errors import MissingStageOutputError
from ..io import atomic_path, write_json
from ..models.decoder import DecoderConfig
from .encoder import encoder_config


def pair_groups(c: Config, ds: ProcessedDataset) -> np.ndarray:
    """(P,) group of every pair: its object, or for the export (no object ids) the rule of
    :func:`trajsynth.data.groups.export_groups`."""
    if ds.meta.get("source") == "dme_npy":
        g = c.evaluate.groups
        return export_groups(ds.pc_grid, ds.bow, adjacent_corr=g.adjacent_corr, duplicate_corr=g.duplicate_corr,
                             same_instruction=g.same_instruction)
    return pd.factorize(ds.pairs["object_id"])[0]


def fold_split(c: Config, ds: ProcessedDataset, fold: int) -> FoldSplit:
    groups = pair_groups(c, ds)
    folds = grouped_folds(groups, c.evaluate.n_folds, c.seed)
    train, val = validation_split(np.flatnonzero(folds != fold), groups, c.evaluate.val_fraction, c.seed + fold)
    return FoldSplit(fold=fold, train_pairs=train, val_pairs=val, test_pairs=np.flatnonzero(folds == fold))


def fold_settings(c: Config, ds: ProcessedDataset, fold: int) -> FoldSettings:
    e, t, d = c.evaluate, c.train_encoder, c.train_decoder
    encoder_training = {"iterations": e.encoder_iterations, "batch_size": t.batch_size, "lr": t.lr,
                        "lr_decay": t.lr_decay, "decay_every": t.decay_every, "negatives": t.negatives, "t_s": t.t_s,
                        "t_d": t.t_d, "margin_scale": t.margin_scale, "eval_every": t.eval_every}
    decoder_training = {"epochs": e.max_epochs, "batch_size": d.batch_size, "lr": d.lr, "lr_decay": d.lr_decay,
                        "clip": d.clip, "alpha": c.alpha, "beta": c.beta, "gamma": c.gamma}
    decoder = DecoderConfig(hidden_size=c.decoder.hidden_size, num_layers=c.decoder.num_layers,
                            n_mix_trans=c.n_mix_trans, n_mix_rot=c.n_mix_rot, eps=c.decoder.eps, dropout=c.dropout)
    # seeds differ per fold: each fold's training is its own stochastic draw
    return FoldSettings(encoder=encoder_config(c, ds), encoder_training=encoder_training, decoder=decoder,
                        decoder_training=decoder_training, models=list(e.models), patience=e.patience,
                        bias_grid=list(e.bias_grid), n_samples=e.n_samples, k=e.k, chance_draws=e.chance_draws,
                        pool_pairs=e.pool_pairs, pool_temperature=e.pool_temperature,
                        decodings=[Decoding(**dataclasses.asdict(d)) for d in e.decodings], guided=e.guided,
                        seed=c.seed + fold, device=str(resolve_device(c.device)))


def run_crossval_fold(c: Config, ds: ProcessedDataset, dtw15: np.ndarray, out_dir: Path,
                      log: Callable | None = None) -> FoldResult:
    """Score fold ``evaluate.fold`` and write ``<out_dir>/fold_<k>/`` (scores.csv, val_scores.csv,
    choices.json, split.json) as one folder, atomically."""
    fold = c.evaluate.fold
    split = fold_split(c, ds, fold)
    result = run_fold(ds, dtw15, split, fold_settings(c, ds, fold), log=log)
    with atomic_path(Path(out_dir) / f"fold_{fold}") as tmp:
        tmp.mkdir()
        result.scores.to_csv(tmp / "scores.csv", index=False, float_format="%.6g")
        result.val_scores.to_csv(tmp / "val_scores.csv", index=False, float_format="%.6g")
        (tmp / "choices.json").write_text(json.dumps(result.choices, indent=2, sort_keys=True) + "\n")
        (tmp / "split.json").write_text(json.dumps({k: np.asarray(v).tolist() for k, v in dataclasses.asdict(split).items()
                                                    if k != "fold"}) + "\n")
    return result


def load_folds(crossval_dir: Path, n_folds: int, name: str = "scores.csv") -> pd.DataFrame:
    missing = [k for k in range(n_folds) if not (Path(crossval_dir) / f"fold_{k}" / name).exists()]
    if missing:
        raise MissingStageOutputError(f"{crossval_dir}: no {name} for folds {missing} of evaluate.n_folds={n_folds} "
                                      "(run the crossval stage: python src/crossval.py)")
    return pd.concat([pd.read_csv(Path(crossval_dir) / f"fold_{k}" / name) for k in range(n_folds)], ignore_index=True)


def run_headline(c: Config, crossval_dir: Path, reports: Path) -> dict:
    """headline.csv, validation.csv, headline.md, the figure and a small metrics file."""
    from ..plots.headline import plot_headline

    n = c.evaluate.n_folds
    table = headline_table(load_folds(crossval_dir, n), n_resamples=c.evaluate.bootstrap_resamples, seed=c.seed)
    val = headline_table(load_folds(crossval_dir, n, "val_scores.csv"), n_resamples=c.evaluate.bootstrap_resamples,
                         seed=c.seed)
    choices = {k: json.loads((Path(crossval_dir) / f"fold_{k}" / "choices.json").read_text()) for k in range(n)}
    with atomic_path(reports / "headline.csv") as tmp:
        table.to_csv(tmp, index=False, float_format="%.4f")
    with atomic_path(reports / "validation.csv") as tmp:
        val.to_csv(tmp, index=False, float_format="%.4f")
    figure = plot_headline(table, reports / "figures" / "headline.png")
    fair = table[table.protocol == "fair"].set_index(["method", "metric"])["mean"]
    metrics = {f"{m}/{k}": float(v) for (m, k), v in fair.items() if k in ("dtw_mt", "accuracy", "dtw_mt_paired_diff")}
    write_json(reports / "metrics" / "headline.json", metrics)
    verdict = target_verdict(table, val) if table.method.str.startswith(MODEL_PREFIX).any() else None
    write_json(reports / "target.json", verdict or {})
    return {"table": table, "validation": val, "choices": choices, "figure": figure, "metrics": metrics,
            "target": verdict,
            "wide": {p: wide(table, p) for p in ("fair", "thesis")}}
