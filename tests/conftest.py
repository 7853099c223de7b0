"""Fixtures: the real config, composed and shrunk; a temporary copy of the project; the tiny
pipeline run once per session. The plain helpers they use are in tests/helpers/project.py.

Like lightning-hydra-template: compose the project's own config once, then shrink it (tiny
data, few steps, one thread, every path and the tracking store in a temp folder).
"""

from __future__ import annotations

import os
from pathlib import Path

# Under xdist each worker is one job of a launcher: its share of the cores, set before torch loads
# (the project's own rule, trajsynth.stage.resolve_threads), so the workers never oversubscribe.
if os.environ.get("PYTEST_XDIST_WORKER_COUNT"):
    _share = max(1, len(os.sched_getaffinity(0)) // int(os.environ["PYTEST_XDIST_WORKER_COUNT"]))
    os.environ.setdefault("OMP_NUM_THREADS", str(_share))

import pytest  # noqa: E402

from .helpers.project import clone, compose_config, make_project_copy, run_in, seed_store, tiny_overrides

# Session fixtures that run the tiny project's `dvc repro`: built once per worker process that asks
PIPELINE_FIXTURES = {"prepared_project", "tiny_pipeline"}


def pytest_collection_modifyitems(config, items):
    """Under xdist (addopts -n auto --dist loadgroup), every test that needs the tiny project's
    pipeline goes to one worker: the fixture's minutes are spent once, and the other worker
    runs the rest meanwhile."""
    for item in items:
        if PIPELINE_FIXTURES & set(getattr(item, "fixturenames", ())):
            item.add_marker(pytest.mark.xdist_group("tiny_project"))


@pytest.fixture
def tiny_cfg(tmp_path, store_template):
    """compose(stage, *extra) -> the real config of ``stage``, shrunk, rooted in tmp_path."""
    seed_store(tmp_path, store_template)
    return lambda stage, *extra: compose_config(stage, tiny_overrides(tmp_path) + list(extra))


@pytest.fixture
def project(tmp_path, store_template):
    root = make_project_copy(tmp_path / "project")
    seed_store(root, store_template)
    return root


@pytest.fixture(scope="session")
def store_template(tmp_path_factory) -> Path:
    """An empty MLflow SQLite store made once: a fresh store's schema migrations take ~10 s,
    so every test copies this file instead of creating its own."""
    from trajsynth.tracking.store import default_uri, ensure_schema

    folder = tmp_path_factory.mktemp("store")
    ensure_schema(default_uri(folder))
    return folder / "mlflow.db"


@pytest.fixture(scope="session")
def prepared_project(tmp_path_factory, store_template) -> Path:
    """A tiny project copy where `dvc repro export_contexts` has run (data, encoder, contexts).
    Tests take a copy of it with :func:`clone`, so the first four stages run once per session."""
    root = make_project_copy(tmp_path_factory.mktemp("prepared") / "project")
    seed_store(root, store_template)
    proc = run_in(root, "dvc", "repro", "export_contexts", timeout=900)
    (root / "repro.log").write_text(proc.stdout + proc.stderr)
    return root


@pytest.fixture
def prepared(prepared_project, tmp_path) -> Path:
    return clone(prepared_project, tmp_path / "project")


@pytest.fixture(scope="session")
def tiny_pipeline(prepared_project, tmp_path_factory) -> Path:
    """The whole pipeline, every stage, by `dvc repro` in a temp copy (tiny profile)."""
    root = clone(prepared_project, tmp_path_factory.mktemp("pipeline") / "project")
    proc = run_in(root, "dvc", "repro", timeout=1200)
    (root / "repro.log").write_text((root / "repro.log").read_text() + proc.stdout + proc.stderr)
    return root


@pytest.fixture
def one_thread():
    """Exact reproducibility on CPU needs a fixed thread count, and tiny models only lose time to
    threads on a shared machine."""
    import torch

    before = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(before)
