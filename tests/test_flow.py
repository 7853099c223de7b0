"""The whole-trajectory flow generator: its trajectory coding, its loss, training and sampling."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from trajsynth.inference.flow import flow_answers
from trajsynth.models.flow import FlowConfig, TrajectoryCoding, TrajectoryFlow, canonical_quaternions
from trajsynth.training.flow_training import fit_flow, train_flow

from .helpers.params import flow_section


def _trajs(n: int, seed: int = 0, steps: int = 25) -> np.ndarray:
    """n trajectories: a straight approach to a point near the part, a random rotation per demo."""
    from scipy.spatial.transform import Rotation

    rng = np.random.default_rng(seed)
    out = np.zeros((n, steps, 10))
    goal = rng.normal(0, 0.02, (n, 3))
    start = goal + rng.normal([0.0, 0.0, 0.3], 0.03, (n, 3))
    s = np.linspace(0, 1, steps)[None, :, None]
    out[..., 3:6] = start[:, None] * (1 - s) + goal[:, None] * s
    out[..., 6:10] = Rotation.random(n, random_state=seed).as_quat()[:, None, :]
    status = (s[..., 0] > 0.5).astype(int)  # open, then closed
    out[..., 0:3] = np.eye(3)[status]
    return out


def test_canonical_quaternions_are_the_same_rotations_and_sign_continuous():
    from scipy.spatial.transform import Rotation

    t = _trajs(4, seed=1)
    flip = np.random.default_rng(0).random((4, 25)) < 0.5
    t[..., 6:10] = np.where(flip[..., None], -t[..., 6:10], t[..., 6:10])
    c = canonical_quaternions(t)
    q = c[..., 6:10]
    assert (q[:, 0, 3] >= 0).all()
    assert (np.sum(q[:, 1:] * q[:, :-1], axis=-1) >= 0).all()
    a, b = Rotation.from_quat(t[..., 6:10].reshape(-1, 4)), Rotation.from_quat(q.reshape(-1, 4))
    assert np.allclose((a.inv() * b).magnitude(), 0, atol=1e-7)
    assert np.array_equal(c[..., :6], t[..., :6])


def test_coding_round_trips_a_trajectory_and_decodes_any_vector_to_a_valid_one():
    t = _trajs(20)
    coding = TrajectoryCoding.fit(t)
    x = coding.encode(t)
    assert x.shape == (20, 250) and x.dtype == np.float32
    assert np.allclose(x.mean(axis=0), 0, atol=1e-4)
    back = coding.decode(x)
    assert np.allclose(back[..., :6], canonical_quaternions(t)[..., :6], atol=1e-5)
    assert np.allclose(np.abs(np.sum(back[..., 6:10] * t[..., 6:10], axis=-1)), 1, atol=1e-5)
    noise = coding.decode(np.random.default_rng(0).normal(0, 3, (5, 250)))
    assert np.allclose(noise[..., :3].sum(-1), 1) and set(np.unique(noise[..., :3])) <= {0.0, 1.0}
    assert np.allclose(np.linalg.norm(noise[..., 6:10], axis=-1), 1)


def test_the_flow_learns_its_training_distribution():
    """Trained on approaches from 0.3 m above to a point beside the part whose side the context
    gives, the loss falls and the samples end on the context's side, near the part."""
    torch.set_num_threads(1)
    rng = np.random.default_rng(0)
    t = _trajs(256, seed=2)
    cond = rng.choice([-1.0, 1.0], size=(256, 1))
    t[..., 3] += 0.1 * cond  # the context says which side of the part the approach ends on
    coding = TrajectoryCoding.fit(t)
    model = TrajectoryFlow(FlowConfig(steps=25, cond_dim=1, hidden=128, blocks=2, dropout=0.0))
    logged = []
    train_flow(
        model,
        coding.encode(t),
        cond.astype(np.float32),
        iterations=600,
        batch_size=64,
        lr=2e-3,
        seed=0,
        log_fn=lambda m, step: logged.append(m["train/loss"]),
    )
    assert logged[-1] < 0.8 * logged[0]
    for side in (-1.0, 1.0):
        x = model.sample(torch.full((64, 1), side), 64, n_steps=16, seed=1).numpy()
        end = coding.decode(x)[:, -1, 3:6]
        assert np.mean(np.sign(end[:, 0]) == side) > 0.75  # an unconditional flow: 0.5
        assert abs(np.median(end[:, 0]) - 0.1 * side) < 0.03
        assert np.median(np.abs(end[:, 2])) < 0.05  # it comes down from 0.3 m to the part


