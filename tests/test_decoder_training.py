"""Decoder training: learning, logging, checkpoints and resume, divergence, degenerate data."""

import dataclasses
import math

import numpy as np
import pytest
import torch
from scipy.spatial.transform import Rotation

from tests.helpers.params import decoder_config
from tests.helpers.training import LOSS_WEIGHTS, decoder_training
from trajsynth.data.offsets import to_offsets
from trajsynth.errors import ConfigError
from trajsynth.models.decoder import TrajectoryDecoder, build_context
from trajsynth.models.mdn import mixture_mode
from trajsynth.models.sampling import sample_trajectories
from trajsynth.training.checkpoint import load_checkpoint, save_checkpoint
from trajsynth.training.decoder_training import (
    TrainingDivergedError,
    epoch_generator,
    evaluate_loss,
    teacher_forced_predictions,
    train_decoder,
)


@pytest.fixture(autouse=True)
def one_thread():
    """A fixed thread count: exact-equality tests need it (float sums are order dependent), and
    tiny models only lose time to threads on a shared machine."""
    before = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(before)


def tiny(context_dim=0, seed=0, **kw):
    torch.manual_seed(seed)
    kw = {"hidden_size": 16, "n_mix_trans": 2, "n_mix_rot": 2, **kw}
    return TrajectoryDecoder(decoder_config(context_dim=context_dim, **kw))


def random_sequences(N, T=12, seed=0):
    rng = np.random.default_rng(seed)
    seq = rng.normal(size=(N, T, 10)).astype(np.float32)
    seq[..., :3] = np.eye(3, dtype=np.float32)[rng.integers(0, 3, size=(N, T))]
    return seq


def demonstration(T=25):
    """A smooth demonstration: approach open, close, move while closed, release."""
    s = np.linspace(0.0, 1.0, T)
    pos = np.stack([0.3 * np.sin(2 * s), 0.2 * s**2, -0.1 * np.cos(3 * s)], 1) + [0.5, 0.1, 0.2]
    quat = Rotation.from_rotvec(np.stack([0.4 * s, -0.2 * s**2, 0.3 * np.sin(2 * s)], 1)).as_quat()
    gripper = np.zeros((T, 3))
    gripper[:8, 0], gripper[8:18, 1], gripper[18:, 0] = 1, 1, 1
    return np.concatenate([gripper, pos, quat], 1)


def normalise(offsets):
    mean = offsets[:, 1:, 3:].reshape(-1, 7).mean(0)
    std = offsets[:, 1:, 3:].reshape(-1, 7).std(0)
    std = np.where(std < 1e-8, 1.0, std)  # the preprocessing's guard for constant features
    out = offsets.copy()
    out[..., 3:] = (offsets[..., 3:] - mean) / std
    return out.astype(np.float32), mean, std


def reproduction_errors(model, traj, x, mean, std):
    """Teacher-forced RMSE (normalised units) and greedy-generation errors against the demo."""
    pred = teacher_forced_predictions(model, x, None).numpy()[0]
    out = sample_trajectories(
        model,
        1,
        len(traj),
        start_pose=traj[0, 3:],
        first_gripper="open",
        norm_mean=mean,
        norm_std=std,
        bias=math.inf,
        bias_gripper=True,
    )
    gen = out["trajectories"][0]
    angle = (Rotation.from_quat(gen[:, 6:]) * Rotation.from_quat(traj[:, 6:]).inv()).magnitude()
    return {
        "tf_rmse_trans": float(np.sqrt(((pred[:, 3:6] - x[0, 1:, 3:6]) ** 2).mean())),
        "tf_rmse_rot": float(np.sqrt(((pred[:, 6:] - x[0, 1:, 6:]) ** 2).mean())),
        "tf_gripper_wrong": int((pred[:, :3] != x[0, 1:, :3]).any(-1).sum()),
        "gen_position": float(np.abs(gen[:, 3:6] - traj[:, 3:6]).max() / np.ptp(traj[:, 3:6], 0).max()),
        "gen_angle_deg": float(np.degrees(angle.max())),
        "gen_gripper_wrong": int((gen[:, :3] != traj[:, :3]).any(-1).sum()),
    }


