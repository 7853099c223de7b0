"""The DME encoder (thesis Chapter 4): networks, constraints, hinge loss, training and resume."""

from __future__ import annotations

import dataclasses
import itertools
from types import SimpleNamespace

import numpy as np
import pandas as pd
import pytest
import torch

from tests.helpers.params import encoder_config
from tests.helpers.training import encoder_training
from trajsynth.config.schema import ACTIVATIONS
from trajsynth.errors import ConfigError
from trajsynth.metrics import optimal_demos
from trajsynth.models.encoder import ACTIVATION_LAYERS, DMEEncoder, DMEEncoderConfig
from trajsynth.training.encoder_data import EncoderData
from trajsynth.training.encoder_eval import constraints_satisfied
from trajsynth.training.encoder_loss import build_constraints, hinge_loss, most_violating
from trajsynth.training.encoder_training import train_encoder

# --------------------------------------------------------------------------- a toy dataset


def toy_dataset(seed: int = 0, pairs_per_family: int = 8, demos_per_pair: int = 3, test_per_family: int = 2):
    """Three task families with their own point-cloud cells, words and trajectory shape.

    Family f's demonstrations move along axis f with gripper status f, plus noise; the
    'DTW' is a simple stand-in: mean waypoint distance in centimetres plus 5 per gripper
    mismatch, so a family's demos lie within ~3 of each other and other families' 14+ away.
    """
    rng = np.random.default_rng(seed)
    n_fam, pc_dim, lang_dim, T = 3, 30, 12, 15
    fam_of_pair = np.repeat(np.arange(n_fam), pairs_per_family)
    P = len(fam_of_pair)
    pc = rng.uniform(0, 0.2, (P, pc_dim))
    bow = (rng.uniform(size=(P, lang_dim)) < 0.1).astype(float)
    for p, f in enumerate(fam_of_pair):
        pc[p, f * 10 : (f + 1) * 10] += rng.uniform(0.6, 1.0, 10)
        bow[p, f * 4 : (f + 1) * 4] = 1
    demo_pair = np.repeat(np.arange(P), demos_per_pair)
    D = len(demo_pair)
    traj = np.zeros((D, T, 10))
    s = np.linspace(0, 1, T)
    for d, p in enumerate(demo_pair):
        f = fam_of_pair[p]
        traj[d, :, f] = 1  # gripper one-hot
        traj[d, :, 3 + f] = 0.15 * s  # move along axis f
        traj[d, :, 3:6] += rng.normal(0, 0.005, (T, 3))
        traj[d, :, 9] = 1  # identity quaternion (x, y, z, w)
    pos, grip = traj[:, :, 3:6], traj[:, :, :3].argmax(2)
    dtw = 100 * np.linalg.norm(pos[:, None] - pos[None], axis=-1).mean(-1) + 5 * (grip[:, None] != grip[None]).mean(-1)
    is_test = np.zeros(P, dtype=bool)
    for f in range(n_fam):
        is_test[np.flatnonzero(fam_of_pair == f)[:test_per_family]] = True
    data = EncoderData(
        pc_grid=pc.astype(np.float32),
        bow=bow.astype(np.float32),
        traj15=traj.astype(np.float32),
        demo_pair=demo_pair,
        train_pairs=np.flatnonzero(~is_test),
        test_pairs=np.flatnonzero(is_test),
        train_demos=np.flatnonzero(~is_test[demo_pair]),
        test_demos=np.flatnonzero(is_test[demo_pair]),
    )
    return data, dtw


def small_config(data: EncoderData, **kw) -> DMEEncoderConfig:
    return encoder_config(pc_dim=data.pc_grid.shape[1], lang_dim=data.bow.shape[1], **kw)


# --------------------------------------------------------------------------- the networks


