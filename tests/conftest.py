"""Fixtures: the real config, composed and shrunk; a temporary copy of the project; the tiny
pipeline run once per session. The plain helpers they use are in tests/helpers/project.py.

Like lightning-hydra-template: compose the project's own config once, then shrink it (tiny
data, few steps, one thread, every path and the tracking store in a temp folder).
"""

from __future__ import annotations

from pathlib import Path

import pytest

from .helpers.project import clone, compose_config, make_project_copy, run_in, seed_store, tiny_overrides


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