def test_learns_one_demonstration():
    traj = demonstration()
    x, mean, std = normalise(to_offsets(traj)[None])
    model = tiny(hidden_size=64)
    before = reproduction_errors(model, traj, x, mean, std)
    train_decoder(
        model,
        x,
        None,
        None,
        None,
        decoder_training(epochs=300, batch_size=1, lr=1e-2, lr_decay=0.99),
        **LOSS_WEIGHTS,
        seed=0,
        progress=False,
    )
    after = reproduction_errors(model, traj, x, mean, std)
    print(f"\nbefore training {before}\nafter 300 steps {after}")
    # Teacher forcing: normalised offsets have std 1, so an RMSE of 0.4 is a tight fit.
    assert after["tf_rmse_trans"] < 0.4 and after["tf_rmse_rot"] < 0.4
    assert after["tf_gripper_wrong"] == 0
    # Greedy generation from the start pose: within 8% of the path's extent, 2.5 degrees,
    # and the gripper sequence reproduced (one switch may land one waypoint off).
    assert after["gen_position"] < 0.08 and after["gen_angle_deg"] < 2.5
    assert after["gen_gripper_wrong"] <= 1
    # The untrained model fails every one of these bounds: they measure learning.
    assert before["tf_rmse_trans"] > 0.8 and before["tf_rmse_rot"] > 0.8
    assert before["gen_position"] > 0.2 and before["gen_angle_deg"] > 5.0 and before["gen_gripper_wrong"] > 1


def test_degenerate_data_stays_finite():
    # All offsets zero: after the std guard every normalised offset is 0, so the model can
    # shrink its covariance without limit but for eps: the loss must stay finite and bounded.
    x = np.zeros((6, 12, 10), dtype=np.float32)
    x[..., 0] = 1.0  # always open
    model = tiny()
    history = []
    final = train_decoder(
        model,
        x,
        None,
        x,
        None,
        decoder_training(epochs=25, batch_size=3, lr=2e-2),
        **LOSS_WEIGHTS,
        seed=0,
        progress=False,
        log_fn=lambda m, step: history.append(m),
    )
    assert len(history) == 25
    assert all(math.isfinite(v) for m in history for v in m.values())
    assert all(torch.isfinite(p).all() for p in model.parameters())
    eps = model.config.eps
    for dim, term in ((3, "nll_trans"), (4, "nll_rot")):
        floor = 0.5 * dim * math.log(2 * math.pi * eps)  # NLL at the mean with Sigma = eps I
        assert all(m[f"test/{term}"] >= floor - 1e-3 for m in history)  # eps bounds the density
        assert min(m[f"test/{term}"] for m in history) < history[0][f"test/{term}"] - 1.0  # yet it is learning
    assert final["train/loss"] < history[0]["train/loss"]


def test_loss_falls_and_logging(tmp_path):
    x_train, x_test = random_sequences(10), random_sequences(4, seed=1)
    c_train, c_test = np.random.default_rng(2).normal(size=(10, 32)), np.random.default_rng(3).normal(size=(4, 32))
    model = tiny(context_dim=32)
    logged, evals = [], []

    def eval_fn(m, epoch):
        evals.append((epoch, m.training))
        return {"test/rmse": 0.5 / epoch}

    final = train_decoder(
        model,
        x_train,
        c_train,
        x_test,
        c_test,
        decoder_training(epochs=8, batch_size=4, lr=1e-2, lr_decay=0.9),
        alpha=1.0,
        beta=1.0,
        gamma=100.0,
        seed=0,
        log_fn=lambda m, step: logged.append((step, m)),
        eval_fn=eval_fn,
        progress=False,
    )
    assert [s for s, _ in logged] == list(range(1, 9)) and [e for e, _ in evals] == list(range(1, 9))
    keys = {
        "train/loss",
        "train/nll_trans",
        "train/nll_rot",
        "train/nll_gripper",
        "test/loss",
        "test/nll_trans",
        "test/nll_rot",
        "test/nll_gripper",
        "lr",
        "test/rmse",
    }
    assert all(set(m) == keys for _, m in logged)
    np.testing.assert_allclose([m["lr"] for _, m in logged], 1e-2 * 0.9 ** np.arange(8), rtol=1e-9)
    assert logged[-1][1]["train/loss"] < logged[0][1]["train/loss"]
    for _, m in logged:
        weighted = m["train/nll_trans"] + m["train/nll_rot"] + 100 * m["train/nll_gripper"]
        np.testing.assert_allclose(m["train/loss"], weighted, rtol=1e-5)
    assert final == {"epoch": 8, **logged[-1][1]}


