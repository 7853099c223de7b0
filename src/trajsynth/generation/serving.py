"""`mlflow models serve` on 127.0.0.1 for a test or a benchmark: start, wait until it answers, stop.

The server is MLflow's own (uvicorn) in this environment (``--env-manager local``); it is
started in a process group of its own so that stopping it also stops its workers.
"""

from __future__ import annotations

import json
import os
import signal
import socket
import subprocess
import sys
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@contextmanager
def served(
    model_uri: str,
    tracking_uri: str,
    *,
    port: int | None = None,
    workers: int = 1,
    timeout_s: float = 180,
    log: Path | None = None,
) -> Iterator[str]:
    """Yield the base URL of a server of ``model_uri`` (``models:/trajsynth/3``, ``runs:/...``)."""
    import requests  # lazy: only the serving tests and benchmarks start a server

    port = port or free_port()
    env = {**os.environ, "MLFLOW_TRACKING_URI": tracking_uri, "MLFLOW_REGISTRY_URI": tracking_uri}
    mlflow_cli = Path(sys.executable).parent / "mlflow"
    if log:
        Path(log).parent.mkdir(parents=True, exist_ok=True)  # a fresh clone has no logs/ yet
    out = open(log, "w") if log else subprocess.DEVNULL
    proc = subprocess.Popen(
        [
            str(mlflow_cli),
            "models",
            "serve",
            "-m",
            model_uri,
            "--env-manager",
            "local",
            "-h",
            "127.0.0.1",
            "-p",
            str(port),
            "-w",
            str(workers),
        ],
        env=env,
        stdout=out,
        stderr=subprocess.STDOUT,
        start_new_session=True,
    )
    url = f"http://127.0.0.1:{port}"
    try:
        deadline = time.monotonic() + timeout_s
        while True:
            if proc.poll() is not None:
                raise RuntimeError(f"mlflow models serve exited with {proc.returncode} (log: {log})")
            try:
                if requests.get(f"{url}/ping", timeout=2).status_code == 200:
                    break
            except requests.ConnectionError:
                pass
            if time.monotonic() > deadline:
                raise TimeoutError(f"mlflow models serve did not answer /ping within {timeout_s:.0f} s (log: {log})")
            time.sleep(0.5)
        yield url
    finally:
        try:
            os.killpg(proc.pid, signal.SIGTERM)
            proc.wait(timeout=20)
        except (ProcessLookupError, subprocess.TimeoutExpired):
            try:
                os.killpg(proc.pid, signal.SIGKILL)
            except ProcessLookupError:
                pass
            proc.wait()
        if log:
            out.close()


def serving_example(model_uri: str, tracking_uri: str) -> dict:
    """The request body MLflow stored with the model (``serving_input_example.json``)."""
    import mlflow  # lazy, as requests in served()

    mlflow.set_tracking_uri(tracking_uri)
    mlflow.set_registry_uri(tracking_uri)
    path = mlflow.artifacts.download_artifacts(f"{model_uri.rstrip('/')}/serving_input_example.json")
    return json.loads(Path(path).read_text())
