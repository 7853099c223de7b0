"""The decoder's training step against bare LSTM layers of the same size on the same batch.

    python benchmarks/bench_decoder_step.py [--threads 1] [--rounds 5]

The step is the training loop's own (``training.decoder_training._train_epoch``: forward, the
loss of Equation 3-15, the finite check, backward, clipping, Adam) at params.yaml's sizes (batch
20, 25 waypoints, the full context). The bare layers are two ``nn.LSTM`` of the same widths
(10 + 32 -> 256, 10 + 256 -> 256) on the same inputs, forward and backward only: what the step
would cost if the mixture head, the loss and the optimiser were free. Prints both per-step
times (median over the rounds, each round an epoch of 30 batches), their ratio (the aim:
<= 1.2) and where the rest goes; asserts nothing.
"""

import argparse
import statistics
import time

import numpy as np
import torch

from trajsynth.config import load_config
from trajsynth.models.decoder import TrajectoryDecoder, context_dim_for, decoder_config
from trajsynth.training.decoder_training import _train_epoch

BATCHES = 30  # per timed epoch


def sequences(n: int, steps: int, rng: np.random.Generator) -> torch.Tensor:
    """(n, steps, 10) decoder inputs: a one-hot gripper and z-normalised offsets."""
    x = rng.normal(size=(n, steps, 10)).astype(np.float32)
    x[..., :3] = np.eye(3, dtype=np.float32)[rng.integers(0, 3, size=(n, steps))]
    return torch.as_tensor(x)


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--threads", type=int, default=1)
    parser.add_argument("--rounds", type=int, default=5)
    args = parser.parse_args()
    torch.set_num_threads(args.threads)
    c = load_config("train_decoder")
    torch.manual_seed(0)
    model = TrajectoryDecoder(decoder_config(c, context_dim_for("full", c.encoder.embed_dim)))
    t = c.train_decoder
    bs, steps = t.batch_size, c.preprocess.decoder_waypoints
    rng = np.random.default_rng(0)
    x = sequences(bs * BATCHES, steps, rng)
    ctx = torch.as_tensor(rng.normal(size=(len(x), model.config.context_dim)).astype(np.float32))
    optimizer = torch.optim.Adam(model.parameters(), lr=t.lr)
    run = dict(batch_size=bs, alpha=c.alpha, beta=c.beta, gamma=c.gamma, clip=t.clip, seed=c.seed)

    H, inputs = c.decoder.hidden_size, model.config.input_dim
    bare = [
        torch.nn.LSTM(inputs + model.config.context_dim, H, batch_first=True),
        torch.nn.LSTM(inputs + H, H, batch_first=True),
    ]

    def bare_epoch() -> None:
        for start in range(0, len(x), bs):
            xb = x[start : start + bs, :-1]  # (B, T-1, 10): the teacher-forced inputs
            cb = ctx[start : start + bs, None, :].expand(-1, xb.shape[1], -1)
            h1, _ = bare[0](torch.cat([xb, cb], dim=-1))  # (B, T-1, H)
            h2, _ = bare[1](torch.cat([xb, h1], dim=-1))
            (h1.sum() + h2.sum()).backward()

    def step_epoch(epoch: int) -> None:
        _train_epoch(model, optimizer, x, ctx, epoch, run)

    step_epoch(0), bare_epoch()  # warm-up
    step_ms, bare_ms = [], []
    for r in range(args.rounds):  # interleaved, so a busy moment costs both alike
        start = time.perf_counter()
        step_epoch(r + 1)
        step_ms.append((time.perf_counter() - start) / BATCHES * 1000)
        start = time.perf_counter()
        bare_epoch()
        bare_ms.append((time.perf_counter() - start) / BATCHES * 1000)
    step, lstm = statistics.median(step_ms), statistics.median(bare_ms)
    print(
        f"{model.num_parameters():,} parameters, batch {bs}, {steps} waypoints, {args.threads} thread(s), "
        f"median of {args.rounds} rounds of {BATCHES} batches"
    )
    print(f"training step: {step:.1f} ms   bare LSTM layers (forward + backward): {lstm:.1f} ms")
    print(f"step ratio: {step / lstm:.2f}x (aim <= 1.2x); head, loss, clipping and Adam: {step - lstm:.1f} ms")


if __name__ == "__main__":
    main()
