"""How the flow generator's size and conditioning strength were chosen (params.yaml evaluate.flow):
one fold's validation pairs only, never a test pair.

    python scripts/explore_flow.py [--fold 0] [--hidden 512] [--iterations 3000] [--feature-scale 0.43]
        [--sample-steps 16 8 4]   # Euler steps tried on the one trained flow (decoding speed)

Takes the fold's split and the pool it chooses on its validation pairs as the crossval stage does
(no encoder: the flow reads raw features), trains the flow on the fold's training demonstrations
(about 2 minutes at width 512 here) and prints, on the validation pairs, the headline metric
(dtw_mt_expert), the published DTW-MT, success and the interaction errors of ``raw_pool_mbr``,
the control (100 random training demonstrations replayed from the pool pick's start, selected by
the pool) and both flow rows at each noise scale of the grid. The values in params.yaml's
comments were printed by this script (before it used the library's training loop) on fold 0 and 2.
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
from trajsynth.evaluation import fold_retrieval, folds, methods  # noqa: E402
from trajsynth.evaluation.scoring import score_method  # noqa: E402
from trajsynth.inference import retrieval  # noqa: E402
from trajsynth.inference.flow import DECODINGS, flow_answers  # noqa: E402
from trajsynth.inference.selection import mbr_select  # noqa: E402
from trajsynth.training.flow_training import fit_flow  # noqa: E402
from trajsynth.workflows.crossval import fold_settings, fold_split  # noqa: E402
from trajsynth.workflows.dtw import DTW_FILE, load_dtw_matrix  # noqa: E402

METRICS = ("dtw_mt_expert", "dtw_mt", "success", "interaction_translation_cm", "interaction_rotation_deg")


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--fold", type=int, default=0)
    parser.add_argument("--hidden", type=int)
    parser.add_argument("--iterations", type=int)
    parser.add_argument("--feature-scale", type=float)
    parser.add_argument("--sample-steps", type=int, nargs="+", help="Euler steps tried on the trained flow")
    args = parser.parse_args()
    torch.set_num_threads(1)
    register()
    with initialize_config_dir(config_dir=str(ROOT / "conf"), version_base="1.3"):
        c = validate(compose(config_name="crossval", overrides=["experiment=real_data", f"evaluate.fold={args.fold}"]))
    ds = ProcessedDataset.load(c.paths.processed)
    dtw15 = load_dtw_matrix(Path(c.paths.dtw) / DTW_FILE, ds.traj15)
    split = fold_split(c, ds, args.fold)
    s = fold_settings(c, ds, args.fold)
    f = c.evaluate.flow
    changes = {"hidden": args.hidden, "iterations": args.iterations, "feature_scale": args.feature_scale}
    f = dataclasses.replace(f, **{k: v for k, v in changes.items() if v is not None})
    demo_pair, t25 = ds.demos["pair_id"].to_numpy(), ds.traj25
    train_demos, val_demos = folds.fold_demos(demo_pair, split)
    val = split.val_pairs[np.isin(split.val_pairs, demo_pair[val_demos])]
    expert_demos = folds.optimal_among(dtw15, demo_pair, val, val_demos)
    experts = t25[expert_demos]
    s, _ = fold_retrieval.choose_pool(ds, val, expert_demos, train_demos, split.train_pairs, s)
    train_pairs = split.train_pairs[np.isin(split.train_pairs, demo_pair[train_demos])]
    pool, weights, pick = fold_retrieval.retrieved_pools(ds, val, train_demos, train_pairs, s)
    pools = [t25[p] for p in pool]

    def show(name, trajs):
        m = score_method(trajs, experts, val, name, "fair").groupby("metric")["value"].mean()
        print(f"{name:>24}: " + "  ".join(f"{k} {m[k]:.3g}" for k in METRICS), flush=True)

    e = s.evaluate
    print(f"fold {args.fold}: {len(val)} validation pairs, pool {e.pool_pairs} pairs / {e.pool_temperature:g}; {f}")
    show("raw_pool_mbr", t25[pick])
    rng = np.random.default_rng(s.seed + 7)
    replays = [
        methods.replay(
            t25[train_demos[rng.integers(0, len(train_demos), s.control_candidates)]],
            np.repeat(t25[pick][i : i + 1, 0], s.control_candidates, axis=0),
        )
        for i in range(len(val))
    ]
    show("random_replay_rmbr", mbr_select(replays, pools, weights))
    feats = retrieval.raw_features(ds.pc_grid, ds.bow)
    gen = fit_flow(t25[train_demos], feats[demo_pair[train_demos]], feats[train_pairs], f, seed=s.seed, device=s.device)
    for steps in args.sample_steps or [f.sample_steps]:
        g = dataclasses.replace(gen, sample_steps=steps)
        for noise in f.noise_grid:
            for j, name in enumerate(DECODINGS):
                a = flow_answers(g, name, feats[val], pools, weights, f, noise_scale=noise, seed=s.seed + j)
                show(f"{name} {steps} steps noise {noise:g}", a)


if __name__ == "__main__":
    main()
