"""The decoder network, its context variants, and trajectory sampling."""

import math

import numpy as np
import pytest
import torch
from scipy.spatial.transform import Rotation

from tests.helpers.params import decoder_config
from tests.helpers.training import LOSS_WEIGHTS
from trajsynth.data.offsets import integrate_offsets
from trajsynth.errors import ConfigError
from trajsynth.models.decoder import (
    CONTEXT_VARIANTS,
    TrajectoryDecoder,
    build_context,
    context_dim_for,
    save_decoder,
    split_teacher_forcing,
)
from trajsynth.models.mdn import mixture_nll
from trajsynth.models.sampling import sample_trajectories

THESIS_PARAMETERS = 830_000


pytestmark = pytest.mark.usefixtures("one_thread")


def tiny(context_dim=0, **kw):
    torch.manual_seed(0)
    return TrajectoryDecoder(decoder_config(context_dim=context_dim, hidden_size=16, n_mix_trans=3, n_mix_rot=2, **kw))


def random_sequences(B, T=25, seed=0):
    g = torch.Generator().manual_seed(seed)
    seq = torch.randn(B, T, 10, generator=g)
    seq[..., :3] = torch.nn.functional.one_hot(torch.randint(0, 3, (B, T), generator=g), 3).float()
    return seq


def test_default_parameter_count_near_thesis():
    counts = {
        v: TrajectoryDecoder(decoder_config(context_dim=context_dim_for(v))).num_parameters() for v in ("none", "full")
    }
    print(
        f"\ndecoder parameters at the defaults: {counts['full']:,} with context (32), "
        f"{counts['none']:,} without; thesis: ~{THESIS_PARAMETERS:,}"
    )
    assert counts["full"] == TrajectoryDecoder(decoder_config()).num_parameters()
    for count in counts.values():
        assert abs(count - THESIS_PARAMETERS) / THESIS_PARAMETERS < 0.10
    # The count follows the architecture: 2 LSTMs (two bias vectors each) + output from both layers.
    H, out = 256, 3 + 5 * (1 + 3 + 6) + 5 * (1 + 4 + 10)
    expected = 4 * H * (42 + H + 2) + 4 * H * (10 + H + H + 2) + (2 * H + 1) * out
    assert counts["full"] == expected


@pytest.mark.parametrize("variant", CONTEXT_VARIANTS)
def test_shapes_for_every_context_variant(variant):
    B, T = 4, 25
    g = torch.Generator().manual_seed(1)
    embedding, pose = torch.randn(B, 25, generator=g), torch.randn(B, 7, generator=g)
    context = build_context(embedding, pose, variant)
    assert context.shape == (B, context_dim_for(variant))
    if variant in ("start_pose", "full"):
        torch.testing.assert_close(context[:, 25:], pose)
    if variant in ("embedding", "full"):
        torch.testing.assert_close(context[:, :25], embedding)
    if variant == "start_pose":
        assert (context[:, :25] == 0).all()
    if variant == "embedding":
        assert (context[:, 25:] == 0).all()
    model = tiny(context_dim=context.shape[1])
    x, y = split_teacher_forcing(random_sequences(B, T))
    raw, loss = model(x, context, y, **LOSS_WEIGHTS)
    params = model.parse(raw)
    assert params.gripper_logits.shape == (B, T - 1, 3)
    assert params.trans.means.shape == (B, T - 1, 3, 3) and params.trans.scale_tril.shape == (B, T - 1, 3, 3, 3)
    assert params.rot.means.shape == (B, T - 1, 2, 4) and params.rot.scale_tril.shape == (B, T - 1, 2, 4, 4)
    assert set(loss) == {"loss", "nll_trans", "nll_rot", "nll_gripper"}
    assert all(v.shape == () and torch.isfinite(v) for v in loss.values())
    assert model(x, context)[1] is None


def test_zeroed_context_entries_have_no_effect():
    B = 3
    pose = torch.randn(B, 7)
    model = tiny(context_dim=32)
    x = random_sequences(B)[:, :-1]
    a = build_context(torch.randn(B, 25), pose, "start_pose")
    b = build_context(torch.randn(B, 25), pose, "start_pose")
    full_a = build_context(torch.randn(B, 25), pose, "full")
    torch.testing.assert_close(model.run(x, a)[0], model.run(x, b)[0])
    assert not torch.allclose(model.run(x, a)[0], model.run(x, full_a)[0])


def test_context_errors():
    with pytest.raises(ConfigError, match="context_variant"):
        build_context(None, torch.zeros(2, 7), "nonsense")
    with pytest.raises(ValueError, match="needs an embedding"):
        build_context(None, torch.zeros(2, 7), "full")
    with pytest.raises(ValueError, match="start_pose"):
        build_context(torch.zeros(2, 25), torch.zeros(2, 6), "full")
    assert build_context(None, torch.zeros(2, 7), "start_pose").shape == (2, 32)
    model = tiny(context_dim=32)
    x = random_sequences(2)[:, :-1]
    with pytest.raises(ValueError, match="needs a context"):
        model(x)
    with pytest.raises(ValueError, match="context must be"):
        model(x, torch.zeros(2, 31))
    with pytest.raises(ValueError, match="context_dim=0"):
        tiny()(x, torch.zeros(2, 32))
    with pytest.raises(ValueError, match=r"\(B, T, 10\)"):
        model(x[..., :9], torch.zeros(2, 32))


