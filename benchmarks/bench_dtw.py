"""Benchmark DTW-MT: the plain Python loop against the compiled kernel, and how the matrix scales.

    .venv/bin/python benchmarks/bench_dtw.py [--quick]

Uses the real export (traj_data_1225.npy, 1225 x 15 waypoints) when ../shared is there, else
random trajectories of the same shape. Prints one table; asserts nothing about time (the
machine is shared, so other processes may be using the cores: the load average is printed).
"""

from __future__ import annotations

import argparse
import os
import time

import numba
import numpy as np
from scipy.spatial.transform import Rotation, Slerp

from trajsynth.metrics import dtw_mt, dtw_mt_matrix, dtw_mt_reference
from trajsynth.paths import DME_EXPORT_DIR


def load_trajectories(rng: np.random.Generator) -> tuple[np.ndarray, str]:
    path = DME_EXPORT_DIR / "traj_data_1225.npy"
    if path.exists():
        return np.load(path).reshape(-1, 15, 10), f"real export ({path.name})"
    trajs = np.zeros((1225, 15, 10))
    grip = rng.integers(0, 3, (1225, 1))  # gripper constant along most real trajectories
    trajs[np.arange(1225)[:, None], np.arange(15)[None, :], np.broadcast_to(grip, (1225, 15))] = 1.0
    trajs[..., 3:6] = np.cumsum(rng.normal(scale=0.02, size=(1225, 15, 3)), axis=1)
    trajs[..., 6:10] = Rotation.random(1225 * 15, rng=rng).as_quat().reshape(1225, 15, 4)
    return trajs, "synthetic random trajectories (real export not found)"


def resample(trajs: np.ndarray, n: int) -> np.ndarray:
    """Each trajectory at n waypoints: linear positions, slerp rotations, gripper of the nearest."""
    src = np.linspace(0.0, 1.0, trajs.shape[1])
    dst = np.linspace(0.0, 1.0, n)
    out = np.zeros((len(trajs), n, 10))
    nearest = np.rint(dst * (trajs.shape[1] - 1)).astype(int)
    for k, traj in enumerate(trajs):
        out[k, :, :3] = traj[nearest, :3]
        for c in range(3, 6):
            out[k, :, c] = np.interp(dst, src, traj[:, c])
        out[k, :, 6:10] = Slerp(src, Rotation.from_quat(traj[:, 6:10]))(dst).as_quat()
    return out


def more_demonstrations(trajs: np.ndarray, factor: int, rng: np.random.Generator) -> np.ndarray:
    """``factor`` copies, each but the first with positions moved by ~5 mm noise (distinct pairs)."""
    copies = [trajs] + [trajs.copy() for _ in range(factor - 1)]
    for copy in copies[1:]:
        copy[..., 3:6] += rng.normal(scale=0.005, size=copy[..., 3:6].shape)
    return np.concatenate(copies)


def time_reference(trajs: np.ndarray, n_pairs: int, rng: np.random.Generator) -> float:
    """Seconds per pair of the plain Python double loop."""
    idx = rng.integers(0, len(trajs), (n_pairs, 2))
    start = time.perf_counter()
    for i, j in idx:
        dtw_mt_reference(trajs[i], trajs[j])
    return (time.perf_counter() - start) / n_pairs


