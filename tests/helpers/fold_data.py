"""A fabricated processed dataset and fold settings small enough to train a fold in a second."""

from __future__ import annotations

import numpy as np
import pandas as pd

from tests.helpers.params import decoder_config, encoder_config, fold_settings
from tests.helpers.training import LOSS_WEIGHTS, decoder_training, encoder_training
from trajsynth.data.processed import ProcessedDataset
from trajsynth.inference.decoding import Decoding


def line(start, end, T=25, gripper=0, quat=(0, 0, 0, 1.0)):
    """(T, 10) straight line from ``start`` to ``end`` at one orientation and gripper status."""
    t = np.zeros((T, 10))
    t[:, gripper] = 1
    t[:, 3:6] = np.linspace(start, end, T)
    t[:, 6:] = quat
    return t


def tiny_dataset(seed=0, n_pairs=16, per_pair=3):
    """A fabricated processed dataset: each pair's demonstrations are noisy copies of a line
    whose direction its point-cloud grid and words encode."""
    rng = np.random.default_rng(seed)
    P, D = n_pairs, n_pairs * per_pair
    kind = np.arange(P) % 4
    pc = np.eye(4)[kind].repeat(3, axis=1) + 0.05 * rng.random((P, 12))
    bow = np.eye(4)[kind] + np.eye(P, 4, k=0) * 0  # words name the kind
    pair_of = np.repeat(np.arange(P), per_pair)

    def demo(k, T):
        d = np.zeros(3)
        d[k % 3] = 0.2 * (1 if k < 3 else -1)
        t = line(d + rng.normal(0, 0.01, 3), rng.normal(0, 0.01, 3), T=T, gripper=k % 3)
        return t

    t25 = np.stack([demo(kind[p], 25) for p in pair_of])
    t15 = (
        t25[:, ::2][:, :15]
        if t25.shape[1] >= 29
        else np.stack([t[np.linspace(0, 24, 15).round().astype(int)] for t in t25])
    )
    from trajsynth.data.preprocess import decoder_inputs

    inputs, mean, std = decoder_inputs(t25, np.arange(D))
    pairs = pd.DataFrame(
        {
            "object_id": [f"o{p}" for p in range(P)],
            "part_id": "",
            "step": 0,
            "instruction": "",
            "family": "",
            "split": "train",
        }
    )
    demos = pd.DataFrame(
        {
            "uuid": [f"d{i}" for i in range(D)],
            "pair_id": pair_of,
            "object_id": pairs.object_id[pair_of].to_numpy(),
            "user": "",
            "family": "",
            "split": "train",
            "n_raw": -1,
        }
    )
    return ProcessedDataset(
        pairs=pairs,
        demos=demos,
        pc_grid=pc.astype(np.float32),
        bow=bow.astype(np.float32),
        traj15=t15,
        traj25=t25,
        dec_inputs=inputs,
        norm_mean=mean,
        norm_std=std,
        meta={},
    )


def tiny_settings(ds):
    return fold_settings(
        nets=dict(
            encoder=encoder_config(
                pc_dim=ds.pc_grid.shape[1],
                lang_dim=ds.bow.shape[1],
                h_pc=8,
                h_lang=8,
                h_pair=8,
                h_traj1=8,
                h_traj2=8,
                embed_dim=4,
            ),
            encoder_training=encoder_training(iterations=10, batch_size=8, eval_every=5, t_s=5.0, t_d=8.0),
            decoder=decoder_config(hidden_size=8, num_layers=1, n_mix_trans=2, n_mix_rot=2),
            decoder_training=decoder_training(epochs=3, batch_size=8),
            loss_weights=tuple(LOSS_WEIGHTS.values()),
        ),
        models=["none", "full"],
        patience=2,
        bias_grid=[0.0, 1.0],
        n_samples=2,
        k=3,
        chance_draws=2,
        pool_pairs=2,
        decodings=[
            Decoding("mbr", start="nn", selection="self", n_candidates=3),
            Decoding("rstart_rmbr", start="pool", selection="pool", n_candidates=3),
        ],
        guided=True,
        seed=0,
    )