def test_config_rejects_bad_values():
    with pytest.raises(ConfigError, match="dropout"):
        decoder_config(dropout=1.0)
    with pytest.raises(ConfigError, match="eps"):
        decoder_config(eps=0.0)
    with pytest.raises(ConfigError, match="hidden_size"):
        decoder_config(hidden_size=0)


def test_gradients_reach_every_parameter():
    model = tiny(context_dim=32, num_layers=3)
    x, y = split_teacher_forcing(random_sequences(5))
    _, loss = model(x, torch.randn(5, 32), y, **LOSS_WEIGHTS)
    loss["loss"].backward()
    for name, p in model.named_parameters():
        assert p.grad is not None and p.grad.abs().sum() > 0, name


def test_loss_is_weighted_mean_per_predicted_step():
    model = tiny()
    x, y = split_teacher_forcing(random_sequences(3))
    raw, loss = model(x, None, y, alpha=2.0, beta=0.5, gamma=7.0)
    params = model.parse(raw)
    nll_trans = mixture_nll(params.trans, y[..., 3:6])  # (B, T-1): the torch.distributions reference
    log_p = torch.log_softmax(params.gripper_logits, -1).gather(-1, y[..., :3].argmax(-1, keepdim=True))[..., 0]
    torch.testing.assert_close(loss["nll_trans"], nll_trans.sum(1).mean() / (x.shape[1]))  # Eq. 3-13 / steps
    torch.testing.assert_close(loss["nll_gripper"], -log_p.mean())
    weighted = 2.0 * loss["nll_trans"] + 0.5 * loss["nll_rot"] + 7.0 * loss["nll_gripper"]
    torch.testing.assert_close(loss["loss"], weighted)
    # Twice the batch (the same sequences) gives the same means.
    _, doubled = model(torch.cat([x, x]), None, torch.cat([y, y]), **LOSS_WEIGHTS)
    _, single = model(x, None, y, **LOSS_WEIGHTS)
    torch.testing.assert_close(doubled["loss"], single["loss"])


def test_prediction_is_causal_and_stepwise_equals_full_run():
    model = tiny(context_dim=32, num_layers=3)
    seq = random_sequences(2)[:, :-1]
    ctx = torch.randn(2, 32)
    full, _ = model.run(seq, ctx)
    changed = seq.clone()
    changed[:, 10:] += 1.0
    torch.testing.assert_close(model.run(changed, ctx)[0][:, :10], full[:, :10])  # no peeking ahead
    assert not torch.allclose(model.run(changed, ctx)[0][:, 10:], full[:, 10:])
    state, steps = None, []
    for t in range(seq.shape[1]):
        out, state = model.run(seq[:, t : t + 1], ctx, state)
        steps.append(out)
    torch.testing.assert_close(torch.cat(steps, 1), full, atol=1e-5, rtol=1e-5)


def test_dropout_only_in_training_mode():
    model = tiny(dropout=0.5)
    x = random_sequences(2)[:, :-1]
    model.train()
    assert not torch.allclose(model.run(x)[0], model.run(x)[0])
    model.eval()
    torch.testing.assert_close(model.run(x)[0], model.run(x)[0])


# -- sampling ----------------------------------------------------------------------------------

NORM_MEAN = np.array([0.01, -0.02, 0.005, 0.0, 0.01, 0.0, 0.99])
NORM_STD = np.array([0.02, 0.03, 0.01, 0.05, 0.04, 0.03, 0.01])


def start_poses(n, seed=0):
    rng = np.random.default_rng(seed)
    return np.concatenate([rng.normal(size=(n, 3)), Rotation.random(n, random_state=seed).as_quat()], axis=1)