def time_matrix(trajs: np.ndarray) -> tuple[float, int]:
    """Seconds for the symmetric matrix, and its number of pairs."""
    start = time.perf_counter()
    dtw_mt_matrix(trajs, progress=False)
    return time.perf_counter() - start, len(trajs) * (len(trajs) - 1) // 2


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="fewer reference pairs, no 4x / 100-waypoint full runs")
    args = parser.parse_args()
    rng = np.random.default_rng(0)
    trajs, source = load_trajectories(rng)

    print(f"data: {source}, {trajs.shape[0]} trajectories x {trajs.shape[1]} waypoints")
    start = time.perf_counter()
    dtw_mt_matrix(trajs[:3], progress=False)  # compile (or load the numba cache)
    dtw_mt(trajs[0], trajs[1])
    print(f"JIT warm-up (compile or cache load): {time.perf_counter() - start:.2f} s")
    print(f"cores: {os.cpu_count()}, numba threads: {numba.get_num_threads()}, "
          f"threading layer: {numba.threading_layer()}, load average before: {os.getloadavg()[0]:.2f}")  # fmt: skip

    rows = []  # (case, trajectories, waypoints, pairs, seconds, reference seconds per pair)

    ref_15 = time_reference(trajs, 60 if args.quick else 300, rng)
    n_single = 2000
    idx = rng.integers(0, len(trajs), (n_single, 2))
    start = time.perf_counter()
    for i, j in idx:
        dtw_mt(trajs[i], trajs[j])
    single = (time.perf_counter() - start) / n_single
    rows.append(("plain Python loop (reference)", "-", 15, 1, ref_15, ref_15))
    rows.append(("dtw_mt, one call per pair", "-", 15, 1, single, ref_15))

    seconds, pairs = time_matrix(trajs)
    rows.append(("matrix, all demonstrations", len(trajs), 15, pairs, seconds, ref_15))
    for factor in (2,) if args.quick else (2, 4):
        seconds, pairs = time_matrix(more_demonstrations(trajs, factor, rng))
        rows.append((f"matrix, {factor}x demonstrations", factor * len(trajs), 15, pairs, seconds, ref_15))

    trajs_25 = resample(trajs, 25)
    ref_25 = time_reference(trajs_25, 20 if args.quick else 60, rng)
    subset_25 = trajs_25 if not args.quick else trajs_25[:400]
    seconds, pairs = time_matrix(subset_25)
    rows.append(("matrix, 25 waypoints", len(subset_25), 25, pairs, seconds, ref_25))

    trajs_100 = resample(trajs, 100)
    ref_100 = time_reference(trajs_100, 3 if args.quick else 10, rng)
    subset_100 = trajs_100[: 150 if args.quick else 400]
    seconds, pairs = time_matrix(subset_100)
    rows.append(("matrix, 100 waypoints", len(subset_100), 100, pairs, seconds, ref_100))

    print()
    header = (
        f"{'case':34s} {'trajs':>6s} {'wp':>4s} {'pairs':>10s} {'seconds':>9s} {'pairs/s':>11s} {'us/pair':>9s}"
        f" {'x loop':>8s}"
    )
    print(header)
    print("-" * len(header))
    for case, n_trajs, waypoints, pairs, seconds, ref in rows:
        per_pair = seconds / pairs
        print(
            f"{case:34s} {n_trajs!s:>6s} {waypoints:>4d} {pairs:>10,d} {seconds:>9.3f} "
            f"{1 / per_pair:>11,.0f} {per_pair * 1e6:>9.2f} {ref / per_pair:>8,.0f}"
        )
    full = rows[2]
    print()
    print(f"full matrix of {full[1]} demonstrations ({full[3]:,} pairs): {full[4]:.2f} s, "
          f"{full[3] / full[4]:,.0f} pairs/s, {ref_15 / (full[4] / full[3]):,.0f}x faster per pair than the loop "
          f"({ref_15 * 1e3:.2f} ms per pair)")  # fmt: skip
    n100 = len(trajs)
    projected = rows[-1][4] / rows[-1][3] * n100 * (n100 - 1) / 2
    print(f"projected full matrix of {n100} trajectories at 100 waypoints: {projected:.0f} s")

    if not args.quick:
        clean = dtw_mt_matrix(trajs, progress=False)
        public = dtw_mt_matrix(trajs, variant="public", progress=False)
        upper = np.triu_indices(len(trajs), 1)
        c, p = clean[upper], public[upper]
        differ = ~np.isclose(c, p, rtol=1e-12, atol=0.0)
        ratio = np.divide(p, c, out=np.ones_like(p), where=c > 0)
        print(
            f"public variant vs clean on these pairs: {differ.mean():.1%} differ, at most {ratio.max() - 1:.0%} "
            f"higher, accuracy(<10) {np.mean(c < 10):.3f} clean vs {np.mean(p < 10):.3f} public"
        )
    print(f"load average after: {os.getloadavg()[0]:.2f}")


if __name__ == "__main__":
    main()
