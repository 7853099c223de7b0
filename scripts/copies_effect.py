"""The effect of keeping copies out of each fold's training data on the rows that read no trained
model (docs/evaluation.md, "Copies: before and after"): every fold of the real pipeline, its test pairs
answered from the fold's training demonstrations with and without the copy rule.

    python scripts/copies_effect.py            # after dvc repro pipelines/real/dvc.yaml:dtw_matrix

The pool is the params.yaml pool (pool_pairs, pool_temperature) in both runs, so only the rule
differs; the crossval stage itself chooses the pool per fold.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pandas as pd

from trajsynth.config import load_config
from trajsynth.data.processed import ProcessedDataset
from trajsynth.evaluation import methods
from trajsynth.evaluation.fold_answers import random_replay_rmbr
from trajsynth.evaluation.fold_retrieval import retrieved_pools as pools
from trajsynth.evaluation.folds import experts_with_copy, fold_demos, optimal_among
from trajsynth.evaluation.headline import headline_table
from trajsynth.evaluation.scoring import score_method
from trajsynth.inference import retrieval
from trajsynth.metrics import optimal_demos
from trajsynth.workflows.crossval import fold_settings, fold_split
from trajsynth.workflows.dtw import DTW_FILE, load_dtw_matrix


@dataclasses.dataclass
class _Retrieved:  # what random_replay_rmbr reads of a Retrieval
    random_demos: np.ndarray
    pool_weights: list


def fold_scores(ds, dtw, split, s) -> tuple[pd.DataFrame, int]:
    demo_pair = ds.demos["pair_id"].to_numpy()
    train_demos, _ = fold_demos(demo_pair, split)
    train_pairs = split.train_pairs[np.isin(split.train_pairs, demo_pair[train_demos])]
    test = split.test_pairs[np.isin(split.test_pairs, demo_pair)]
    experts = optimal_demos(dtw, demo_pair, test)
    t25 = ds.traj25
    feats = retrieval.raw_features(ds.pc_grid, ds.bow)
    raw_nn = optimal_among(
        dtw, demo_pair, train_pairs[retrieval.raw_feature_nn(feats[test], feats[train_pairs])], train_demos
    )
    pool, weights, pick = pools(ds, test, train_demos, train_pairs, s)
    rng = np.random.default_rng(s.seed + 7)
    r = _Retrieved(train_demos[rng.integers(0, len(train_demos), size=(len(test), s.control_candidates))], weights)
    answers = {
        "oracle_retrieval": t25[train_demos[methods.oracle(t25[experts], t25[train_demos])]],
        "raw_feature_nn": t25[raw_nn],
        "raw_pool_mbr": t25[pick],
        "random_replay_rmbr": random_replay_rmbr(t25, r, t25[pick][:, 0], [t25[p] for p in pool]),
    }
    scores = pd.concat([score_method(a, t25[experts], test, m, "fair") for m, a in answers.items()])
    labels = split.copy_labels if split.copy_labels is not None else fold_split.labels
    return scores.assign(fold=split.fold), experts_with_copy(labels, experts, train_demos)


def main() -> None:
    c = load_config("crossval", ["experiment=real_data"])
    ds = ProcessedDataset.load(c.paths.processed)
    dtw = load_dtw_matrix(Path(c.paths.dtw) / DTW_FILE, ds.traj15)
    tables = {}
    for rule in ("without", "with"):
        frames, copied = [], []
        for fold in range(c.evaluate.n_folds):
            split = fold_split(c, ds, fold)
            fold_split.labels = split.copy_labels  # the copy sets, to count copies where the rule is off
            if rule == "without":
                split = dataclasses.replace(split, copy_labels=None)
            scores, n = fold_scores(ds, dtw, split, fold_settings(c, ds, fold))
            frames.append(scores)
            copied.append(n)
        print(f"{rule} the rule: test experts with a copy in their fold's training demonstrations, per fold: {copied}")
        t = headline_table(pd.concat(frames), n_resamples=c.evaluate.bootstrap_resamples, seed=c.seed)
        tables[rule] = t
    out = pd.concat(tables, names=["copy rule"]).reset_index(level=0)
    out["cell"] = [f"{m:.2f} [{lo:.2f}, {hi:.2f}]" for m, lo, hi in zip(out["mean"], out.ci_low, out.ci_high)]
    wide = out[out.metric.isin(["dtw_mt_expert", "dtw_mt", "success"])].pivot_table(
        index="method", columns=["metric", "copy rule"], values="cell", aggfunc="first"
    )
    print(wide.to_markdown() if hasattr(wide, "to_markdown") else wide.to_string())


if __name__ == "__main__":
    main()
