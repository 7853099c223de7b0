"""A run that is killed or resumed says exactly what happened: a resumed run logs no step a second
time (the steps between its last checkpoint and the kill are repeated, not re-logged), SIGTERM at
the worst moment still ends every run it opened KILLED, and a registered model version carries
its tags from the moment it exists. In-process, on a copy of the session's empty store."""

from __future__ import annotations

import os
import pickle
import signal
from types import SimpleNamespace

import mlflow
import pandas as pd
import pytest
from mlflow.tracking import MlflowClient

from trajsynth.config import validate
from trajsynth.runtime import Terminated, on_sigterm, restore_sigterm, sigterm_held
from trajsynth.stage import StageRunContext
from trajsynth.tracking.run import StageRun, logged_steps
from trajsynth.workflows import package

from .helpers.project import seed_store


@pytest.fixture
def sigterm_routed():
    """SIGTERM routed to Terminated in this process, as run_stage routes it; put back afterwards."""
    previous = on_sigterm()
    yield
    restore_sigterm(previous)


@pytest.fixture
def mlflow_globals():
    """log_and_register sets MLflow's global URIs (and MLFLOW_TRACKING_URI); put them back."""
    from mlflow.tracking._model_registry import utils as registry
    from mlflow.tracking._tracking_service import utils

    saved = utils._tracking_uri, registry._registry_uri, os.environ.pop("MLFLOW_TRACKING_URI", None)
    yield
    utils._tracking_uri, registry._registry_uri = saved[:2]
    os.environ.pop("MLFLOW_TRACKING_URI", None)
    if saved[2] is not None:
        os.environ["MLFLOW_TRACKING_URI"] = saved[2]


def steps(client, run_id: str, key: str) -> list[tuple[int, float]]:
    """A metric's history as logged: (step, value) in logging order, duplicates kept."""
    points = sorted(client.get_metric_history(run_id, key), key=lambda m: (m.timestamp, m.step))
    return [(m.step, m.value) for m in points]


def open_stage(tiny_cfg) -> StageRunContext:
    """The decoder stage's run opened as run_stage opens it (resumable: a second open resumes it)."""
    raw = tiny_cfg("train_decoder")
    c = validate(raw)
    ctx = StageRunContext(c, raw, c.tracking.uri, [], resumable=True)
    ctx.open()
    return ctx


# --------------------------------------------------------------------------- no point twice after a resume


def test_a_resumed_run_does_not_log_the_steps_it_logged_before_the_kill(tmp_path, store_template):
    """The killed process logged steps 0, 10, 20 (the last checkpoint was at 10) and a final value;
    the resumed one repeats 10 and 20 and goes on to 40: each step is in the history once."""
    seed_store(tmp_path, store_template)
    client = MlflowClient(f"sqlite:///{tmp_path}/mlflow.db")
    exp = client.create_experiment("trajsynth")
    first = StageRun.start(client, exp, name="train_encoder", tags={})
    for step in (0, 10, 20):
        first.log_metrics({"test/loss": 1.0 / (step + 1)}, step=step)
    first.log_metrics({"seconds": 3.0})  # no step: 0
    resumed = StageRun.start(client, exp, name="train_encoder", tags={}, resume_run_id=first.run_id)
    assert resumed.run_id == first.run_id and resumed.logged == {"test/loss": 20, "seconds": 0}
    for step in (10, 20, 30, 40):
        resumed.log_metrics({"test/loss": 1.0 / (step + 1), "test/sat": 0.5}, step=step)
    resumed.log_metrics({"seconds": 4.0})
    assert steps(client, first.run_id, "test/loss") == [(s, 1.0 / (s + 1)) for s in (0, 10, 20, 30, 40)]
    assert [s for s, _ in steps(client, first.run_id, "test/sat")] == [10, 20, 30, 40]  # a new key: all of it
    assert steps(client, first.run_id, "seconds") == [(0, 3.0)]
    assert logged_steps(client, first.run_id) == {"test/loss": 40, "test/sat": 40, "seconds": 0}


