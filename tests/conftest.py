"""Fixtures: the real config, composed and shrunk; a temporary copy of the project; the tiny
pipeline run once per session. The plain helpers they use are in tests/helpers/project.py.

Like lightning-hydra-template: compose the project's own config once, then shrink it (tiny
data, few steps, one thread, every path and the tracking store in a temp folder).
"""

from __future__ import annotations

import fcntl
import os
import shutil
import subprocess
from pathlib import Path

# Under xdist each worker is one job of a launcher: its share of the cores, set before torch loads
# (the project's own rule, trajsynth.runtime.resolve_threads), so the workers never oversubscribe.
if os.environ.get("PYTEST_XDIST_WORKER_COUNT"):
    _share = max(1, len(os.sched_getaffinity(0)) // int(os.environ["PYTEST_XDIST_WORKER_COUNT"]))
    os.environ.setdefault("OMP_NUM_THREADS", str(_share))
    # numba's parallel kernels (the DTW-MT matrix) take their own count, all cores by default:
    # two workers' threads on two cores made a 9 s recomputation take 46 s
    os.environ.setdefault("NUMBA_NUM_THREADS", str(_share))

import pytest  # noqa: E402

from .helpers.markers import integration_command  # noqa: E402
from .helpers.project import clone, compose_config, make_project_copy, run_in, seed_store, tiny_overrides

# The session fixture that runs the tiny project's whole `dvc repro`: built by the one worker that runs its tests
PIPELINE_FIXTURES = {"tiny_pipeline"}
# The fixtures of a tiny project copy (`dvc repro` of some or all stages in it): their tests are
# integration tests (pyproject.toml's marker; `python -m pytest -m "not integration"` leaves them out).
INTEGRATION_FIXTURES = {"project", "prepared_project", "tiny_pipeline"}


@pytest.hookimpl(tryfirst=True)  # before `-m` deselects by the markers
def pytest_collection_modifyitems(config, items):
    """Under xdist (addopts -n auto --dist loadgroup), every test that needs the tiny project's
    whole pipeline goes to one worker: the fixture's minutes are spent once, and the other worker
    runs the rest meanwhile. (The tests that need only `prepared_project` run on either worker:
    that fixture is built once for all of them, see there.) Every test of a tiny project's
    fixtures (also through another fixture) is marked integration."""
    for item in items:
        fixtures = set(getattr(item, "fixturenames", ()))
        if PIPELINE_FIXTURES & fixtures:
            item.add_marker(pytest.mark.xdist_group("tiny_project"))
        if INTEGRATION_FIXTURES & fixtures:
            item.add_marker(pytest.mark.integration)


@pytest.hookimpl(wrapper=True)
def pytest_runtest_protocol(item, nextitem):
    """A test not marked integration fails, naming what it started, when it (its fixtures
    included) starts a stage script, dvc, a server, a notebook kernel or Chromium
    (tests/helpers/markers.py has the rule): so `-m "not integration"` stays the fast unit layer."""
    if item.get_closest_marker("integration"):
        return (yield)
    start = subprocess.Popen.__init__

    def guarded(self, args, *rest, **kwargs):
        found = integration_command(args, shell=kwargs.get("shell", False))
        if found:
            pytest.fail(
                f"{item.nodeid} starts {found} in a new process: mark it integration "
                "(@pytest.mark.integration, or pytestmark in its module)",
                pytrace=False,
            )
        start(self, args, *rest, **kwargs)

    subprocess.Popen.__init__ = guarded
    try:
        return (yield)
    finally:
        subprocess.Popen.__init__ = start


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
def prepared_project(tmp_path_factory, store_template, worker_id) -> Path:
    """A tiny project copy where `dvc repro export_contexts` has run (data, encoder, contexts).
    Tests only read it and take copies of it with :func:`clone`, so the first four stages run once
    per session. Under xdist the first worker to ask builds it in the session's shared temp folder
    while holding a lock; the others wait on the lock and take the same copy (pytest-xdist's recipe
    for a session fixture shared by workers), so its tests can run on every worker."""
    if worker_id == "master":  # no xdist: this process is the whole session
        return _build_prepared(tmp_path_factory.mktemp("prepared") / "project", store_template)
    shared = tmp_path_factory.getbasetemp().parent / "prepared"
    shared.mkdir(exist_ok=True)
    with open(shared / "lock", "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)  # released when the file closes, also if this worker dies
        if not (shared / "built").exists():
            shutil.rmtree(shared / "project", ignore_errors=True)  # a try that failed on another worker
            _build_prepared(shared / "project", store_template)
            (shared / "built").touch()
    return shared / "project"


def _build_prepared(root: Path, store_template: Path) -> Path:
    make_project_copy(root)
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