def test_encoder_shapes_and_flattened_trajectories():
    torch.manual_seed(0)
    model = DMEEncoder(encoder_config(pc_dim=40, lang_dim=9, embed_dim=7))
    model.fit_traj_normalisation(np.random.default_rng(0).normal(size=(20, 15, 10)))
    pc, bow, traj = torch.rand(5, 40), torch.rand(5, 9), torch.randn(6, 15, 10)
    pair_emb, traj_emb = model(pc, bow, traj)
    assert pair_emb.shape == (5, 7) and traj_emb.shape == (6, 7)
    assert torch.allclose(model.embed_trajs(traj.reshape(6, 150)), traj_emb)
    assert model.similarity(pair_emb, traj_emb).shape == (5, 6)
    # Section 4-4: no batch normalisation anywhere
    assert not any(isinstance(m, torch.nn.modules.batchnorm._BatchNorm) for m in model.modules())
    # no batch statistics: an example's embedding does not depend on the rest of the batch
    assert torch.allclose(model.embed_trajs(traj[:1]), traj_emb[:1], atol=1e-6)
    with pytest.raises(ValueError, match="trajectories must be"):
        model.embed_trajs(torch.randn(3, 14, 10))
    with pytest.raises(ValueError, match="point-clouds must be"):
        model.embed_pairs(torch.rand(5, 41), bow)


def test_layer_sizes_follow_the_thesis():
    model = DMEEncoder(encoder_config(pc_dim=1000, lang_dim=250))
    linear = {name: m for name, m in model.named_modules() if isinstance(m, torch.nn.Linear)}
    shapes = sorted((m.in_features, m.out_features) for m in linear.values())
    assert shapes == sorted([(1000, 150), (250, 175), (325, 100), (100, 25), (150, 100), (100, 75), (75, 25)])


def test_config_refuses_bad_values():
    with pytest.raises(ConfigError, match="activation"):
        encoder_config(pc_dim=10, lang_dim=5, activation="swishy")
    with pytest.raises(ConfigError, match="traj_dim"):
        encoder_config(pc_dim=10, lang_dim=5, traj_dim=155)
    with pytest.raises(ConfigError, match="pc_dim"):
        encoder_config(pc_dim=0, lang_dim=5)
    assert isinstance(DMEEncoder(encoder_config(pc_dim=10, lang_dim=5, activation="tanh")).pc_layer[1], torch.nn.Tanh)


@pytest.mark.parametrize("name", ACTIVATIONS)
def test_every_activation_the_config_allows_builds_its_layer(name):
    """The schema's ACTIVATIONS is the one list of names; the encoder has a layer for each, and no other."""
    assert set(ACTIVATION_LAYERS) == set(ACTIVATIONS)
    layer = DMEEncoder(encoder_config(pc_dim=10, lang_dim=5, activation=name)).pc_layer[1]
    assert isinstance(layer, ACTIVATION_LAYERS[name])


def test_trajectory_normalisation_leaves_the_gripper_as_is():
    rng = np.random.default_rng(1)
    traj = rng.normal(0.3, 0.05, size=(50, 15, 10))
    model = DMEEncoder(encoder_config(pc_dim=4, lang_dim=3))
    model.fit_traj_normalisation(traj)
    assert torch.equal(model.traj_mean[:3], torch.zeros(3)) and torch.equal(model.traj_std[:3], torch.ones(3))
    np.testing.assert_allclose(model.traj_mean[3:].numpy(), traj.reshape(-1, 10)[:, 3:].mean(0), rtol=1e-5)
    np.testing.assert_allclose(model.traj_std[3:].numpy(), traj.reshape(-1, 10)[:, 3:].std(0), rtol=1e-4)
    # the statistics travel with the state dict
    other = DMEEncoder(encoder_config(pc_dim=4, lang_dim=3))
    other.load_state_dict(model.state_dict())
    assert torch.equal(other.traj_std, model.traj_std)