def test_a_resumed_stage_and_its_children_log_no_step_twice_from_worker_processes(tiny_cfg):
    """The decoder's variants log into child runs from worker processes (a pickled logger): a
    resumed stage carries on in the same run and children, and neither gets an epoch twice."""
    ctx = open_stage(tiny_cfg)
    child = ctx.child_run("full", {"variant": "full"})
    log = pickle.loads(pickle.dumps(ctx.logger(child)))
    for epoch in (1, 2, 3):  # epoch 3 logged, its checkpoint never written: killed in between
        log({"test/loss": float(epoch)}, step=epoch)
        ctx.log_metrics({"lr": 0.1 * epoch}, step=epoch)

    again = open_stage(tiny_cfg)  # the next process
    assert again.run_id == ctx.run_id and again.child_run("full", {"variant": "full"}) == child
    log = pickle.loads(pickle.dumps(again.logger(child)))
    for epoch in (3, 4, 5):  # resumed after epoch 2's checkpoint
        log({"test/loss": float(epoch)}, step=epoch)
        again.log_metrics({"lr": 0.1 * epoch}, step=epoch)
    again.finish_child("full", {"final/loss": 5.0}, {"variant": "full"})
    again.close("FINISHED")
    client = again.run.client
    assert steps(client, child, "test/loss") == [(e, float(e)) for e in (1, 2, 3, 4, 5)]
    assert steps(client, ctx.run_id, "lr") == [(e, 0.1 * e) for e in (1, 2, 3, 4, 5)]
    assert client.get_run(child).info.status == "FINISHED"


# --------------------------------------------------------------------------- SIGTERM at the worst moment


def test_sigterm_held_raises_after_the_block_or_not_at_all(sigterm_routed):
    came = []
    with pytest.raises(Terminated):
        with sigterm_held():
            os.kill(os.getpid(), signal.SIGTERM)
            came.append("block finished")  # not cut short
    assert came == ["block finished"]
    with sigterm_held(replay=False):  # the block ends the run itself: the signal is dropped
        os.kill(os.getpid(), signal.SIGTERM)
    assert signal.getsignal(signal.SIGTERM) is not signal.SIG_IGN  # the routing is back


def test_sigterm_right_after_a_child_run_is_created_still_ends_it_killed(tiny_cfg, sigterm_routed, monkeypatch):
    """SIGTERM arrives the moment the store has created the child, before the stage has noted it:
    the stage still knows the child, and ends it KILLED with itself."""
    ctx = open_stage(tiny_cfg)
    client = ctx.run.client
    create = client.create_run

    def create_then_sigterm(*args, **kwargs):
        run = create(*args, **kwargs)
        os.kill(os.getpid(), signal.SIGTERM)
        return run

    monkeypatch.setattr(client, "create_run", create_then_sigterm)
    with pytest.raises(Terminated):
        ctx.child_run("full", {"variant": "full"})
    ctx.close("KILLED")  # what run_stage does on Terminated
    children = client.search_runs([ctx.run.experiment_id], f"tags.mlflow.parentRunId = '{ctx.run_id}'")
    assert [r.info.status for r in children] == ["KILLED"]
    assert client.get_run(ctx.run_id).info.status == "KILLED"


# --------------------------------------------------------------------------- the registry


def test_a_model_version_is_registered_with_its_tags_so_a_kill_after_it_leaves_none_untagged(
    tmp_path, store_template, mlflow_globals, monkeypatch
):
    """The package stage killed the moment after the version is created (before the registered
    model's own tag and description, and the alias): the version already says what it is."""
    seed_store(tmp_path, store_template)
    uri = f"sqlite:///{tmp_path}/mlflow.db"
    client = MlflowClient(uri, uri)
    exp = client.create_experiment("trajsynth")
    run_id = client.create_run(exp).info.run_id
    bundle = tmp_path / "bundle"
    bundle.mkdir()
    (bundle / "MODEL_CARD.md").write_text("# card\n")

    def log_model(registered_model_name=None, **kwargs):  # a logged model without the bundle's weight
        model = MlflowClient(uri).create_logged_model(exp, name=kwargs["name"], source_run_id=run_id)
        info = SimpleNamespace(model_uri=f"models:/{model.model_id}", model_id=model.model_id)
        if registered_model_name:  # as mlflow's log_model registers: a version with no tags of its own
            info.registered_model_version = mlflow.register_model(info.model_uri, registered_model_name).version
        return info

    def killed(*args, **kwargs):
        raise Terminated()

    monkeypatch.setattr(mlflow.pyfunc, "log_model", log_model)
    monkeypatch.setattr(MlflowClient, "set_registered_model_tag", killed)
    tags = {"data_source": "synthetic", "git_commit": "abc", "profile": "tiny", "dvc_experiment": ""}
    with pytest.raises(Terminated):
        package.log_and_register(
            bundle, pd.DataFrame(), uri=uri, run_id=run_id, name="trajsynth", tags=tags, description="the card"
        )
    (version,) = client.search_model_versions("name = 'trajsynth'")
    assert version.tags == tags and version.description == "the card" and version.run_id == run_id
