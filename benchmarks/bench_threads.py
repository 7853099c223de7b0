"""The thread trap: a training step alone and beside one other busy process, per thread setting.

    python benchmarks/bench_threads.py [--seconds 8]

For each workload (the DME encoder's training step at the thesis's sizes, batch 256 against
~1000 demonstrations; the decoder's, batch 20 x 25 waypoints) and each thread setting, a fresh
process times steps for ``--seconds``: once on an idle machine and once while this benchmark
keeps one other process busy (a pure-Python loop, like any other job sharing the machine).
Settings: ``default`` is what a stage runs with when params.yaml says ``threads: 0``
(:func:`trajsynth.runtime.resolve_threads` for one job: its thread count and OpenMP wait policy);
``all-cores-spin`` is the old default, every core with OpenMP's spinning wait. Prints ms per
step alone and beside the busy process, and their ratio, the contention ratio (issue 23's
aim: <= 2x for the default); asserts nothing. Run it on an otherwise idle machine.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time

SETTINGS = ("default", "all-cores-spin", "one-thread")


def worker(workload: str, seconds: float) -> float:
    """ms per step of ``workload`` in this process (threads set by the parent's environment)."""
    import numpy as np
    import torch

    torch.set_num_threads(int(os.environ["OMP_NUM_THREADS"]))
    torch.manual_seed(0)
    rng = np.random.default_rng(0)
    if workload == "encoder":
        from trajsynth.models.encoder import DMEEncoder, DMEEncoderConfig

        sizes = dict(h_pc=150, h_lang=175, h_pair=100, h_traj1=100, h_traj2=75, embed_dim=25, activation="relu")
        model = DMEEncoder(DMEEncoderConfig(pc_dim=2000, lang_dim=600, traj_dim=150, **sizes))
        pc, bow = (torch.as_tensor(rng.random((200, d), dtype=np.float32)) for d in (2000, 600))
        traj = torch.as_tensor(rng.normal(size=(1000, 150)).astype(np.float32))
        optimizer = torch.optim.Adam(model.parameters(), fused=True)

        def step() -> None:
            scores = model.embed_pairs(pc, bow) @ model.embed_trajs(traj).T  # (200, 1000)
            loss = torch.relu(1 + scores - scores.diagonal()[:, None]).mean()  # a hinge over every demo
            optimizer.zero_grad(set_to_none=True)
            loss.backward()
            optimizer.step()
    else:
        from trajsynth.config import load_config
        from trajsynth.models.decoder import TrajectoryDecoder, context_dim_for, decoder_config, split_teacher_forcing

        c = load_config("train_decoder")
        model = TrajectoryDecoder(decoder_config(c, context_dim_for("full", c.encoder.embed_dim)))
        optimizer = torch.optim.Adam(model.parameters())
        x = torch.as_tensor(rng.normal(size=(20, 25, 10)).astype(np.float32))
        x[..., :3] = torch.eye(3)[torch.as_tensor(rng.integers(0, 3, size=(20, 25)))]
        ctx = torch.as_tensor(rng.normal(size=(20, 32)).astype(np.float32))

        def step() -> None:
            inputs, targets = split_teacher_forcing(x)
            _, terms = model(inputs, ctx, targets)
            optimizer.zero_grad(set_to_none=True)
            terms["loss"].backward()
            optimizer.step()

    for _ in range(3):
        step()
    n, start = 0, time.perf_counter()
    while time.perf_counter() - start < seconds:
        step()
        n += 1
    return (time.perf_counter() - start) / n * 1000


def environment(setting: str) -> dict[str, str]:
    from trajsynth.runtime import resolve_threads

    env = {k: v for k, v in os.environ.items() if k not in ("OMP_NUM_THREADS", "OMP_WAIT_POLICY")}
    cores = os.cpu_count() or 1
    if setting == "default":
        threads, wait = resolve_threads(0, jobs=1)
    elif setting == "all-cores-spin":
        threads, wait = cores, None
    else:
        threads, wait = 1, None
    env["OMP_NUM_THREADS"] = str(threads)
    if wait:
        env["OMP_WAIT_POLICY"] = wait
    return env


def timed(workload: str, setting: str, seconds: float) -> float:
    out = subprocess.run(
        [sys.executable, __file__, "--worker", workload, "--seconds", str(seconds)],
        env=environment(setting),
        capture_output=True,
        text=True,
        check=True,
    )
    return json.loads(out.stdout.strip().splitlines()[-1])["ms"]


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--seconds", type=float, default=8.0)
    parser.add_argument("--worker", choices=("encoder", "decoder"))
    args = parser.parse_args()
    if args.worker:
        print(json.dumps({"ms": worker(args.worker, args.seconds)}))
        return
    from trajsynth.runtime import resolve_threads

    threads, wait = resolve_threads(0, jobs=1)
    print(f"{os.cpu_count()} cores; threads: 0 resolves to {threads} thread(s), OpenMP wait policy {wait or 'default'}")
    print(f"{'workload':8s} {'setting':15s} {'alone ms':>9s} {'busy ms':>9s} {'ratio':>6s}")
    for workload in ("encoder", "decoder"):
        for setting in SETTINGS:
            alone = timed(workload, setting, args.seconds)
            busy = subprocess.Popen([sys.executable, "-c", "while True: pass"])
            try:
                time.sleep(0.5)
                shared = timed(workload, setting, args.seconds)
            finally:
                busy.kill()
                busy.wait()
            print(f"{workload:8s} {setting:15s} {alone:9.2f} {shared:9.2f} {shared / alone:5.2f}x", flush=True)


if __name__ == "__main__":
    main()