def test_gradients_reach_both_networks():
    data, dtw = toy_dataset()
    torch.manual_seed(0)
    model = DMEEncoder(small_config(data))
    c = build_constraints(dtw, data.demo_pair, data.train_demos, data.train_pairs, t_s=8.0, t_d=10.0)
    pos = torch.as_tensor(c.positives)
    pc = torch.as_tensor(data.pc_grid[c.pair_idx])
    bow = torch.as_tensor(data.bow[c.pair_idx])
    traj = torch.as_tensor(data.traj15[c.demo_idx])
    rows, cols = pos[:, 0], pos[:, 1]
    loss = hinge_loss(
        model.embed_pairs(pc[rows], bow[rows]),
        model.embed_trajs(traj),
        rows,
        cols,
        torch.as_tensor(c.dissimilar),
        torch.as_tensor(c.delta),
        negatives="all",
        margin_scale=0.2,
    )
    assert loss > 0  # an untrained model violates the margins of 14+
    loss.backward()
    for name, p in model.named_parameters():
        assert p.grad is not None and p.grad.abs().sum() > 0, name
    assert {n.split(".")[0] for n, _ in model.named_parameters()} == {
        "pc_layer",
        "lang_layer",
        "pair_layer",
        "pair_out",
        "traj_layers",
        "traj_out",
    }


# --------------------------------------------------------------------------- constraints (Eq. 4-2)


def test_optimal_demo_and_thresholds():
    # pair 0: demos 0, 1, 2 (demo 1 is the medoid); pair 1: demo 3 only; pair 2: demos 4, 5 (test)
    dtw = np.array(
        [
            [0, 2, 6, 7.99, 8, 30],
            [2, 0, 3, 10, 10.01, 30],
            [6, 3, 0, 20, 9, 30],
            [7.99, 10, 20, 0, 12, 30],
            [8, 10.01, 9, 12, 0, 1],
            [30, 30, 30, 30, 1, 0],
        ]
    )
    demo_pair = np.array([0, 0, 0, 1, 2, 2])
    assert optimal_demos(dtw, demo_pair, np.array([0, 1, 2])).tolist() == [1, 3, 4]
    assert optimal_demos(dtw, demo_pair, np.array([2]), demo_idx=np.array([5])).tolist() == [5]
    assert optimal_demos(dtw, demo_pair, np.array([2]), demo_idx=np.array([0, 1])).tolist() == [-1]

    # columns: demos 0-3 only, so pair 2 has no demonstration in this split
    c = build_constraints(dtw, demo_pair, demo_idx=np.arange(4), pair_idx=np.array([0, 1, 2]), t_s=8.0, t_d=10.0)
    assert c.optimal.tolist() == [1, 3, -1]
    # pair 0, optimal demo 1: row [2, 0, 3, 10]: similar < 8, dissimilar > 10 (10 is neither)
    assert c.similar[0].tolist() == [True, True, True, False]
    assert c.dissimilar[0].tolist() == [False, False, False, False]
    # pair 1, optimal demo 3: row [7.99, 10, 20, 0]
    assert c.similar[1].tolist() == [True, False, False, True]
    assert c.dissimilar[1].tolist() == [False, False, True, False]
    # a pair without demos has no constraint at all
    assert not c.similar[2].any() and not c.dissimilar[2].any()
    # positives: only pairs with a dissimilar demo, one row per similar demo
    assert c.positives.tolist() == [[1, 0], [1, 3]]
    assert c.n_triples == 2
    np.testing.assert_array_equal(c.delta, dtw[:4, :4].astype(np.float32))

    c = build_constraints(dtw, demo_pair, demo_idx=np.arange(6), pair_idx=np.array([2]), t_s=8.0, t_d=10.0)
    assert c.optimal.tolist() == [4]  # demos 4 and 5 tie on spread; the lower index wins
    assert c.similar[0].tolist() == [False, False, False, False, True, True]  # dtw[4] = [8, 10.01, 9, 12, 0, 1]
    assert c.dissimilar[0].tolist() == [False, True, False, True, False, False]


def test_build_constraints_refuses_bad_input():
    dtw = np.zeros((3, 3))
    with pytest.raises(ValueError, match=r"\(3, 3\)"):
        build_constraints(np.zeros((3, 4)), np.zeros(3, int), np.arange(3), np.arange(1), t_s=8.0, t_d=10.0)
    bad = dtw.copy()
    bad[1, 2] = np.nan
    with pytest.raises(ValueError, match=r"dtw\[1, 2\]"):
        build_constraints(bad, np.zeros(3, int), np.arange(3), np.arange(1), t_s=8.0, t_d=10.0)


