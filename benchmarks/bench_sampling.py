"""Sampling speed of the decoder: 1,000 trajectories of 25 waypoints, batched, at the defaults.

    python benchmarks/bench_sampling.py [--threads 1]

Prints the time for unbiased (b = 0), biased (b = 2) and greedy (b = inf) sampling; asserts
nothing (the target, under 2 s on the project's 2-core machine, is read off the output).
"""

import argparse
import math
import time

import numpy as np
import torch

from trajsynth.config import load_config
from trajsynth.models.decoder import TrajectoryDecoder, context_dim_for, decoder_config
from trajsynth.models.sampling import sample_trajectories


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--threads", type=int, default=1)
    parser.add_argument("-n", type=int, default=1000)
    args = parser.parse_args()
    torch.set_num_threads(args.threads)
    torch.manual_seed(0)
    c = load_config("train_decoder")  # params.yaml's decoder: the thesis's 2 x 256 LSTM, 5 + 5 mixtures
    model = TrajectoryDecoder(decoder_config(c, context_dim_for("full", c.encoder.embed_dim))).eval()
    context = np.random.default_rng(0).normal(size=(args.n, 32)).astype(np.float32)
    pose = np.tile([0.0, -0.2, 0.0, 0.0, 0.0, 0.0, 1.0], (args.n, 1))
    kwargs = dict(context=context, start_pose=pose, first_gripper=0, norm_mean=np.zeros(7), norm_std=np.ones(7))
    sample_trajectories(model, 10, 25, **{**kwargs, "context": context[:10], "start_pose": pose[:10]})  # warm-up
    print(f"{model.num_parameters():,} parameters, {args.threads} thread(s), {args.n} trajectories x 25 waypoints")
    for bias in (0.0, 2.0, math.inf):
        start = time.perf_counter()
        out = sample_trajectories(model, args.n, 25, bias=bias, seed=1, **kwargs)
        seconds = time.perf_counter() - start
        assert out["trajectories"].shape == (args.n, 25, 10)
        print(f"bias {bias:>4}: {seconds:.2f} s ({args.n / seconds:,.0f} trajectories/s)")


if __name__ == "__main__":
    main()
