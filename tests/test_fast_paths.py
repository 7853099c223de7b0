"""What issue 23's speed-ups must keep true: early stopping chooses on validation only and keeps
its best epoch; the thread setting never oversubscribes the cores."""

from __future__ import annotations

import os

import numpy as np
import pytest
import torch

from trajsynth.config import validate
from trajsynth.runtime import resolve_threads

from .helpers.project import compose_config, tiny_overrides


@pytest.fixture
def tiny_data(prepared):
    """(config, dataset, contexts) of the prepared tiny project (contexts exported)."""
    from trajsynth.data.contexts import Contexts
    from trajsynth.data.processed import ProcessedDataset

    def load(*extra):
        c = validate(compose_config("train_decoder", tiny_overrides(prepared) + list(extra)))
        return c, ProcessedDataset.load(c.paths.processed), Contexts.load(c.paths.contexts)

    return load


def test_early_stopping_holds_out_validation_groups_and_keeps_the_best_epoch(tiny_data, tmp_path, one_thread):
    from trajsynth.models.decoder import load_decoder
    from trajsynth.training.decoder_training import evaluate_loss
    from trajsynth.training.teacher_forcing import demo_contexts
    from trajsynth.workflows.decoder import train_variant, validation_demos

    c, ds, ctx = tiny_data("train_decoder.epochs=6", "train_decoder.patience=2", "train_decoder.val_fraction=0.3")
    logged: list[tuple[int, dict]] = []
    final = train_variant(
        c, ds, ctx, "full", checkpoint=tmp_path / "ck.pt", model_path=tmp_path / "full.pt",
        log=lambda m, step: logged.append((step, m)), threads=1,
    )  # fmt: skip
    fit, val = validation_demos(c, ds)
    train, test = ds.split_index("train"), ds.split_index("test")
    # the validation demonstrations are training demonstrations, whole objects, never test ones
    assert sorted(np.concatenate([fit, val])) == sorted(train) and len(val) > 0 and len(fit) > 0
    objects = ds.pairs["object_id"].to_numpy()[ds.demos["pair_id"].to_numpy()]
    assert not set(objects[fit]) & set(objects[val])
    assert not set(val) & set(test)
    assert (final["train_demos"], final["val_demos"]) == (len(fit), len(val))
    # training stopped on the validation loss and kept the epoch where it was lowest
    val_losses = {step: m["full/val/loss"] for step, m in logged if "full/val/loss" in m}
    assert final["epochs_run"] == len(val_losses) <= 6
    assert final["best_epoch"] == min(val_losses, key=val_losses.get)
    assert final["epochs_run"] == 6 or final["epochs_run"] - final["best_epoch"] == 2
    # the saved model is the kept epoch's: its losses are the ones reported
    model = load_decoder(tmp_path / "full.pt")
    weights = dict(alpha=c.alpha, beta=c.beta, gamma=c.gamma)
    on_val = evaluate_loss(model, ds.dec_inputs[val], demo_contexts(ctx, val, "full"), **weights)
    on_test = evaluate_loss(model, ds.dec_inputs[test], demo_contexts(ctx, test, "full"), **weights)
    assert on_val["loss"] == pytest.approx(val_losses[final["best_epoch"]], rel=1e-5)
    assert on_test["loss"] == pytest.approx(final["test/loss"], rel=1e-5)
    # the test loss is logged as a curve every epoch, and nothing chose on it
    assert all("full/test/loss" in m for _, m in logged)


def test_without_patience_every_epoch_trains_on_the_whole_training_split(tiny_data, tmp_path, one_thread):
    from trajsynth.workflows.decoder import train_variant

    c, ds, ctx = tiny_data("train_decoder.epochs=2", "train_decoder.patience=0")
    logged: list[dict] = []
    final = train_variant(
        c, ds, ctx, "none", checkpoint=tmp_path / "ck.pt", model_path=tmp_path / "none.pt",
        log=lambda m, step: logged.append(m), threads=1, curves=False,
    )  # fmt: skip
    assert len(logged) == 2 and "best_epoch" not in final and "train_demos" not in final
    assert all("none/test/loss" in m and "none/val/loss" not in m for m in logged)


@pytest.mark.parametrize(
    "threads, env, jobs, expected",
    [
        (3, {}, 1, (3, "PASSIVE")),  # as given
        (1, {}, 4, (1, None)),  # one thread never waits on another
        (0, {"OMP_NUM_THREADS": "1"}, 1, (1, None)),  # a launcher's one thread per job is kept
        (0, {}, 1, ("cores", "PASSIVE")),
        (0, {}, 2, ("cores/2", "PASSIVE")),
        (0, {}, 1000, (1, None)),  # more jobs than cores: one thread each, never zero
        (2, {"OMP_WAIT_POLICY": "ACTIVE"}, 1, (2, None)),  # the user's own policy is left alone
    ],
)
def test_auto_threads_divide_the_cores_among_the_jobs_and_wait_passively(monkeypatch, threads, env, jobs, expected):
    from trajsynth.runtime import available_cores

    monkeypatch.delenv("OMP_NUM_THREADS", raising=False)
    monkeypatch.delenv("OMP_WAIT_POLICY", raising=False)
    for k, v in env.items():
        monkeypatch.setenv(k, v)
    cores = available_cores()
    n, wait = expected
    n = {"cores": cores, "cores/2": max(1, cores // 2)}.get(n, n)
    if n == 1 and wait == "PASSIVE":
        wait = None
    assert resolve_threads(threads, jobs) == (n, wait)


def test_set_threads_pins_torch_and_exports_the_count(monkeypatch):
    from trajsynth.runtime import set_threads

    for var in ("OMP_NUM_THREADS", "MKL_NUM_THREADS", "NUMBA_NUM_THREADS", "OMP_WAIT_POLICY"):
        monkeypatch.delenv(var, raising=False)  # restored after the test, whatever set_threads writes
    before = torch.get_num_threads()
    try:
        assert set_threads(2, use_torch=True) == 2
        assert torch.get_num_threads() == 2
        assert [os.environ[k] for k in ("OMP_NUM_THREADS", "NUMBA_NUM_THREADS", "OMP_WAIT_POLICY")] == [
            "2",
            "2",
            "PASSIVE",
        ]
    finally:
        torch.set_num_threads(before)