# --------------------------------------------------------------------------- the hinge (Eq. 4-3, 4-4)


def _hand_case(sim_similar: float):
    """One pair embedding e1; demo 0 similar with sim ``sim_similar``; demos 1, 2 dissimilar."""
    pair_emb = torch.tensor([[1.0, 0.0]])
    traj_emb = torch.tensor([[sim_similar, 0.0], [4.0, 1.0], [1.0, 1.0]])  # sims: sim_similar, 4, 1
    delta = torch.tensor([[0.0, 11.0, 20.0], [11.0, 0.0, 5.0], [20.0, 5.0, 0.0]])
    dissimilar = torch.tensor([[False, True, True]])
    return pair_emb, traj_emb, torch.tensor([0]), torch.tensor([0]), dissimilar, delta


def test_hinge_is_zero_when_every_margin_holds_and_positive_otherwise():
    # margins needed: sim(0) >= 11 + 4 = 15 (demo 1) and sim(0) >= 20 + 1 = 21 (demo 2)
    for negatives in ("all", "most_violating"):
        assert hinge_loss(*_hand_case(21.0), negatives=negatives, margin_scale=0.2).item() == 0.0
        assert hinge_loss(*_hand_case(30.0), negatives=negatives, margin_scale=0.2).item() == 0.0
        assert hinge_loss(*_hand_case(14.5), negatives=negatives, margin_scale=0.2).item() > 0
    assert hinge_loss(*_hand_case(20.5), negatives="all", margin_scale=0.2).item() > 0
    # with alpha = 0.2 Equation 4-3 picks demo 1 (4 + 2.2 > 1 + 4), whose margin holds at
    # 20.5: the most violating demo is not the one with the largest hinge
    assert hinge_loss(*_hand_case(20.5), negatives="most_violating", margin_scale=0.2).item() == 0.0
    # "all": the mean over the dissimilar set; with sim 18: (0 + 3) / 2; with 10: (5 + 11) / 2
    assert hinge_loss(*_hand_case(18.0), negatives="all", margin_scale=0.2).item() == pytest.approx(1.5)
    assert hinge_loss(*_hand_case(10.0), negatives="all", margin_scale=0.2).item() == pytest.approx(8.0)


def test_most_violating_follows_equation_4_3():
    # scores sim + 0.2 * Delta: demo 1: 4 + 2.2 = 6.2; demo 2: 1 + 4 = 5.0 -> demo 1
    pair_emb, traj_emb, rows, cols, dissimilar, delta = _hand_case(10.0)
    sims = pair_emb @ traj_emb.T
    assert most_violating(sims, delta[cols], dissimilar[rows], 0.2).tolist() == [1]
    assert hinge_loss(
        pair_emb, traj_emb, rows, cols, dissimilar, delta, negatives="most_violating", margin_scale=0.2
    ).item() == pytest.approx(11 + 4 - 10)
    # a larger loss scale makes the far demo 2 the most violating: 4 + 11 = 15 < 1 + 20 = 21
    assert most_violating(sims, delta[cols], dissimilar[rows], 1.0).tolist() == [2]
    assert hinge_loss(
        pair_emb, traj_emb, rows, cols, dissimilar, delta, negatives="most_violating", margin_scale=1.0
    ).item() == pytest.approx(20 + 1 - 10)
    # the highest-similarity demo is not picked when it is not dissimilar
    assert most_violating(sims, delta[cols], torch.tensor([[False, False, True]]), 0.2).tolist() == [2]


