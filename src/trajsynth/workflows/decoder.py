"""Stage train_decoder: one RNN-MDN per context variant, then Tables 5-1 to 5-5 and figures."""

from __future__ import annotations

import logging
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
import pandas as pd
import torch
from joblib import Parallel, delayed

from ..config.schema import Config
from ..data.contexts import Contexts
from ..data.groups import pair_groups, validation_split
from ..data.processed import ProcessedDataset
from ..data.records import GRIPPER_STATES
from ..evaluation.baselines import chance_baseline
from ..evaluation.synthesis import hallucination_tables, synthesis_panels, synthesis_tables
from ..inference.generator import Generator
from ..io import atomic_path, write_json
from ..models.decoder import (
    TrajectoryDecoder,
    context_dim_for,
    decoder_config,
    load_decoder,
    save_decoder,
)
from ..plots.trajectories import plot_hallucinated, plot_synthesis
from ..runtime import resolve_device, resolve_threads
from ..stage import output_dirs
from ..tracking.history import metric_history
from ..training.decoder_training import evaluate_loss, train_decoder
from ..training.teacher_forcing import demo_contexts, teacher_forced_metrics

log = logging.getLogger(__name__)

if TYPE_CHECKING:
    from ..stage import StageRunContext

LogFn = Callable[[dict, int], None]


TRAIN_CURVE_DEMOS = 250  # per-epoch train curves on a fixed sample of this many training demos


def validation_demos(c: Config, ds: ProcessedDataset) -> tuple[np.ndarray, np.ndarray]:
    """(fit, val) training demonstrations: ``train_decoder.val_fraction`` of the training pairs'
    groups (objects; the export's rebuilt groups) held out for early stopping, by seed."""
    train_pairs = ds.split_index("train", of="pairs")
    _, val_pairs = validation_split(
        train_pairs, pair_groups(ds, c.evaluate.groups), c.train_decoder.val_fraction, c.seed
    )
    train = ds.split_index("train")
    is_val = np.isin(ds.demos["pair_id"].to_numpy()[train], val_pairs)
    return train[~is_val], train[is_val]


def train_variant(
    c: Config,
    ds: ProcessedDataset,
    ctx: Contexts,
    variant: str,
    *,
    checkpoint: Path,
    model_path: Path,
    log: LogFn | None,
    threads: int,
    curves: bool = True,
    prefix: str | None = None,
) -> dict:
    """Train the decoder for one context variant on ``threads`` threads and save it to
    ``model_path``; returns its final metrics. Every epoch is logged as ``<prefix>/<metric>``
    (``prefix`` defaults to the variant's name).

    With ``train_decoder.patience`` > 0 it trains on the training pairs less a validation share
    (:func:`validation_demos`) and stops early on their loss (``val/*``), keeping the best epoch;
    the returned ``test/*`` loss terms are then the kept model's on the test split.
    With ``curves``, each epoch also scores the teacher-forced predictions (RMSE, DTW-MT) and the
    loss on the test split, and the predictions on a fixed seeded sample of training
    demonstrations (the whole training split would make that evaluation a quarter of the
    epoch's time). Curves are for reading; no choice is made on them.
    """
    torch.set_num_threads(threads)
    emb_dim = ctx.pair_embedding.shape[1]
    torch.manual_seed(c.seed)
    model = TrajectoryDecoder(decoder_config(c, context_dim_for(variant, emb_dim))).to(resolve_device(c.device))
    t = c.train_decoder
    train, test = ds.split_index("train"), ds.split_index("test")
    early = t.patience > 0
    fit, val = validation_demos(c, ds) if early else (train, test)
    rng = np.random.default_rng(c.seed)
    curve_train = np.sort(rng.choice(fit, size=min(TRAIN_CURVE_DEMOS, len(fit)), replace=False))
    weights = dict(alpha=c.alpha, beta=c.beta, gamma=c.gamma)

    def test_loss(m) -> dict:
        if not len(test):
            return {}
        terms = evaluate_loss(m, ds.dec_inputs[test], demo_contexts(ctx, test, variant), **weights)
        return {f"test/{k}": v for k, v in terms.items()}

    def eval_fn(m, epoch):
        return {
            **(test_loss(m) if early else {}),  # without early stopping the loop scores the test split itself
            **teacher_forced_metrics(m, ds, ctx, variant, "train", curve_train),
            **teacher_forced_metrics(m, ds, ctx, variant, "test"),
        }

    name = variant if prefix is None else prefix  # "": the run is the variant's own, no prefix

    def log_fn(metrics, step):
        if log is not None:
            log({(f"{name}/{k}" if name else k): v for k, v in metrics.items()}, step)

    final = train_decoder(
        model,
        ds.dec_inputs[fit],
        demo_contexts(ctx, fit, variant),
        ds.dec_inputs[val] if len(val) else None,
        demo_contexts(ctx, val, variant) if len(val) else None,
        t,
        **weights,
        seed=c.seed,
        checkpoint_path=checkpoint,
        log_fn=log_fn,
        eval_fn=eval_fn if curves else None,
        patience=t.patience if early else None,
        heldout="val" if early else "test",
    )
    if early:
        final.update(test_loss(model))  # the kept (best) epoch's test loss, not the last epoch's
        final["train_demos"], final["val_demos"] = len(fit), len(val)
    final["parameters"] = model.num_parameters()
    save_decoder(model.cpu().eval(), model_path)  # saved and evaluated on the CPU, wherever it trained
    return final


