"""Throughput and latency of the served model: `mlflow models serve` on 127.0.0.1, 200 requests,
8 at a time (each the model's stored input example: one point cloud and instruction, default
decoding, ``--n-samples`` trajectories per request).

    python benchmarks/bench_serving.py                       # the newest version of `trajsynth`
    python benchmarks/bench_serving.py --model models:/trajsynth/3 --requests 200 --concurrency 8

Prints requests per second, p50 / p99 latency and the error count (which must be 0), and the
issue-23 ratio: the throughput at ``--concurrency`` against the ideal ``cores / latency`` of one
request alone (``--alone`` requests sent one after another first; aim >= 80%). Each worker gets
``cores / workers`` threads (``OMP_NUM_THREADS``, unless set). Asserts nothing: the machine is
shared (the load average is printed).
"""

from __future__ import annotations

import argparse
import os
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np
import requests

from trajsynth.generation.serving import served, serving_example
from trajsynth.tracking.store import default_uri

ROOT = Path(__file__).resolve().parents[1]


def newest(name: str, uri: str) -> str:
    import mlflow

    client = mlflow.MlflowClient(uri, uri)
    versions = client.search_model_versions(f"name='{name}'")
    if not versions:
        raise SystemExit(f"no version of {name!r} in {uri}: run `dvc repro` (stage package) first")
    return f"models:/{name}/{max(int(v.version) for v in versions)}"


def main() -> None:
    p = argparse.ArgumentParser()
    p.add_argument("--model", default=None)
    p.add_argument("--tracking-uri", default=os.environ.get("MLFLOW_TRACKING_URI") or default_uri(ROOT))
    p.add_argument("--requests", type=int, default=200)
    p.add_argument("--concurrency", type=int, default=8)
    p.add_argument("--n-samples", type=int, default=1)
    p.add_argument("--workers", type=int, default=1)
    p.add_argument("--alone", type=int, default=20, help="requests sent one at a time first (latency alone)")
    a = p.parse_args()
    cores = len(os.sched_getaffinity(0))
    os.environ.setdefault("OMP_NUM_THREADS", str(max(1, cores // a.workers)))  # the workers never oversubscribe
    model = a.model or newest("trajsynth", a.tracking_uri)
    body = serving_example(model, a.tracking_uri)
    body["params"] = {**body.get("params", {}), "n_samples": a.n_samples}
    with served(model, a.tracking_uri, workers=a.workers, log=ROOT / "logs" / "bench_serving.log") as url:
        session = requests.Session()
        warm = session.post(f"{url}/invocations", json=body, timeout=300)  # loads the model, compiles DTW-MT
        warm.raise_for_status()

        def one(_):
            t = time.perf_counter()
            r = requests.post(f"{url}/invocations", json=body, timeout=300)
            ok = r.status_code == 200 and len(r.json()["predictions"]) == a.n_samples
            return time.perf_counter() - t, ok

        alone = np.array([one(i)[0] for i in range(a.alone)]) * 1000  # one request at a time
        start = time.perf_counter()
        with ThreadPoolExecutor(a.concurrency) as pool:
            results = list(pool.map(one, range(a.requests)))
        wall = time.perf_counter() - start
    lat = np.array([r[0] for r in results]) * 1000
    errors = sum(not r[1] for r in results)
    print(
        f"model {model}, {a.requests} requests, {a.concurrency} at a time, {a.n_samples} trajectory each, "
        f"{a.workers} worker(s) of {os.environ['OMP_NUM_THREADS']} thread(s), "
        f"load average {os.getloadavg()[0]:.2f}, {cores} cores"
    )
    print(
        f"throughput {a.requests / wall:.2f} requests/s; latency p50 {np.percentile(lat, 50):.0f} ms, "
        f"p99 {np.percentile(lat, 99):.0f} ms; errors {errors}"
    )
    if a.alone:
        ideal = cores / (np.median(alone) / 1000)
        print(
            f"one request alone: p50 {np.median(alone):.0f} ms, so cores / latency = {ideal:.2f} requests/s; "
            f"the throughput is {100 * a.requests / wall / ideal:.0f}% of it (aim >= 80%)"
        )


if __name__ == "__main__":
    main()