def test_hinge_batches_rows_independently_and_skips_pairs_without_dissimilar():
    pair_emb, traj_emb, _, _, _, delta = _hand_case(10.0)
    pair_emb = pair_emb.repeat(3, 1)
    dissimilar = torch.tensor([[False, True, True], [False, False, False]])
    rows, cols = torch.tensor([0, 1, 0]), torch.tensor([0, 0, 0])
    per = hinge_loss(
        pair_emb, traj_emb, rows, cols, dissimilar, delta, reduction="none", negatives="all", margin_scale=0.2
    )
    assert per.tolist() == pytest.approx([8.0, 0.0, 8.0])
    # float 0/1 masks give the same as bool ones
    assert torch.equal(
        per,
        hinge_loss(
            pair_emb,
            traj_emb,
            rows,
            cols,
            dissimilar.float(),
            delta,
            reduction="none",
            negatives="all",
            margin_scale=0.2,
        ),
    )


def test_constraints_satisfied_counts_every_triple():
    rng = np.random.default_rng(3)
    D, P = 14, 5
    a = rng.uniform(0, 20, (D, D))
    dtw = (a + a.T) / 2
    np.fill_diagonal(dtw, 0)
    demo_pair = rng.integers(0, P, D)
    c = build_constraints(dtw, demo_pair, np.arange(D), np.arange(P), t_s=8.0, t_d=10.0)
    pair_emb = torch.as_tensor(rng.normal(0, 3, (P, 4)))
    traj_emb = torch.as_tensor(rng.normal(0, 3, (D, 4)))
    sims = (pair_emb @ traj_emb.T).numpy()
    ok = total = 0
    for i, j, k in itertools.product(range(P), range(D), range(D)):
        if c.similar[i, j] and c.dissimilar[i, k]:
            total += 1
            ok += sims[i, j] >= c.delta[j, k] + sims[i, k]
    assert total == c.n_triples > 0
    assert 0 < ok < total  # the case is not degenerate
    assert constraints_satisfied(pair_emb, traj_emb, c, chunk_size=3) == ok / total


# --------------------------------------------------------------------------- data and training


def test_encoder_data_from_processed_tables():
    pairs = pd.DataFrame({"split": ["train", "test", "train"]})
    demos = pd.DataFrame({"pair_id": [0, 0, 1, 2], "split": ["train", "train", "test", "train"]})
    ds = SimpleNamespace(
        pairs=pairs, demos=demos, pc_grid=np.zeros((3, 8)), bow=np.zeros((3, 4)), traj15=np.zeros((4, 15, 10))
    )
    data = EncoderData.from_processed(ds)
    assert data.train_pairs.tolist() == [0, 2] and data.test_pairs.tolist() == [1]
    assert data.train_demos.tolist() == [0, 1, 3] and data.test_demos.tolist() == [2]
    ds.demos = pd.DataFrame({"pair_id": [0, 0, 1, 2], "split": ["train", "test", "test", "train"]})
    with pytest.raises(ValueError, match="demo 1 is in split 'test' but its pair 0"):
        EncoderData.from_processed(ds)


def test_training_raises_the_share_of_satisfied_constraints(one_thread):
    data, dtw = toy_dataset()
    torch.manual_seed(0)
    model = DMEEncoder(small_config(data))
    logged = []
    out = train_encoder(
        model,
        data,
        dtw,
        encoder_training(iterations=300, batch_size=64, lr=3e-3, eval_every=100),
        seed=0,
        progress=False,
        log_fn=lambda metrics, step: logged.append((step, metrics)),
    )
    assert [s for s, _ in logged] == [0, 100, 200, 300]
    assert set(logged[0][1]) == {"train/loss", "train/constraints_satisfied", "test/loss", "test/constraints_satisfied"}
    before, after = logged[0][1], out["metrics"]
    assert out["train_triples"] > 0 and out["test_triples"] > 0
    assert before["train/constraints_satisfied"] < 0.5 < 0.95 < after["train/constraints_satisfied"]
    assert after["train/loss"] < 0.1 * before["train/loss"]
    # the families generalise: the held-out pairs improve too
    assert after["test/constraints_satisfied"] > before["test/constraints_satisfied"] + 0.3


