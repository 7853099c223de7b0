"""Stage ablations, one job: a short decoder training with one thing changed.

Choices are made on validation: each job carves validation pairs (by object) out of the
training pairs, trains on the rest, and scores its generator on the validation pairs and, once,
on the test pairs (marked test/ in the table), both ways: from the expert's start pose (the
thesis protocol, Table 5-3) and from the nearest neighbour's (Table 5-4). The first gripper
status is always the retrieved one. The validation pairs' nearest neighbours are retrieved
among the remaining training demonstrations with the pipeline's encoder.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
import pandas as pd

from ..config.schema import Config
from ..data.contexts import Contexts
from ..data.groups import validation_split
from ..data.processed import ProcessedDataset
from ..evaluation.synthesis import score_generator
from ..inference.generator import Generator
from ..inference.retrieval import neighbours
from ..models.decoder import load_decoder
from ..models.encoder import load_encoder
from ..stage import output_dirs
from .decoder import test_pair_arrays, train_variants
from .encoder import embed

if TYPE_CHECKING:
    from ..stage import StageRunContext


def with_validation(ds: ProcessedDataset, val_pairs: np.ndarray) -> ProcessedDataset:
    """A copy of ``ds`` whose pairs ``val_pairs`` (and their demonstrations) are in split "val"."""
    pairs = ds.pairs.copy()
    pairs.loc[pairs.index[val_pairs], "split"] = "val"
    demos = ds.demos.assign(split=pairs["split"].to_numpy()[ds.demos["pair_id"].to_numpy()])
    return dataclasses.replace(ds, pairs=pairs, demos=demos)


def run_ablations(c: Config, run: StageRunContext) -> dict:
    """One job of the sweep: train, score on validation and test, record the scores in the job's
    run; returns them."""
    ds, ctx = ProcessedDataset.load(c.paths.processed), Contexts.load(c.paths.contexts)
    models = output_dirs(c)[0]
    train_pairs = ds.split_index("train", of="pairs")
    groups = pd.factorize(ds.pairs["object_id"])[0]
    _, val_pairs = validation_split(train_pairs, groups, c.evaluate.val_fraction, c.seed)
    fit = with_validation(ds, val_pairs)
    # a fixed short training: each job's validation pairs score it, so none is spent on early stopping
    short = dataclasses.replace(
        c, train_decoder=dataclasses.replace(c.train_decoder, epochs=c.ablations.epochs, patience=0)
    )
    final = train_variants(
        short,
        fit,
        ctx,
        [c.context],
        models_dir=models,
        checkpoints=run.checkpoints,
        log=run.logger(),
        jobs=1,
        curves=False,
        prefix="epoch",
    )[c.context]
    metrics = {
        "epochs": c.ablations.epochs,
        **{f"test/{k.split('/', 1)[1]}": v for k, v in final.items() if k.startswith("test/")},
        **{k: v for k, v in final.items() if k.startswith("train/")},
    }
    gen = Generator(
        load_decoder(models / f"{c.context}.pt"), c.context, ds.norm_mean, ds.norm_std, steps=ds.traj25.shape[1]
    )
    kw = dict(n_samples=c.ablations.n_samples, bias=c.train_decoder.bias, seed=c.seed)
    # validation: experts are the pairs' optimal demonstrations, neighbours come from the fit demos only
    expert_all = ctx.pairs["expert_demo_id"].to_numpy()
    val = val_pairs[expert_all[val_pairs] >= 0]
    if len(val):
        pair_emb, demo_emb = embed(load_encoder(Path(c.paths.models) / "encoder" / "encoder.pt"), ds)
        fit_demos = fit.split_index("train")
        nn_val = fit_demos[neighbours(pair_emb[val], demo_emb[fit_demos], 1)[:, 0]]
        metrics.update(
            {
                f"val/{k}": v
                for k, v in score_generator(
                    gen, ds.traj25, ctx.pair_embedding[val], expert_all[val], nn_val, **kw
                ).items()
            }
        )
    sel, emb, expert, nn, _ = test_pair_arrays(ds, ctx, c.seed)
    if len(sel):
        metrics.update({f"test/{k}": v for k, v in score_generator(gen, ds.traj25, emb, expert, nn, **kw).items()})
    run.log_metrics(metrics)
    return metrics
