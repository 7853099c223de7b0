"""Time to answer one pair with each decoding of params.yaml (evaluate.decodings) and each row
of the whole-trajectory flow (evaluate.flow), on one thread.

    python benchmarks/bench_generation.py [--pairs 50] [--pool 25]

One pair at a time, as a user would ask: draw the decoding's candidates from a decoder of the
thesis's size (2 x 256 LSTM, 5 + 5 mixtures), then select (MBR among the samples, or against
a retrieved pool of ``--pool`` trajectories: about the pool size of the real export, 5 pairs
of about 5 demonstrations). The flow: a network of params.yaml's size, its sample_steps Euler
steps, its candidates selected the same ways. The deployed generator and decoding (package) is marked.
Prints the median and 95th percentile per pair; the aim is at most 50 ms.
Asserts nothing (the machine is shared: the load average is printed).
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import time
from pathlib import Path

import numba
import numpy as np
import torch
import yaml

from trajsynth.config import load_config
from trajsynth.inference.decoding import Decoding, decode
from trajsynth.inference.flow import DECODINGS as FLOW_DECODINGS
from trajsynth.inference.flow import flow_answers
from trajsynth.inference.generator import Generator
from trajsynth.models.decoder import TrajectoryDecoder, context_dim_for, decoder_config
from trajsynth.training.flow_training import fit_flow
from trajsynth.workflows.package import headline_row

ROOT = Path(__file__).resolve().parents[1]


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--pairs", type=int, default=50)
    parser.add_argument("--pool", type=int, default=25)
    args = parser.parse_args()
    torch.set_num_threads(1)
    numba.set_num_threads(1)
    torch.manual_seed(0)
    params = yaml.safe_load((ROOT / "params.yaml").read_text())
    evaluate = params["evaluate"]
    decodings = [Decoding("samples (thesis)", "nn", "none", n_candidates=evaluate["n_samples"])]
    decodings += [Decoding(**d) for d in evaluate["decodings"]]
    emb_dim = 25
    model = TrajectoryDecoder(decoder_config(load_config("train_decoder"), context_dim_for("full", emb_dim))).eval()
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
    deployed_row = headline_row(load_config("package"))  # what the package answers with by default
    for d in decodings:
        times = []
        for k in range(args.pairs):
            t0 = time.perf_counter()
            out = decode(gen, d, emb, start, list(pool), weights, bias=1.0, seed=k)
            times.append(time.perf_counter() - t0)
        deployed = deployed_row == f"rnn_mdn_full_{d.name}"
        _print(
            f"{d.name} (start {d.start}, selection {d.selection}, {d.n_candidates:>3} samples)", times, out, deployed
        )
    # timing only: the weights do not change the time
    f = dataclasses.replace(load_config("train_flow").evaluate.flow, iterations=1)
    feats = rng.random((8, 1250))  # 8 pairs of raw features (grid + bag of words)
    flow = fit_flow(pool[0], feats[np.arange(args.pool) % 8], feats, f, seed=0, device="cpu")
    for name in FLOW_DECODINGS:
        times = []
        n, selection = (f.mbr_candidates, "self") if name == "flow_mbr" else (f.rmbr_candidates, "pool")
        deployed = deployed_row == name
        for k in range(args.pairs):
            t0 = time.perf_counter()
            out = flow_answers(flow, name, feats[:1], list(pool), weights, f, noise_scale=0.5, seed=k)
            times.append(time.perf_counter() - t0)
        label = f"{name} ({f.hidden} x {f.blocks} blocks, {f.sample_steps} steps, {n:>3} samples)"
        _print(label, times, out, deployed)


def _print(label: str, times: list[float], out: np.ndarray, deployed: bool) -> None:
    ms = 1000 * np.array(times)
    mark = "  <- deployed (package)" if deployed else ""
    print(
        f"{label:>62}: median {np.median(ms):6.1f} ms, p95 {np.percentile(ms, 95):6.1f} ms per pair"
        f" -> {out.shape}{mark}"
    )


if __name__ == "__main__":
    main()