def test_most_violating_training_also_learns(one_thread):
    data, dtw = toy_dataset(seed=1)
    torch.manual_seed(1)
    model = DMEEncoder(small_config(data))
    out = train_encoder(
        model,
        data,
        dtw,
        encoder_training(iterations=300, batch_size=64, lr=3e-3, eval_every=0, negatives="most_violating"),
        seed=0,
        progress=False,
    )
    first, last = out["history"][0], out["history"][-1]
    assert [h["step"] for h in out["history"]] == [0, 300]
    assert last["train/constraints_satisfied"] > first["train/constraints_satisfied"] + 0.4


def test_stop_ends_training_at_an_evaluation_exactly_as_a_shorter_run(one_thread):
    # early stopping: stop(step) is asked after every evaluation; the model is then the one a run of
    # that many steps leaves (batches depend on (seed, step) only), and the record says where it stopped
    data, dtw = toy_dataset(pairs_per_family=5)
    config = small_config(data, h_pc=8, h_lang=8, h_pair=8, h_traj1=8, h_traj2=8, embed_dim=4)
    kw = dict(progress=False, seed=3)
    asked = []

    def stop(step):
        asked.append(step)
        return step >= 8

    torch.manual_seed(0)
    stopped = DMEEncoder(config)
    out = train_encoder(
        stopped, data, dtw, encoder_training(iterations=20, batch_size=16, eval_every=4), stop=stop, **kw
    )
    torch.manual_seed(0)
    short = DMEEncoder(config)
    out_short = train_encoder(short, data, dtw, encoder_training(iterations=8, batch_size=16, eval_every=4), **kw)
    assert asked == [4, 8] and out["step"] == 8 and [h["step"] for h in out["history"]] == [0, 4, 8]
    for (name, a), (_, b) in zip(stopped.state_dict().items(), short.state_dict().items()):
        assert torch.equal(a, b), name
    assert out["history"] == out_short["history"]


def test_resume_from_checkpoint_equals_uninterrupted_run(tmp_path, one_thread):
    data, dtw = toy_dataset(pairs_per_family=5)
    settings = encoder_training(iterations=12, batch_size=16, eval_every=4, checkpoint_every=4)
    kw = dict(progress=False, seed=3)
    config = small_config(data, h_pc=8, h_lang=8, h_pair=8, h_traj1=8, h_traj2=8, embed_dim=4, dropout=0.2)

    torch.manual_seed(0)
    straight = DMEEncoder(config)
    out_straight = train_encoder(straight, data, dtw, settings, **kw)

    class Crash(Exception):
        pass

    def crash_at_8(metrics, step):
        if step == 8:
            raise Crash  # killed after the step-4 checkpoint, before the one at step 8

    ckpt = tmp_path / "encoder.pt"
    torch.manual_seed(0)
    with pytest.raises(Crash):
        train_encoder(DMEEncoder(config), data, dtw, settings, checkpoint_path=ckpt, log_fn=crash_at_8, **kw)
    assert ckpt.exists()
    torch.manual_seed(99)  # a fresh process: other weights, other RNG state
    resumed = DMEEncoder(config)
    rng_before = torch.get_rng_state()
    out_resumed = train_encoder(resumed, data, dtw, settings, checkpoint_path=ckpt, **kw)
    assert torch.equal(torch.get_rng_state(), rng_before)  # the caller's RNG is untouched

    for (name, a), (_, b) in zip(straight.state_dict().items(), resumed.state_dict().items()):
        assert torch.equal(a, b), name
    assert out_resumed["history"] == out_straight["history"]
    assert out_resumed["step"] == 12

    # a checkpoint from other settings is refused, naming the setting
    with pytest.raises(ConfigError, match="negatives"):
        train_encoder(
            DMEEncoder(config),
            data,
            dtw,
            dataclasses.replace(settings, negatives="most_violating"),
            checkpoint_path=ckpt,
            **kw,
        )


def test_train_encoder_refuses_data_without_a_training_sample():
    data, dtw = toy_dataset(pairs_per_family=3)
    model = DMEEncoder(small_config(data))
    with pytest.raises(ValueError, match="no training sample"):
        train_encoder(model, data, np.zeros_like(dtw), encoder_training(iterations=1), seed=0, progress=False)