def test_training_is_a_function_of_its_seed():
    t = _trajs(32)
    coding = TrajectoryCoding.fit(t)
    params = []
    for _ in range(2):
        torch.manual_seed(0)
        m = TrajectoryFlow(FlowConfig(steps=25, cond_dim=0, hidden=16, blocks=1, dropout=0.1))
        train_flow(m, coding.encode(t), None, iterations=5, batch_size=8, lr=1e-3, seed=3)
        params.append(torch.cat([p.detach().flatten() for p in m.parameters()]))
    assert torch.equal(params[0], params[1])


def test_training_rejects_bad_arguments():
    m = TrajectoryFlow(FlowConfig(steps=25, cond_dim=2, hidden=8, blocks=0, dropout=0.1))
    with pytest.raises(ValueError, match="iterations"):
        train_flow(m, np.zeros((4, 250), np.float32), np.zeros((4, 2), np.float32), iterations=0, batch_size=2, lr=1e-3)
    with pytest.raises(ValueError, match="4 demonstrations but 3 contexts"):
        train_flow(m, np.zeros((4, 250), np.float32), np.zeros((3, 2), np.float32), iterations=1, batch_size=2, lr=1e-3)


def test_fitted_generator_answers_with_one_of_its_samples_per_pair():
    torch.set_num_threads(1)
    t = _trajs(24)
    feats = np.random.default_rng(0).random((6, 12))
    demo_pair = np.repeat(np.arange(6), 4)
    s = flow_section(
        iterations=10,
        batch_size=8,
        hidden=16,
        blocks=1,
        feature_dim=3,
        mbr_candidates=4,
        rmbr_candidates=5,
        sample_steps=3,
    )
    gen = fit_flow(t, feats[demo_pair], feats, s, seed=0, device="cpu")
    samples = gen.generate(feats[:2], n_samples=4, noise_scale=1.0, seed=5)
    assert samples.shape == (2, 4, 25, 10) and np.isfinite(samples).all()
    assert np.array_equal(samples, gen.generate(feats[:2], n_samples=4, noise_scale=1.0, seed=5))
    pools, weights = [t[:3], t[3:5]], [np.ones(3) / 3, np.ones(2) / 2]
    mbr = flow_answers(gen, "flow_mbr", feats[:2], pools, weights, s, noise_scale=1.0, seed=5)
    assert mbr.shape == (2, 25, 10)
    assert all(any(np.array_equal(a, c) for c in cands) for a, cands in zip(mbr, samples))
    rmbr = flow_answers(gen, "flow_rmbr", feats[:2], pools, weights, s, noise_scale=1.0, seed=5)
    every = gen.generate(feats[:2], n_samples=5, noise_scale=1.0, seed=5)
    assert all(any(np.array_equal(a, c) for c in cands) for a, cands in zip(rmbr, every))
    with pytest.raises(ValueError, match="unknown flow decoding"):
        flow_answers(gen, "flow_x", feats[:2], pools, weights, s, noise_scale=1.0, seed=5)


def test_grid_points_reads_the_coarse_block_centred_on_the_part(tmp_path):
    from trajsynth.plots.trajectories import grid_points, plot_answers

    export = np.zeros(1000)
    export[np.ravel_multi_index((9, 0, 5), (10, 10, 10))] = 2.0  # x high, y low, z just above the centre
    pts, val = grid_points(export)
    assert np.allclose(pts, [[4.5 * 0.025, -4.5 * 0.025, 0.5 * 0.025]]) and val.tolist() == [2.0]
    synthetic = np.concatenate([np.ones(1000), export])  # a finer grid first, the 2.5 cm one last
    assert np.array_equal(grid_points(synthetic)[0], pts)
    with pytest.raises(ValueError, match="no 10\\^3 block"):
        grid_points(np.zeros(999))
    t = _trajs(4)
    path = plot_answers(
        [{"title": "p", "pc_grid": export, "expert": t[0], "retrieved": t[1], "generated": t[2:]}] * 2,
        tmp_path / "answers.png",
    )
    assert path.stat().st_size > 10_000
