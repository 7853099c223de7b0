"""MBR selection, the decodings of a generator, the pooled retrieval and the target verdict, on
hand-made inputs whose answers are known (still trajectories: DTW-MT = yaw difference / 3.75
degrees, doubled when the gripper differs; see tests/helpers/trajectories.py)."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from tests.helpers.params import decoder_config
from trajsynth.evaluation import methods
from trajsynth.evaluation.decoding import Decoding, decode
from trajsynth.evaluation.headline import COLUMNS, best_generator, target_verdict
from trajsynth.evaluation.selection import mbr_index, mbr_select

from .helpers.trajectories import GRIPPER, still
from .test_published_numbers import FakeGenerator


def test_mbr_picks_the_medoid_of_a_hand_built_set():
    # yaws 0, 10, 20, 60, 65: summed distances (in units of 1/3.75) 155, 125, 115, 155, 170 -> 20
    cands = np.stack([still(y) for y in (0, 10, 20, 60, 65)])
    assert mbr_index(cands) == 2
    # the medoid, not the mean: with 0 moved to -100 (sums 225 at 10, 215 at 20, 255 at 60) it stays at 20
    cands = np.stack([still(y) for y in (-100, 10, 20, 60, 65)])
    assert mbr_index(cands) == 2


def test_mbr_against_references_and_their_weights():
    cands = np.stack([still(0), still(30), still(60)])
    refs = np.stack([still(25), still(55)])
    assert mbr_index(cands, refs) == 1  # (80, 30, 40) / 3.75
    assert mbr_index(cands, refs, np.array([1.0, 0.0])) == 1  # only 25 counts: 30 is nearest
    assert mbr_index(cands, refs, np.array([0.0, 1.0])) == 2  # only 55 counts
    assert mbr_index(cands, refs, np.array([0.9, 0.1])) == 1
    # a gripper mismatch doubles a distance: against 35 (hold), 30 (open) is 2 * 5 off, 40 (hold) 5
    cands = np.stack([still(30), still(40, gripper="hold")])
    assert mbr_index(cands, np.stack([still(35, gripper="hold")])) == 1


def test_mbr_select_answers_each_pair_from_its_own_sets():
    a = [np.stack([still(y) for y in (0, 10, 20)]), np.stack([still(y) for y in (50, 5, 8)])]
    refs = [np.stack([still(0)]), np.stack([still(0), still(1)])]
    out = mbr_select(a, refs, [np.ones(1), np.array([0.5, 0.5])])
    np.testing.assert_array_equal(out, np.stack([still(0), still(5)]))
    np.testing.assert_array_equal(mbr_select(a), np.stack([still(10), still(8)]))  # sums (87, 48, 45) / 3.75


def test_mbr_refuses_what_it_cannot_choose_from():
    with pytest.raises(ValueError, match="candidates and references"):
        mbr_index(np.zeros((0, 5, 10)))
    with pytest.raises(ValueError, match="one per reference"):
        mbr_index(np.stack([still(0)]), np.stack([still(0), still(1)]), np.ones(3))
    with pytest.raises(ValueError, match="2 candidate sets but 1 reference"):
        mbr_select([still(0)[None], still(1)[None]], [still(0)[None]])


@pytest.mark.parametrize(
    "field, value, message",
    [
        ("start", "expert", "start must be one of"),
        ("selection", "best", "selection must be one of"),
        ("n_candidates", 0, "n_candidates must be >= 1"),
    ],
)
def test_a_decoding_refuses_unknown_settings(field, value, message):
    with pytest.raises(ValueError, match=message):
        Decoding("x", **{field: value})


def test_decode_returns_samples_or_the_chosen_one():
    gen = FakeGenerator("full", steps=5)
    start = still(0, gripper="close")[:1]  # (1, 10)
    samples = decode(gen, Decoding("all", n_candidates=3), np.zeros((1, 2)), start, [], [], bias=0.5, seed=3)
    assert samples.shape == (1, 3, 5, 10)  # all of them, scored as a set
    assert gen.calls[-1]["first_gripper"].tolist() == [GRIPPER["close"]] and gen.calls[-1]["seed"] == 3
    one = decode(
        gen, Decoding("self", selection="self", n_candidates=3), np.zeros((1, 2)), start, [], [], bias=0.5, seed=3
    )
    np.testing.assert_allclose(one, still(15, steps=5, gripper="close")[None], atol=1e-12)  # 7.5, 15, 22.5
    pool = decode(
        gen,
        Decoding("pool", selection="pool", n_candidates=3),
        np.zeros((1, 2)),
        start,
        [np.stack([still(25, steps=5, gripper="close")])],
        [np.ones(1)],
        bias=0.5,
        seed=3,
    )
    np.testing.assert_allclose(pool, still(22.5, steps=5, gripper="close")[None], atol=1e-12)


def test_raw_feature_neighbours_and_their_weights():
    train = np.array([[1.0, 0.0], [0.0, 1.0], [1.0, 1.0]])
    rows, w = methods.raw_feature_neighbours(np.array([[2.0, 0.0]]), train, 2, temperature=0.1)
    assert rows.tolist() == [[0, 2]]  # cosine 1, then 1/sqrt(2); the query's own norm changes nothing
    np.testing.assert_allclose(w, [[1.0, np.exp((1 / np.sqrt(2) - 1) / 0.1)]])
    with pytest.raises(ValueError, match="pool_temperature"):
        methods.raw_feature_neighbours(np.array([[2.0, 0.0]]), train, 2, temperature=0.0)


def test_pool_medoid_weighs_each_member():
    dtw = np.array([[abs(a - b) / 3.75 for b in (0, 10, 40)] for a in (0, 10, 40)])
    assert methods.pool_medoid(np.array([0, 1, 2]), np.ones(3) / 3, dtw) == 1
    assert methods.pool_medoid(np.array([2, 0]), np.array([0.9, 0.1]), dtw) == 2


def _table(rows):
    return pd.DataFrame(rows, columns=COLUMNS)


def test_the_deployed_generator_is_chosen_on_validation():
    val = _table(
        [
            ("rnn_mdn_full", "fair", "dtw_mt", 12.0, 11, 13, 5, 40),
            ("rnn_mdn_full_mbr", "fair", "dtw_mt", 10.0, 9, 11, 5, 40),
            ("rnn_mdn_none_mbr", "fair", "dtw_mt", 10.0, 9, 11, 5, 40),
            ("raw_pool_mbr", "fair", "dtw_mt", 8.0, 7, 9, 5, 40),
            ("rnn_mdn_full_mbr", "fair", "accuracy", 0.1, 0, 1, 5, 40),
        ]
    )
    assert best_generator(val) == "rnn_mdn_full_mbr"  # never a baseline; the first of a tie


def _scores(model, nn, pool):
    rows = []
    for name, (dtw, a, i) in {"rnn_mdn_full_mbr": model, "raw_feature_nn": nn, "raw_pool_mbr": pool}.items():
        rows += [
            (name, "fair", "dtw_mt", dtw, dtw - 1, dtw + 1, 5, 100),
            (name, "fair", "accuracy", a, 0, 1, 5, 100),
            (name, "fair", "interaction_translation_cm", i, 0, 9, 5, 100),
        ]
    return rows


def test_target_verdict_against_both_baselines():
    rows = _scores(model=(8.9, 0.60, 3.0), nn=(10.0, 0.50, 3.5), pool=(8.0, 0.65, 2.0))
    rows += [
        ("rnn_mdn_full_mbr", "fair", "dtw_mt_paired_diff_nn", -1.0, -1.5, -0.5, 5, 100),
        ("rnn_mdn_full_mbr", "fair", "dtw_mt_paired_diff", 1.0, 0.5, 1.5, 5, 100),
    ]
    val = _table([("rnn_mdn_full_mbr", "fair", "dtw_mt", 9.0, 8, 10, 5, 40)])
    v = target_verdict(_table(rows), val)
    assert v["model"] == "rnn_mdn_full_mbr"
    nn = v["dtw_mt_paired_diff_nn"]
    assert nn["baseline"] == "raw_feature_nn" and nn["reduction"] == pytest.approx(0.11)
    assert nn["accuracy_gain"] == pytest.approx(0.1) and nn["interaction_translation_cm_diff"] == pytest.approx(-0.5)
    assert nn["paired_ci"] == [-1.5, -0.5] and nn["met"] is True
    strict = v["dtw_mt_paired_diff"]
    assert strict["baseline"] == "raw_pool_mbr" and strict["reduction"] == pytest.approx(1 - 8.9 / 8.0)
    assert strict["met"] is False


@pytest.mark.parametrize(
    "model, ci_high",
    [
        ((9.1, 0.60, 3.0), -0.5),  # 9% lower: short of 10%
        ((8.9, 0.54, 3.0), -0.5),  # accuracy +4 points
        ((8.9, 0.60, 3.6), -0.5),  # interaction error worse
        ((8.9, 0.60, 3.0), 0.1),
    ],
)  # interval reaches 0
def test_target_verdict_fails_when_any_condition_fails(model, ci_high):
    rows = _scores(model=model, nn=(10.0, 0.50, 3.5), pool=(11.0, 0.4, 4.0))
    rows += [
        ("rnn_mdn_full_mbr", "fair", m, -1.0, -1.5, ci_high, 5, 100)
        for m in ("dtw_mt_paired_diff_nn", "dtw_mt_paired_diff")
    ]
    val = _table([("rnn_mdn_full_mbr", "fair", "dtw_mt", 9.0, 8, 10, 5, 40)])
    assert target_verdict(_table(rows), val)["dtw_mt_paired_diff_nn"]["met"] is False


def test_the_report_names_the_deployed_generator_and_the_verdict(tmp_path):
    from trajsynth.io import write_json
    from trajsynth.report.build import generator_section

    rows = _scores(model=(8.9, 0.60, 3.0), nn=(10.0, 0.50, 3.5), pool=(8.2, 0.65, 2.0))
    rows += [
        ("rnn_mdn_full_mbr", "fair", "dtw_mt_paired_diff_nn", -1.1, -1.5, -0.5, 5, 100),
        ("rnn_mdn_full_mbr", "fair", "dtw_mt_paired_diff", 0.9, 0.5, 1.5, 5, 100),
    ]
    table = _table(rows)
    val = _table([("rnn_mdn_full_mbr", "fair", "dtw_mt", 9.5, 8, 10, 5, 40)])
    assert generator_section(tmp_path) is None  # nothing to report yet
    table.to_csv(tmp_path / "headline.csv", index=False)
    val.to_csv(tmp_path / "validation.csv", index=False)
    write_json(tmp_path / "target.json", target_verdict(table, val))
    s = generator_section(tmp_path)
    text = " ".join(s.text)
    assert "**rnn_mdn_full_mbr**" in text and "11.0% lower" in text and "target met" in text
    assert "raw_pool_mbr, 8.20): 8.90, 8.5% higher" in text and "target not met" in text
    ((title, t),) = s.tables
    assert t.index.tolist() == ["rnn_mdn_full_mbr", "raw_feature_nn", "raw_pool_mbr"]
    assert t.loc["rnn_mdn_full_mbr", "validation DTW-MT"] == "9.50 [8.00, 10.00]"
    assert t.loc["rnn_mdn_full_mbr", "minus raw_feature_nn"] == "-1.10 [-1.50, -0.50]"
    assert t.loc["rnn_mdn_full_mbr", "how it answers"].startswith("DME embedding + start pose: the medoid of 30")


def _guided_generator(steps=5):
    import torch

    from trajsynth.evaluation.synthesis import Generator
    from trajsynth.models.decoder import TrajectoryDecoder

    torch.manual_seed(0)
    model = TrajectoryDecoder(
        decoder_config(hidden_size=8, num_layers=1, n_mix_trans=2, n_mix_rot=2, context_dim=2 + 7 + steps * 10)
    )
    return Generator(model.eval(), "full", np.zeros(7), np.full(7, 0.1), steps=steps, guided=True)


def test_the_guided_decoder_reads_its_retrieved_trajectory():
    gen = _guided_generator()
    emb, pose = np.zeros((1, 2)), still(0)[:1, 3:10]
    a = gen.generate(emb, pose, [0], n_samples=2, bias=0.0, seed=1, guide=still(0)[None])
    again = gen.generate(emb, pose, [0], n_samples=2, bias=0.0, seed=1, guide=still(0)[None])
    moved = np.array(still(0), copy=True)
    moved[:, 3] = np.linspace(0.0, 0.3, 5)  # the guide moves 30 cm along x
    b = gen.generate(emb, pose, [0], n_samples=2, bias=0.0, seed=1, guide=moved[None])
    np.testing.assert_array_equal(a, again)
    assert np.abs(a - b).max() > 1e-6  # same seed, another guide: another trajectory
    # the guide enters as normalised offsets: x steps of 7.5 cm / std 0.1
    np.testing.assert_allclose(gen.guide_features(moved[None]).reshape(5, 10)[1:, 3], 0.075 / 0.1, rtol=1e-6)


def test_a_guide_goes_only_to_a_guided_decoder():
    gen = _guided_generator()
    with pytest.raises(ValueError, match="needs a guide"):
        gen.generate(np.zeros((1, 2)), still(0)[:1, 3:10], [0], n_samples=1, bias=0.0, seed=0)
    with pytest.raises(ValueError, match=r"a guide is \(n, 5, 10\)"):
        gen.guide_features(np.zeros((1, 4, 10)))


def test_training_guides_never_come_from_the_demonstrations_own_pair():
    from types import SimpleNamespace

    from trajsynth.evaluation import crossval

    # pairs 0 and 1 are identical in words and grid; pair 2 is far: each pair's pick is from another pair
    traj = np.stack([still(0), still(10), still(20), still(30), still(40), still(50)])
    demos = pd.DataFrame({"pair_id": [0, 0, 1, 1, 2, 2]})
    dtw = np.array([[abs(a - b) / 3.75 for b in range(0, 60, 10)] for a in range(0, 60, 10)])
    ds = SimpleNamespace(
        traj25=traj,
        demos=demos,
        pc_grid=np.array([[1.0, 0.0], [1.0, 0.0], [0.0, 1.0]]),
        bow=np.array([[1.0], [1.0], [1.0]]),
    )
    s = crossval.FoldSettings(
        encoder=None, encoder_training=None, decoder=None, decoder_training=None, loss_weights=None, pool_pairs=1
    )
    picks = crossval.leave_pair_out_picks(ds, dtw, np.arange(6), np.array([0, 1, 2]), s)
    assert (demos.pair_id.to_numpy()[picks] != demos.pair_id.to_numpy()).all()
    assert picks.tolist() == [2, 2, 0, 0, 0, 0]  # 0 <-> 1 (their twin), 2 -> pair 0 (tie with 1: the lower row)
