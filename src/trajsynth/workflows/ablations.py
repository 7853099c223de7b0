"""Stage ablations, one job: a short decoder training with one thing changed, scored like
Table 5-3 (generated from the expert's start pose) and Table 5-4 (from the nearest neighbour's)."""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Callable

from ..config.schema import Config
from ..data.contexts import Contexts
from ..data.processed import ProcessedDataset
from ..evaluation.synthesis import Generator, synthesis_tables
from .decoder import load_model, test_pair_arrays, train_variants


def run_job(c: Config, ds: ProcessedDataset, ctx: Contexts, *, models: Path, checkpoints: Path,
            log: Callable | None = None) -> dict:
    short = dataclasses.replace(c, train_decoder=dataclasses.replace(c.train_decoder, epochs=c.ablations.epochs))
    final = train_variants(short, ds, ctx, [c.context], models_dir=models, checkpoints=checkpoints,
                           log=log, jobs=1, curves=False, prefix="epoch")[c.context]
    metrics = {"epochs": c.ablations.epochs, **{k: v for k, v in final.items() if k.startswith(("train/", "test/"))}}
    sel, emb, expert, nn, chance = test_pair_arrays(ds, ctx, c.seed)
    if len(sel):
        gen = Generator(load_model(models / f"{c.context}.pt"), c.context, ds.norm_mean, ds.norm_std,
                        steps=ds.traj25.shape[1])
        tables = synthesis_tables({c.context: gen}, c.context, ds.traj25, emb, expert, nn, chance,
                                  n_samples=c.ablations.n_samples, bias=c.train_decoder.bias, seed=c.seed)
        row = tables["table_5_3"].iloc[0]
        from_nn = tables["table_5_4"].set_index("model").loc[f"rnn_{c.context}"]
        metrics.update({"test/dtw_mt": row.dtw_mt, "test/accuracy": row.accuracy,
                        "test/dtw_mt_from_nn": from_nn.dtw_mt, "test/accuracy_from_nn": from_nn.accuracy})
    return metrics
