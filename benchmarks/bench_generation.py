"""Time to answer one pair with each decoding of params.yaml (evaluate.decodings), on one thread.

    python benchmarks/bench_generation.py [--pairs 50] [--pool 25]

One pair at a time, as a user would ask: draw the decoding's candidates from a decoder of the
thesis's size (2 x 256 LSTM, 5 + 5 mixtures), then select (MBR among the samples, or against
a retrieved pool of ``--pool`` trajectories: about the pool size of the real export, 5 pairs
of about 5 demonstrations). Prints the median and 95th percentile per pair; the aim is at most
50 ms. Asserts nothing (the machine is shared: the load average is printed).
"""

from __future__ import annotations

import argparse
import os
import time
from pathlib import Path

import numba
import numpy as np
import torch
import yaml

from trajsynth.config import load_config
from trajsynth.evaluation.decoding import Decoding, decode
from trajsynth.evaluation.synthesis import Generator
from trajsynth.models.decoder import TrajectoryDecoder
from trajsynth.workflows.decoder import decoder_config

ROOT = Path(__file__).resolve().parents[1]


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--pairs", type=int, default=50)
    parser.add_argument("--pool", type=int, default=25)
    args = parser.parse_args()
    torch.set_num_threads(1)
    numba.set_num_threads(1)
    torch.manual_seed(0)
    evaluate = yaml.safe_load((ROOT / "params.yaml").read_text())["evaluate"]
    decodings = [Decoding(name="samples (thesis)", n_candidates=evaluate["n_samples"])]
    decodings += [Decoding(**d) for d in evaluate["decodings"]]
    emb_dim = 25
    model = TrajectoryDecoder(decoder_config(load_config("train_decoder"), "full", emb_dim)).eval()
    gen = Generator(model, "full", norm_mean=np.zeros(7), norm_std=np.full(7, 0.05))
    rng = np.random.default_rng(0)
    emb = rng.normal(size=(1, emb_dim)).astype(np.float32)
    start = np.zeros((1, 10))
    start[0, 0] = 1.0
    start[0, 3:] = [0.0, -0.2, 0.1, 0.0, 0.0, 0.0, 1.0]
    pool = gen.generate(emb, start[:, 3:], [0], n_samples=args.pool, bias=0.0, seed=99)  # (1, R, 25, 10)
    weights = [np.full(args.pool, 1.0 / args.pool)]
    decode(gen, decodings[-1], emb, start, list(pool), weights, bias=0.0, seed=0)  # warm-up: compile the kernel
    load = os.getloadavg()[0]
    print(
        f"{model.num_parameters():,} parameters, 1 thread, {args.pairs} pairs one at a time, "
        f"pool of {args.pool}, load average {load:.2f}"
    )
    for d in decodings:
        times = []
        for k in range(args.pairs):
            t0 = time.perf_counter()
            out = decode(gen, d, emb, start, list(pool), weights, bias=1.0, seed=k)
            times.append(time.perf_counter() - t0)
        ms = 1000 * np.array(times)
        print(
            f"{d.name:>18} (start {d.start}, selection {d.selection}, {d.n_candidates:>3} samples): "
            f"median {np.median(ms):6.1f} ms, p95 {np.percentile(ms, 95):6.1f} ms per pair -> {out.shape}"
        )


if __name__ == "__main__":
    main()
