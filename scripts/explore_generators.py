"""The generator ideas tried on one fold's validation pairs and not kept in the pipeline
(docs/results.md, "Generators against retrieval"). Never reads a test pair.

    python scripts/explore_generators.py [--fold 0]        # after dvc repro pipelines/real/dvc.yaml

Trains the fold's encoder and full decoder as the crossval stage does (about 2 minutes here),
then prints the validation headline metric (dtw_mt_expert; the published DTW-MT in brackets) of:
the pool pick; the full decoder from the pool pick's start
with 30, 100 and 300 candidates selected against the pool; and the pool's own demonstrations
added to the candidates. (The guided decoder, tried here first, is now a row of the pipeline.)
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
from pathlib import Path

import numpy as np
import torch
from hydra import compose, initialize_config_dir

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "src"))

from trajsynth.config import register, validate  # noqa: E402
from trajsynth.data.processed import ProcessedDataset  # noqa: E402
from trajsynth.data.records import GRIPPER, POSE  # noqa: E402
from trajsynth.evaluation import crossval, fold_retrieval, folds, methods  # noqa: E402
from trajsynth.inference.decoding import Decoding, decode  # noqa: E402
from trajsynth.inference.selection import mbr_select  # noqa: E402
from trajsynth.metrics import dtw_mt  # noqa: E402
from trajsynth.workflows.crossval import fold_settings, fold_split  # noqa: E402
from trajsynth.workflows.dtw import DTW_FILE, load_dtw_matrix  # noqa: E402


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--fold", type=int, default=0)
    args = parser.parse_args()
    register()
    with initialize_config_dir(config_dir=str(ROOT / "conf"), version_base="1.3"):
        c = validate(compose(config_name="crossval", overrides=["experiment=real_data", f"evaluate.fold={args.fold}"]))
    torch.set_num_threads(max(1, c.threads))
    ds = ProcessedDataset.load(c.paths.processed)
    dtw15 = load_dtw_matrix(Path(c.paths.dtw) / DTW_FILE, ds.traj15)
    split = fold_split(c, ds, args.fold)
    s = fold_settings(c, ds, args.fold)
    s = dataclasses.replace(s, evaluate=dataclasses.replace(s.evaluate, models=["full"], decodings=[], guided=False))
    fitted = crossval.fit_fold(ds, dtw15, split, s)
    gen = fitted.generators["full"]
    demo_pair, t25 = ds.demos["pair_id"].to_numpy(), ds.traj25
    s = fitted.settings  # with the pool the fold chose on its validation pairs
    _, val_demos = folds.fold_demos(demo_pair, split)
    val = split.val_pairs[np.isin(split.val_pairs, demo_pair[val_demos])]
    experts = t25[folds.optimal_among(dtw15, demo_pair, val, val_demos)]
    r = fold_retrieval.retrieve(
        ds, dtw15, val, fitted.pair_emb, fitted.train_emb, fitted.train_demos, split.train_pairs, s
    )
    pools = [t25[p] for p in r.pool]
    start = methods.start_waypoints("fair", t25[r.pool_mbr])
    bias = fitted.bias["full"]

    def score(answers) -> str:
        head = np.mean([dtw_mt(a, e, weighting="expert") for a, e in zip(answers, experts)])
        return f"{head:.2f} ({np.mean([dtw_mt(a, e) for a, e in zip(answers, experts)]):.2f})"

    print(f"fold {args.fold}: {len(val)} validation pairs, bias {bias}")
    print(f"pool pick (raw_pool_mbr): {score(t25[r.pool_mbr])}")
    for n in (30, 100, 300):
        d = Decoding(f"pool{n}", start="pool", selection="pool", n_candidates=n)
        print(
            f"full decoder, pool start, pool selection of {n}: "
            f"{score(decode(gen, d, fitted.pair_emb[val], start, pools, r.pool_weights, bias=bias, seed=1))}"
        )
    samples = gen.generate(
        fitted.pair_emb[val], start[:, POSE], np.argmax(start[:, GRIPPER], 1), n_samples=30, bias=bias, seed=1
    )
    union = mbr_select([np.concatenate([x, p]) for x, p in zip(samples, pools)], pools, r.pool_weights)
    print(f"30 samples and the pool's demonstrations as candidates: {score(union)}")


if __name__ == "__main__":
    main()