def train_variants(
    c: Config,
    ds: ProcessedDataset,
    ctx: Contexts,
    variants: list[str],
    *,
    models_dir: Path,
    checkpoints: Path,
    log: LogFn | None,
    jobs: int | None = None,
    curves: bool = True,
    prefix: str | None = None,
    variant_logs: dict[str, LogFn] | None = None,
) -> dict[str, dict]:
    """Train the variants in parallel processes, one thread each (with two cores, two
    one-thread jobs beat one two-thread job: LSTM steps this small do not scale across
    threads). Each variant's result depends only on the config, not on the scheduling.
    ``variant_logs``: each variant's own log (its child run), its metrics unprefixed."""
    cores = resolve_threads(c.threads)[0]  # the stage's thread budget: its setting, a launcher's or the cores
    jobs = jobs or max(1, min(len(variants), cores))
    threads = max(1, cores // jobs)
    kwargs = [
        dict(
            checkpoint=checkpoints / f"{v}.pt",
            model_path=models_dir / f"{v}.pt",
            log=variant_logs[v] if variant_logs else log,
            threads=threads,
            curves=curves,
            prefix="" if variant_logs else prefix,
        )
        for v in variants
    ]
    if jobs == 1:
        results = [train_variant(c, ds, ctx, v, **kw) for v, kw in zip(variants, kwargs)]
    else:
        results = Parallel(n_jobs=jobs, backend="loky")(
            delayed(train_variant)(c, ds, ctx, v, **kw) for v, kw in zip(variants, kwargs)
        )
    return dict(zip(variants, results))


def test_pair_arrays(ds: ProcessedDataset, ctx: Contexts, seed: int):
    """Test pairs that have demonstrations: their embeddings, expert / nearest-neighbour /
    chance demonstrations (chance: seeded random training demonstrations, drawn pair by pair)."""
    pairs = ctx.pairs
    sel = np.flatnonzero((pairs["split"].to_numpy() == "test") & (pairs["expert_demo_id"].to_numpy() >= 0))
    train_demos = ds.split_index("train")
    chance = train_demos[chance_baseline(len(sel), len(train_demos), seed=seed, pair_major=True)]  # (n, draws)
    return (
        sel,
        ctx.pair_embedding[sel],
        pairs["expert_demo_id"].to_numpy()[sel],
        pairs["nn_demo_id"].to_numpy()[sel],
        chance,
    )


def run_train_decoder(c: Config, run: StageRunContext) -> dict:
    """Train every variant, evaluate; write the models, tables (CSV), figures, metrics and the
    training curves, and record them in the stage's run. Returns the metrics."""
    ds, ctx = ProcessedDataset.load(c.paths.processed), Contexts.load(c.paths.contexts)
    models, reports = output_dirs(c)
    models_dir = models / "decoder"
    variants = list(dict.fromkeys([*c.train_decoder.variants, c.context]))
    # one child run per variant, nested under the stage's run: its curves and final numbers
    children = {v: run.child_run(v, {"variant": v}) for v in variants}
    finals = train_variants(
        c,
        ds,
        ctx,
        variants,
        models_dir=models_dir,
        checkpoints=run.checkpoints,
        log=None,
        variant_logs={v: run.logger(children[v]) for v in variants},
    )
    for v in variants:  # logged here: the variants may train in worker processes, which have no log handler
        log.info(f"[train_decoder] variant {v}: {finals[v]['parameters']:,} parameters")
    generators = {
        v: Generator(load_decoder(models_dir / f"{v}.pt"), v, ds.norm_mean, ds.norm_std, steps=ds.traj25.shape[1])
        for v in variants
    }

    t = c.train_decoder
    tables, figures = {}, {}
    train, test = ds.split_index("train"), ds.split_index("test")
    if "none" in generators:
        tables["table_5_1_2"], samples = hallucination_tables(
            generators["none"], ds.traj25[train], ds.traj25[test], t.n_hallucinated, t.bias, c.seed
        )
        figures["hallucinated"] = plot_hallucinated(samples, reports / "figures" / "decoder" / "hallucinated.png")
    sel, emb, expert, nn, chance = test_pair_arrays(ds, ctx, c.seed)
    if len(sel):
        syn = synthesis_tables(
            generators, c.context, ds.traj25, emb, expert, nn, chance, n_samples=t.n_samples, bias=t.bias, seed=c.seed
        )
        tables.update({k: syn[k] for k in ("table_5_3", "table_5_4", "table_5_5")})
        panels = synthesis_panels(
            generators[c.context], ds, ctx, sel, emb, expert, nn, n_figures=t.n_figures, bias=t.bias, seed=c.seed
        )
        figures["synthesis"] = (
            plot_synthesis(panels, reports / "figures" / "decoder" / "synthesis.png") if panels else None
        )
    for name, table in tables.items():
        _write_csv(table, reports / "tables" / "decoder" / f"{name}.csv")
    metrics = _summary(finals, tables, c.context)
    write_json(reports / "metrics" / "decoder.json", metrics)
    run.log_metrics({k: v for k, v in metrics.items() if not k.startswith("final/")})  # the tables, the objective
    for v in variants:  # each variant's final numbers in its own run
        final = {k: val for k, val in finals[v].items() if isinstance(val, (int, float))}
        run.finish_child(v, {f"final/{k}": val for k, val in final.items()}, {"variant": v})
    keys = [
        "train/loss",
        "val/loss",
        "test/loss",
        "train/nll_trans",
        "train/nll_rot",
        "train/nll_gripper",
        "train/dtw_mt_tf",
        "test/dtw_mt_tf",
    ]
    curves = metric_history(run.run.client, children[c.context], keys)  # the main variant's
    write_json(reports / "plots" / "decoder_curves.json", curves.to_dict(orient="records"))
    for path in [
        *figures.values(),
        *(reports / "tables" / "decoder").glob("*.csv"),
        reports / "metrics" / "decoder.json",
    ]:
        run.log_artifact(path)
    return metrics


def _write_csv(table: pd.DataFrame, path: Path) -> None:
    with atomic_path(path) as tmp:
        table.to_csv(tmp, index=not isinstance(table.index, pd.RangeIndex), float_format="%.4f")


def _summary(finals: dict, tables: dict, main: str) -> dict:
    # "final/" keeps these apart from the per-epoch series of the same names in MLflow
    out = {f"final/{v}/{k}": val for v, f in finals.items() for k, val in f.items() if isinstance(val, (int, float))}
    for name in ("table_5_3", "table_5_4"):
        if name in tables:
            for row in tables[name].itertuples():
                out[f"{name}/{row.model}/dtw_mt"] = row.dtw_mt
                out[f"{name}/{row.model}/accuracy"] = row.accuracy
    if "table_5_5" in tables:
        for row in tables["table_5_5"].itertuples():
            for s in GRIPPER_STATES:
                out[f"table_5_5/{row.model}/{s}"] = getattr(row, s)
    # the sweep objective (src/train_decoder.py): the main variant's validation loss at its kept epoch
    out["val/loss"] = float(finals.get(main, {}).get("val/loss", float("nan")))
    if "table_5_4" in tables:
        t = tables["table_5_4"].set_index("model")
        out["test/dtw_mt"] = float(t.loc[f"rnn_{main}", "dtw_mt"]) if f"rnn_{main}" in t.index else float("nan")
        out["test/accuracy"] = float(t.loc[f"rnn_{main}", "accuracy"]) if f"rnn_{main}" in t.index else float("nan")
    return out