def test_early_stopping_keeps_the_best_validation_epoch(tmp_path):
    """Validation data unlike the training data: its loss rises once the model fits the
    training set, so training stops ``patience`` epochs after the best epoch and the model
    holds that epoch's weights; a resumed run stops at the same place."""
    x_train = np.repeat(random_sequences(1), 8, axis=0)
    x_val = random_sequences(4, seed=9)
    settings = decoder_training(epochs=40, batch_size=4, lr=2e-2, lr_decay=1.0)
    kw = dict(**LOSS_WEIGHTS, seed=0, progress=False, patience=3)
    logged = []
    model = tiny()
    final = train_decoder(
        model, x_train, None, x_val, None, settings, log_fn=lambda m, step: logged.append(m["test/loss"]), **kw
    )
    best = int(np.argmin(logged)) + 1
    assert final["best_epoch"] == best and final["epochs_run"] == len(logged) == best + 3 < 40
    assert final["test/loss"] == pytest.approx(min(logged))
    assert evaluate_loss(model, x_val, **LOSS_WEIGHTS)["loss"] == pytest.approx(
        min(logged), rel=1e-5
    )  # the best weights
    ckpt = tmp_path / "es.pt"
    train_decoder(
        tiny(), x_train, None, x_val, None, dataclasses.replace(settings, epochs=best + 1), checkpoint_path=ckpt, **kw
    )
    resumed = tiny()
    again = train_decoder(resumed, x_train, None, x_val, None, settings, checkpoint_path=ckpt, **kw)
    assert again["best_epoch"] == best and again["epochs_run"] == best + 3
    with pytest.raises(ValueError, match="validation"):
        train_decoder(tiny(), x_train, None, None, None, settings, **kw)


def test_resume_equals_uninterrupted_run(tmp_path):
    x_train, x_test = random_sequences(7), random_sequences(3, seed=1)
    emb, pose = np.random.default_rng(4).normal(size=(7, 25)), np.random.default_rng(5).normal(size=(7, 7))
    c_train = build_context(emb, pose, "full")
    c_test = build_context(emb[:3], pose[:3], "full")
    six = decoder_training(epochs=6, batch_size=3, lr=5e-3, lr_decay=0.9)  # 7 = 3 + 3 + 1: a partial batch
    kw = dict(**LOSS_WEIGHTS, seed=11, progress=False)

    full = tiny(context_dim=32, dropout=0.3)
    final_full = train_decoder(full, x_train, c_train, x_test, c_test, six, checkpoint_path=tmp_path / "a", **kw)

    ckpt = tmp_path / "b.pt"
    first = tiny(context_dim=32, dropout=0.3)
    train_decoder(
        first, x_train, c_train, x_test, c_test, dataclasses.replace(six, epochs=3), checkpoint_path=ckpt, **kw
    )
    torch.rand(1000)  # the process moves on: the checkpoint's RNG state must win
    resumed = tiny(context_dim=32, dropout=0.3, seed=99)  # a "new process" with another init
    steps = []
    final_resumed = train_decoder(
        resumed,
        x_train,
        c_train,
        x_test,
        c_test,
        six,
        checkpoint_path=ckpt,
        log_fn=lambda m, step: steps.append(step),
        **kw,
    )
    assert steps == [4, 5, 6]
    assert final_resumed == final_full
    for (name, a), b in zip(full.named_parameters(), resumed.parameters()):
        assert torch.equal(a, b), name
    state = load_checkpoint(ckpt, model=tiny(context_dim=32, dropout=0.3), restore_rng=False)
    assert state["epoch"] == 6 and [h["epoch"] for h in state["history"]] == [1, 2, 3, 4, 5, 6]
    # Done already: nothing more is trained or logged, the last metrics come back.
    again = []
    assert (
        train_decoder(
            resumed,
            x_train,
            c_train,
            x_test,
            c_test,
            six,
            checkpoint_path=ckpt,
            log_fn=lambda m, step: again.append(step),
            **kw,
        )
        == final_full
    )
    assert again == []
    # Another seed would not continue the same run.
    with pytest.raises(ConfigError, match="seed"):
        train_decoder(
            resumed,
            x_train,
            c_train,
            x_test,
            c_test,
            dataclasses.replace(six, epochs=7),
            checkpoint_path=ckpt,
            **{**kw, "seed": 12},
        )