def test_sample_shapes_first_input_and_reproducibility():
    model = tiny(context_dim=32)
    n, steps = 6, 25
    kw = dict(context=np.ones(32), start_pose=start_poses(n), norm_mean=NORM_MEAN, norm_std=NORM_STD)
    out = sample_trajectories(model, n, steps, first_gripper="hold", seed=3, **kw)
    assert out["offsets"].shape == (n, steps, 10) and out["trajectories"].shape == (n, steps, 10)
    assert out["means"].shape == (n, steps - 1, 3, 3) and out["mean_weights"].shape == (n, steps - 1, 3)
    assert out["gripper_probs"].shape == (n, steps - 1, 3)
    np.testing.assert_allclose(out["mean_weights"].sum(-1), 1.0, rtol=1e-5)
    np.testing.assert_array_equal(out["offsets"][:, 0, :3], np.tile([0.0, 0.0, 1.0], (n, 1)))
    zero = (np.array([0, 0, 0, 0, 0, 0, 1.0]) - NORM_MEAN) / NORM_STD
    np.testing.assert_allclose(out["offsets"][:, 0, 3:], np.tile(zero, (n, 1)), rtol=1e-6)
    assert ((out["offsets"][:, 1:, :3] == 0) | (out["offsets"][:, 1:, :3] == 1)).all()
    np.testing.assert_array_equal(out["offsets"][..., :3].sum(-1), 1)
    again = sample_trajectories(model, n, steps, first_gripper=2, seed=3, **kw)
    np.testing.assert_array_equal(again["trajectories"], out["trajectories"])
    other = sample_trajectories(model, n, steps, first_gripper=2, seed=4, **kw)
    assert not np.allclose(other["offsets"], out["offsets"])
    with pytest.raises(ValueError, match="first_gripper"):
        sample_trajectories(model, n, steps, first_gripper="grab", **kw)
    with pytest.raises(ValueError, match="context"):
        sample_trajectories(model, n, steps, first_gripper=0, **{**kw, "context": None})


def test_sampled_offsets_integrate_to_the_trajectories():
    model = tiny()
    n = 5
    pose = start_poses(n, seed=1)
    out = sample_trajectories(
        model,
        n,
        25,
        start_pose=pose,
        first_gripper=np.array([0, 1, 2, 0, 1]),
        norm_mean=NORM_MEAN,
        norm_std=NORM_STD,
        bias=0.5,
    )
    real = out["offsets"].copy()
    real[..., 3:] = real[..., 3:] * NORM_STD + NORM_MEAN
    traj = out["trajectories"]
    np.testing.assert_allclose(traj, integrate_offsets(real, pose[:, :3], pose[:, 3:]), atol=1e-9)
    steps = real[:, :, 3:6] * (np.arange(25) > 0)[:, None]  # row 0's offset is not applied
    np.testing.assert_allclose(traj[:, :, 3:6], pose[:, None, :3] + np.cumsum(steps, axis=1))
    np.testing.assert_allclose(np.linalg.norm(traj[:, :, 6:], axis=-1), 1.0, atol=1e-9)
    np.testing.assert_allclose(np.abs(np.sum(traj[:, 0, 6:] * pose[:, 3:], -1)), 1.0, atol=1e-9)  # starts at the pose
    np.testing.assert_array_equal(traj[..., :3], out["offsets"][..., :3])
    # Rotation: each absolute quaternion is the renormalised offset applied to the previous one.
    dq = real[:, 5, 6:] / np.linalg.norm(real[:, 5, 6:], axis=-1, keepdims=True)
    expected = (Rotation.from_quat(dq) * Rotation.from_quat(traj[:, 4, 6:])).as_quat()
    np.testing.assert_allclose(np.abs(np.sum(expected * traj[:, 5, 6:], -1)), 1.0, atol=1e-9)


def test_greedy_sampling_follows_the_most_probable_mean():
    model = tiny(context_dim=32)
    n = 4
    kw = dict(
        context=np.random.default_rng(0).normal(size=(n, 32)),
        start_pose=start_poses(n),
        first_gripper="open",
        norm_mean=NORM_MEAN,
        norm_std=NORM_STD,
    )
    greedy = sample_trajectories(model, n, 25, bias=math.inf, bias_gripper=True, seed=0, **kw)
    # The next position is the plotted mean of the most probable translation component.
    best = greedy["mean_weights"].argmax(-1)  # (n, 24)
    chosen = np.take_along_axis(greedy["means"], best[..., None, None], axis=2)[:, :, 0]
    np.testing.assert_allclose(greedy["trajectories"][:, 1:, 3:6], chosen, atol=1e-5)
    np.testing.assert_array_equal(greedy["offsets"][:, 1:, :3].argmax(-1), greedy["gripper_probs"].argmax(-1))
    # Deterministic whatever the seed, and a very large finite bias is nearly the same.
    other_seed = sample_trajectories(model, n, 25, bias=math.inf, bias_gripper=True, seed=9, **kw)
    np.testing.assert_array_equal(other_seed["offsets"], greedy["offsets"])
    near = sample_trajectories(model, n, 25, bias=1e6, bias_gripper=True, seed=5, **kw)
    np.testing.assert_allclose(near["offsets"], greedy["offsets"], atol=0.05)
    unbiased = sample_trajectories(model, n, 25, seed=5, **kw)
    assert np.abs(unbiased["offsets"] - greedy["offsets"]).max() > 0.5


def test_the_same_weights_saved_twice_are_the_same_bytes(tmp_path):
    """A model file's bytes depend on its weights only, not on its name or the temporary it was
    written under: a rerun that trains the same weights leaves the model's DVC hash as it was."""
    torch.manual_seed(0)
    model = tiny()
    save_decoder(model, tmp_path / "a" / "full.pt")
    save_decoder(model, tmp_path / "b" / "other.pt")
    assert (tmp_path / "a" / "full.pt").read_bytes() == (tmp_path / "b" / "other.pt").read_bytes()
