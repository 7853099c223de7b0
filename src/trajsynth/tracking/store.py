"""Where runs are recorded: the tracking URI, the embedded SQLite store, server checks.

The default store is a SQLite file at the repository root. It is created once, under a
file lock (several processes creating a brand-new store at once leave it broken), and put
in WAL mode with a long busy timeout so that the parallel jobs of a sweep can all write.
"""

from __future__ import annotations

import os
import sqlite3
import time
import urllib.error
import urllib.request
from pathlib import Path

from filelock import FileLock

from ..errors import TrackingError

BUSY_TIMEOUT_S = 120  # parallel sweep jobs wait for each other's writes this long


def default_uri(root: str | Path) -> str:
    return f"sqlite:///{Path(root).resolve() / 'mlflow.db'}?timeout={BUSY_TIMEOUT_S}"


def resolve_uri(configured: str | None, root: str | Path) -> str:
    """tracking.uri if set, else MLFLOW_TRACKING_URI, else the embedded store under ``root``."""
    return configured or os.environ.get("MLFLOW_TRACKING_URI") or default_uri(root)


def sqlite_path(uri: str) -> Path | None:
    if not uri.startswith("sqlite:///"):
        return None
    return Path(uri[len("sqlite:///") :].split("?", 1)[0])


def check_server(uri: str, timeout_s: float) -> None:
    """Fail fast, naming the URI, when an HTTP tracking server does not answer."""
    if not uri.startswith(("http://", "https://")):
        return
    url = uri.rstrip("/") + "/health"
    start = time.monotonic()
    try:
        with urllib.request.urlopen(url, timeout=timeout_s) as response:
            if response.status != 200:
                raise TrackingError(f"tracking server {uri} answered {response.status} on /health")
    except (urllib.error.URLError, OSError, ValueError) as e:
        reason = getattr(e, "reason", e)
        raise TrackingError(
            f"tracking server {uri} did not answer within {time.monotonic() - start:.1f}s ({reason}); "
            "start it, unset MLFLOW_TRACKING_URI, or set tracking.fallback_local=true"
        ) from None


def open_store(uri: str, experiment: str, artifact_root: Path):
    """A client on ``uri`` and the id of ``experiment`` (created if new).

    For the embedded SQLite store, the schema and the experiment are created under a file
    lock: several processes creating a brand-new store at once would leave it broken, and
    several creating one experiment name at once could put runs into the Default one.
    """
    # lazy: a stage imports this module at start-up; MLflow loads once its config is checked
    from mlflow.tracking import MlflowClient

    path = sqlite_path(uri)
    if path is None:
        client = MlflowClient(uri)
        return client, _experiment_id(client, experiment, None)

    path.parent.mkdir(parents=True, exist_ok=True)
    with FileLock(str(path) + ".lock", timeout=BUSY_TIMEOUT_S):
        client = ensure_schema(uri)
        return client, _experiment_id(client, experiment, artifact_root)


def ensure_schema(uri: str):
    """Create (or migrate) the SQLite store's tables and switch it to WAL; returns a client.

    Call under the store's file lock. WAL lets readers work beside the one writer, and the
    busy timeout in the URI makes parallel writers wait instead of failing with "locked".
    """
    # lazy: a stage imports this module at start-up; MLflow loads once its config is checked
    from mlflow.tracking import MlflowClient

    path = sqlite_path(uri)
    fresh = path is not None and not path.exists()
    client = MlflowClient(uri)
    client.search_experiments(max_results=1)  # runs the schema migrations when needed
    if fresh:
        with sqlite3.connect(path, timeout=BUSY_TIMEOUT_S) as con:
            con.execute("PRAGMA journal_mode=WAL")
    return client


# The MLflow UI opens an experiment on the page its kind names: without this tag MLflow 3 guesses
# and may open a GenAI experiment's "traces" page; this one holds model-training runs.
EXPERIMENT_KIND = {"mlflow.experimentKind": "custom_model_development"}


def _experiment_id(client, name: str, artifact_root: Path | None) -> str:
    exp = client.get_experiment_by_name(name)
    if exp is None:
        location = (artifact_root / name).resolve().as_uri() if artifact_root is not None else None
        return client.create_experiment(name, artifact_location=location, tags=EXPERIMENT_KIND)
    for key, value in EXPERIMENT_KIND.items():  # a store made before the tag
        if exp.tags.get(key) != value:
            client.set_experiment_tag(exp.experiment_id, key, value)
    return exp.experiment_id