def test_nan_loss_stops_with_a_clear_error(tmp_path):
    x = random_sequences(7)
    x[5, 4, 3] = np.nan
    seed, bs = 3, 2
    position = int(torch.nonzero(torch.randperm(7, generator=epoch_generator(seed, 1)) == 5))
    with pytest.raises(TrainingDivergedError, match=r"epoch 1, batch \d+: non-finite.*nll_trans") as err:
        train_decoder(
            tiny(),
            x,
            None,
            None,
            None,
            decoder_training(epochs=2, batch_size=bs),
            **LOSS_WEIGHTS,
            seed=seed,
            checkpoint_path=tmp_path / "c.pt",
            progress=False,
        )
    assert err.value.epoch == 1 and err.value.batch == position // bs + 1
    assert "nll_trans" in err.value.terms and "loss" in err.value.terms
    assert not (tmp_path / "c.pt").exists()  # a diverged epoch is never checkpointed


def test_checkpoint_round_trip(tmp_path):
    model = tiny()
    opt = torch.optim.Adam(model.parameters(), lr=1e-3)
    sched = torch.optim.lr_scheduler.ExponentialLR(opt, gamma=0.5)
    model(torch.zeros(1, 3, 10), None, torch.zeros(1, 3, 10), **LOSS_WEIGHTS)[1]["loss"].backward()
    opt.step()
    sched.step()
    save_checkpoint(
        tmp_path / "x.pt",
        model=model,
        epoch=4,
        optimizer=opt,
        scheduler=sched,
        history=[{"epoch": 4, "train/loss": 1.5}],
        extra={"settings": {"seed": 1}},
    )
    expected_draw = torch.rand(5)
    other = tiny(seed=7)
    opt2 = torch.optim.Adam(other.parameters(), lr=1e-3)
    sched2 = torch.optim.lr_scheduler.ExponentialLR(opt2, gamma=0.5)
    state = load_checkpoint(tmp_path / "x.pt", model=other, optimizer=opt2, scheduler=sched2)
    assert torch.equal(torch.rand(5), expected_draw)  # RNG restored to the moment of saving
    assert state == {"epoch": 4, "history": [{"epoch": 4, "train/loss": 1.5}], "extra": {"settings": {"seed": 1}}}
    for a, b in zip(model.state_dict().values(), other.state_dict().values()):
        assert torch.equal(a, b)
    assert opt2.param_groups[0]["lr"] == pytest.approx(5e-4)
    assert opt2.state_dict()["state"][0]["step"] == 1
    (tmp_path / "bad.pt").write_text("not a checkpoint")
    with pytest.raises(RuntimeError, match="bad.pt"):
        load_checkpoint(tmp_path / "bad.pt", model=other)


def test_teacher_forced_predictions_are_the_most_probable_means():
    model = tiny(context_dim=32)
    x, ctx = random_sequences(5), torch.randn(5, 32)
    pred = teacher_forced_predictions(model, x, ctx)
    assert pred.shape == (5, 11, 10)
    np.testing.assert_array_equal(pred[..., :3].sum(-1).numpy(), 1.0)
    params = model.parse(model(torch.tensor(x[:, :-1]), ctx)[0])
    torch.testing.assert_close(pred[..., 3:6], mixture_mode(params.trans))
    torch.testing.assert_close(pred[..., 6:], mixture_mode(params.rot))
    assert torch.equal(pred[..., :3].argmax(-1), params.gripper_logits.argmax(-1))


def test_bad_arguments_are_refused():
    x, one = random_sequences(4), decoder_training(epochs=1)
    with pytest.raises(ValueError, match="train_context is None"):
        train_decoder(tiny(context_dim=32), x, None, None, None, one, **LOSS_WEIGHTS, seed=0, progress=False)
    with pytest.raises(ValueError, match="test_context"):
        train_decoder(
            tiny(context_dim=32),
            x,
            np.zeros((4, 32)),
            x,
            np.zeros((3, 32)),
            one,
            **LOSS_WEIGHTS,
            seed=0,
            progress=False,
        )
    with pytest.raises(ValueError, match="train_inputs"):
        train_decoder(tiny(), x[..., :9], None, None, None, one, **LOSS_WEIGHTS, seed=0, progress=False)
