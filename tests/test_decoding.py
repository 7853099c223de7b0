"""MBR selection, the decodings of a generator, the pooled retrieval and the target verdict, on
hand-made inputs whose answers are known (still trajectories: DTW-MT = yaw difference / 3.75
degrees, doubled when the gripper differs; see tests/helpers/trajectories.py)."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from tests.helpers.params import decoder_config, evaluate_section, fold_settings
from trajsynth.config import load_config
from trajsynth.evaluation import fold_retrieval, methods
from trajsynth.evaluation.fold_scoring import chosen_generator, with_chosen
from trajsynth.evaluation.headline import COLUMNS, metric_checks, target_verdict
from trajsynth.evaluation.methods import CHOSEN
from trajsynth.inference import retrieval
from trajsynth.inference.decoding import Decoding, decode
from trajsynth.inference.selection import mbr_index, mbr_select, risk_matrix
from trajsynth.metrics import ALPHA_T, dtw_mt_matrix

from .helpers.trajectories import GRIPPER, still
from .test_published_numbers import FakeGenerator


def test_mbr_picks_the_medoid_of_a_hand_built_set():
    # yaws 0, 10, 20, 60, 65: summed distances (in units of 1/3.75) 155, 125, 115, 155, 170 -> 20
    cands = np.stack([still(y) for y in (0, 10, 20, 60, 65)])
    assert mbr_index(cands) == 2
    # the medoid, not the mean: with 0 moved to -100 (sums 225 at 10, 215 at 20, 255 at 60) it stays at 20
    cands = np.stack([still(y) for y in (-100, 10, 20, 60, 65)])
    assert mbr_index(cands) == 2


# A still trajectory 1 m from the part against one at the origin: 1 / ALPHA_T = 400/3 per cell
# (plus the yaw term), weighted exp(-4) each way under the published metric; yaw 7.5 deg = 2.
FAR = 1.0 / ALPHA_T


def test_mbr_risk_is_expert_weighted_so_a_far_candidate_does_not_win():
    far, near = still(0, position=(1.0, 0.0, 0.0)), still(10)
    cands, refs = np.stack([far, near]), np.stack([still(0), still(20)])
    # published risk: far 400/3 e^-4 + (400/3 + 16/3) e^-4 = 4.98, near 8/3 + 8/3 = 5.33: far wins
    published = dtw_mt_matrix(list(cands), list(refs), progress=False)
    np.testing.assert_allclose(published.sum(axis=1), [(2 * FAR + 16 / 3) * np.exp(-4), 16 / 3], rtol=1e-9)
    assert np.argmin(published.sum(axis=1)) == 0
    # the selection's risk weighs by the reference only (weight 1 at the origin): far pays 400/3 in full
    np.testing.assert_allclose(risk_matrix(cands, refs), [[FAR, FAR + 16 / 3], [8 / 3, 8 / 3]], rtol=1e-9)
    assert mbr_index(cands, refs) == 1
    # as its own references: the far one is a reference too, but its weight exp(-4) is squared,
    # so it adds only e^-8 * 400/3 = 0.045 to the others' 4 (yaw 0 vs 15); published, it would win
    cands = np.stack([far, still(0), still(15)])
    assert np.argmin(dtw_mt_matrix(list(cands), progress=False).sum(axis=1)) == 0  # 4.96 vs 6.44, 6.52
    assert mbr_index(cands) == 1  # 4 + 0.0447 (yaw 0) vs 4 + 0.0460 (yaw 15) vs 269.3 (far)
    np.testing.assert_allclose(risk_matrix(cands)[1], [np.exp(-8) * FAR, 0.0, 4.0], rtol=1e-9)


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
    rows, w = retrieval.raw_feature_neighbours(np.array([[2.0, 0.0]]), train, 2, temperature=0.1)
    assert rows.tolist() == [[0, 2]]  # cosine 1, then 1/sqrt(2); the query's own norm changes nothing
    np.testing.assert_allclose(w, [[1.0, np.exp((1 / np.sqrt(2) - 1) / 0.1)]])
    with pytest.raises(ValueError, match="pool_temperature"):
        retrieval.raw_feature_neighbours(np.array([[2.0, 0.0]]), train, 2, temperature=0.0)


def test_pool_medoid_weighs_each_member():
    dtw = np.array([[abs(a - b) / 3.75 for b in (0, 10, 40)] for a in (0, 10, 40)])
    assert retrieval.pool_medoid(np.array([0, 1, 2]), np.ones(3) / 3, dtw) == 1
    assert retrieval.pool_medoid(np.array([2, 0]), np.array([0.9, 0.1]), dtw) == 2


def test_pool_mbr_pick_weighs_each_member_under_the_selection_risk():
    pool = np.stack([still(0), still(10), still(40)])  # summed yaw gaps 50, 40, 70: the middle one
    assert retrieval.pool_mbr_pick(pool, np.ones(3) / 3) == 1
    assert retrieval.pool_mbr_pick(pool, np.array([0.1, 0.0, 0.9])) == 2  # 0.9 * 40 at yaw 0 vs 0.1 * 40 at 40
    # a member 1 m out: the published medoid is that member (2.44 + 2.49 against 5.11 and 5.16),
    # the expert-weighted pick the yaw-0 demonstration at the part (2.67 + 0.045 against 2.67 + 0.046)
    pool = np.stack([still(0, position=(1.0, 0.0, 0.0)), still(0), still(10)])
    w = np.ones(3) / 3
    assert retrieval.pool_medoid(np.arange(3), w, dtw_mt_matrix(list(pool), progress=False)) == 0
    assert retrieval.pool_mbr_pick(pool, w) == 1


def _table(rows):
    return pd.DataFrame(rows, columns=COLUMNS)


def _long_val(rows):
    return pd.DataFrame(
        [(p, m, pr, k, v) for m, pr, k, values in rows for p, v in enumerate(values)],
        columns=["pair_id", "method", "protocol", "metric", "value"],
    )


def test_the_generator_chosen_is_the_folds_own_validation_best_on_the_headline_metric():
    val = _long_val(
        [
            ("rnn_mdn_full", "fair", "dtw_mt_expert", [12.0, 12.0]),
            ("rnn_mdn_none_mbr", "fair", "dtw_mt_expert", [10.0, 10.0]),  # ties with full_mbr: not the first name
            ("rnn_mdn_full_mbr", "fair", "dtw_mt_expert", [9.0, 11.0]),
            ("rnn_mdn_guided", "fair", "dtw_mt_expert", [20.0, 20.0]),
            ("rnn_mdn_guided", "fair", "dtw_mt", [1.0, 1.0]),  # best on the published metric: not read
            ("rnn_mdn_none", "thesis", "dtw_mt_expert", [0.0, 0.0]),  # another protocol: not read
            ("raw_pool_mbr", "fair", "dtw_mt_expert", [8.0, 8.0]),  # never a baseline
        ]
    )
    assert chosen_generator(val) == "rnn_mdn_full_mbr"
    both = with_chosen(val, "rnn_mdn_full_mbr")
    assert len(both) == len(val) + 2 and both.iloc[: len(val)].equals(val)
    copy = both[both.method == CHOSEN].drop(columns="method").reset_index(drop=True)
    orig = val[val.method == "rnn_mdn_full_mbr"].drop(columns="method").reset_index(drop=True)
    pd.testing.assert_frame_equal(copy, orig)


# method: dtw_mt_expert, dtw_mt, interaction translation (cm), rotation (deg)
VERDICT_MEANS = {
    "generator_chosen": (8.5, 6.8, 2.5, 20.0),
    "rnn_mdn_full": (5.0, 4.0, 1.0, 10.0),  # better, but not the one the folds chose: not judged
    "raw_pool_mbr": (10.0, 7.5, 2.5, 25.0),  # best retrieval (and competitor) on dtw_mt_expert
    "random_replay_rmbr": (10.5, 7.0, 4.0, 30.0),  # best competitor on the published dtw_mt
    "raw_feature_nn": (12.0, 9.0, 1.0, 5.0),  # best interaction of retrieval: not the baseline for it
    "stand_still": (30.0, 20.0, 20.0, 40.0),  # not a competitor
}


def _verdict_table(means=VERDICT_MEANS, expert_diff=(-1.5, -2.0, -1.0), published_diff=(-0.2, -0.4, -0.05)):
    names = ("dtw_mt_expert", "dtw_mt", "interaction_translation_cm", "interaction_rotation_deg")
    rows = [(m, "fair", k, v, v - 1, v + 1, 5, 100) for m, vals in means.items() for k, v in zip(names, vals)]
    rows += [
        ("generator_chosen", "fair", "dtw_mt_expert_paired_diff", *expert_diff, 5, 100),
        ("generator_chosen", "fair", "dtw_mt_paired_diff", *published_diff, 5, 100),
        ("same_pair", "fair", "interaction_translation_cm", 2.0, 1.5, 2.5, 5, 90),
        ("generator_chosen", "thesis", "dtw_mt_expert", 100.0, 99, 101, 5, 100),  # another protocol
    ]
    present = {(r[0], r[2]) for r in rows}
    rows += [(m, "fair", k, v, v, v, 5, 100) for (m, k), v in HONEST.items() if (m, k) not in present]  # the floors
    return _table(rows)


def test_target_verdict_on_a_hand_made_table():
    v = target_verdict(_verdict_table())
    assert set(v) == {
        "model",
        "protocol",
        "dtw_mt_expert",
        "dtw_mt",
        "interaction_translation_cm",
        "interaction_rotation_deg",
        "met",
        "metric_checks",
    }
    assert v["model"] == "generator_chosen" and v["protocol"] == "fair"
    head = v["dtw_mt_expert"]
    assert head["competitor"] == "raw_pool_mbr" and head["model"] == 8.5 and head["competitor_mean"] == 10.0
    assert head["reduction"] == pytest.approx(0.15) and head["paired_diff"] == -1.5
    assert head["paired_ci"] == [-2.0, -1.0] and head["met"] is True and head["stretch_met"] is True
    assert "vs_control" not in head  # no control row in this table: nothing said
    with_control = _verdict_table()
    with_control.loc[len(with_control)] = [
        "generator_chosen",
        "fair",
        "dtw_mt_expert_vs_control_paired_diff",
        -2.0,
        -2.5,
        -1.5,
        5,
        100,
    ]
    assert target_verdict(with_control)["dtw_mt_expert"]["vs_control"] == {
        "control": "random_replay_rmbr",
        "paired_diff": -2.0,
        "paired_ci": [-2.5, -1.5],
    }
    pub = v["dtw_mt"]  # its own competitor: the control, best on this metric
    assert pub["competitor"] == "random_replay_rmbr" and pub["competitor_mean"] == 7.0
    assert pub["reduction"] == pytest.approx(1 - 6.8 / 7.0) and pub["paired_ci"] == [-0.4, -0.05]
    assert pub["met"] is True and pub["stretch_met"] is False  # 2.9% lower: below 0 but short of 10%
    trans = v["interaction_translation_cm"]
    assert trans == {
        "retrieval": "raw_pool_mbr",
        "model": 2.5,
        "retrieval_mean": 2.5,
        "met": True,  # no worse: equal passes
        "same_pair": 2.0,
        "stretch_met": False,  # 2.5 cm, people differ by 2.0
    }
    rot = v["interaction_rotation_deg"]
    assert rot == {"retrieval": "raw_pool_mbr", "model": 20.0, "retrieval_mean": 25.0, "met": True}
    assert v["met"] is True
    assert v["metric_checks"]["best_retrieval"] == "raw_pool_mbr"


@pytest.mark.parametrize(
    "change, failed",
    [
        ({"expert_diff": (-1.5, -2.0, 0.1)}, "dtw_mt_expert"),  # interval reaches above 0
        ({"published_diff": (-0.2, -0.4, 0.0)}, "dtw_mt"),  # interval touches 0: not below it
        ({"means": {**VERDICT_MEANS, "generator_chosen": (8.5, 6.8, 2.51, 20.0)}}, "interaction_translation_cm"),
        ({"means": {**VERDICT_MEANS, "generator_chosen": (8.5, 6.8, 2.5, 25.1)}}, "interaction_rotation_deg"),
    ],
)
def test_target_verdict_fails_when_any_part_fails(change, failed):
    v = target_verdict(_verdict_table(**change))
    assert v[failed]["met"] is False and v["met"] is False
    parts = ("dtw_mt_expert", "dtw_mt", "interaction_translation_cm", "interaction_rotation_deg")
    assert all(v[k]["met"] for k in parts if k != failed)


def test_target_verdict_stretch_on_interaction_and_reduction():
    v = target_verdict(_verdict_table(means={**VERDICT_MEANS, "generator_chosen": (9.1, 6.8, 1.9, 20.0)}))
    assert v["interaction_translation_cm"]["stretch_met"] is True  # within same_pair's 2.0 cm
    assert v["dtw_mt_expert"]["met"] is True and v["dtw_mt_expert"]["stretch_met"] is False  # 9% lower


# headline means of the gaming floors on an honest metric: each at or below chance
HONEST = {
    ("chance", "dtw_mt_expert"): 30.0,
    ("hover_far", "dtw_mt_expert"): 60.0,
    ("raw_pool_mbr", "dtw_mt_expert"): 10.0,
    ("dme_nn", "dtw_mt_expert"): 12.0,
    ("raw_pool_mbr_x2", "dtw_mt_expert"): 25.0,
    ("raw_pool_mbr_x3", "dtw_mt_expert"): 40.0,
    ("stand_still", "dtw_mt_expert"): 20.0,
    ("stand_still_far", "dtw_mt_expert"): 55.0,
    ("chance", "success"): 0.05,
    ("hover_far", "success"): 0.0,
    ("stand_still", "success"): 0.05,  # equal to chance: not above it
}


def _checks_table(means):
    return _table([(m, "fair", k, v, v, v, 5, 100) for (m, k), v in means.items()])


def test_metric_checks_pass_an_honest_table():
    c = metric_checks(_checks_table(HONEST))
    assert c["best_retrieval"] == "raw_pool_mbr" and c["gamed"] is False
    assert set(c) == {
        "best_retrieval",
        "hover_far_beats_chance",
        "raw_pool_mbr_x2_beats_raw_pool_mbr",
        "raw_pool_mbr_x3_beats_raw_pool_mbr",
        "stand_still_beats_best_retrieval",
        "stand_still_far_beats_best_retrieval",
        "success_hover_far_above_chance",
        "success_stand_still_above_chance",
        "gamed",
    }
    assert not any(v for k, v in c.items() if k != "best_retrieval")


@pytest.mark.parametrize(
    "key, value, flag",
    [
        (("hover_far", "dtw_mt_expert"), 3.0, "hover_far_beats_chance"),  # what the published DTW-MT allows
        (("raw_pool_mbr_x2", "dtw_mt_expert"), 9.9, "raw_pool_mbr_x2_beats_raw_pool_mbr"),
        (("raw_pool_mbr_x3", "dtw_mt_expert"), 9.9, "raw_pool_mbr_x3_beats_raw_pool_mbr"),
        (("stand_still", "dtw_mt_expert"), 9.9, "stand_still_beats_best_retrieval"),
        (("stand_still_far", "dtw_mt_expert"), 9.9, "stand_still_far_beats_best_retrieval"),
        (("hover_far", "success"), 0.06, "success_hover_far_above_chance"),
        (("stand_still", "success"), 0.06, "success_stand_still_above_chance"),
    ],
)
def test_metric_checks_flag_each_gaming_floor(key, value, flag):
    c = metric_checks(_checks_table({**HONEST, key: value}))
    assert c[flag] is True and c["gamed"] is True
    assert [k for k, v in c.items() if v is True and k != "gamed"] == [flag]  # that one alone


def test_metric_checks_refuse_a_table_without_a_floor():
    """A missing floor must not read as "not gamed" (every comparison with NaN is False)."""
    means = {k: v for k, v in HONEST.items() if k[0] != "hover_far"}
    with pytest.raises(ValueError, match="no hover_far row"):
        metric_checks(_checks_table(means))


def test_the_far_floors_go_straight_up_from_a_start_at_the_part():

    start = np.zeros((2, 10))
    start[:, 0], start[:, 9] = 1.0, 1.0
    start[1, 3:6] = [0.0, 0.3, 0.4]
    out = methods.pushed_out(start)
    np.testing.assert_allclose(out[:, 3:6], [[0, 0, 1.0], [0, 0.6, 0.8]])
    np.testing.assert_allclose(methods.hover_far(1, 3, np.zeros(3))[0, :, 3:6], [[0, 0, 1.0]] * 3)


def test_the_report_names_the_folds_choices_and_the_verdict(tmp_path):
    from trajsynth.io import write_json
    from trajsynth.report.build import generator_section, how_it_answers

    evaluate = evaluate_section(decodings=load_config("crossval").evaluate.decodings)  # params.yaml's decodings
    table = _verdict_table()
    table.loc[table.method == "rnn_mdn_full", "method"] = "rnn_mdn_full_mbr"
    table = pd.concat(
        [table, _table([("rnn_mdn_full_mbr", "fair", "dtw_mt_expert_paired_diff", -5.0, -5.5, -4.5, 5, 100)])],
        ignore_index=True,
    )
    val = _table(
        [
            ("rnn_mdn_full_mbr", "fair", "dtw_mt_expert", 9.5, 8, 10, 5, 40),
            ("generator_chosen", "fair", "dtw_mt_expert", 9.5, 8, 10, 5, 40),
        ]
    )
    assert generator_section(tmp_path, evaluate) is None  # nothing to report yet
    table.to_csv(tmp_path / "headline.csv", index=False)
    val.to_csv(tmp_path / "validation.csv", index=False)
    target = target_verdict(table)
    target["folds"] = {"0": {"generator_chosen": "rnn_mdn_full_mbr"}, "1": {"generator_chosen": "rnn_mdn_none"}}
    write_json(tmp_path / "target.json", target)
    s = generator_section(tmp_path, evaluate)
    text = " ".join(s.text)
    assert "(fold 0: rnn_mdn_full_mbr, fold 1: rnn_mdn_none)" in text
    assert (
        "on dtw_mt_expert, against raw_pool_mbr (10.00): 8.50, 15.0% lower, paired difference -1.50 [-2.00, -1.00] "
        "(target: interval below 0): **met**" in text
    )
    assert "on the published dtw_mt, against random_replay_rmbr (7.00): 6.80, 2.9% lower" in text
    assert "2.5 cm from the expert's against 2.5 cm for raw_pool_mbr (target: no worse): **met**" in text
    ((title, t),) = s.tables
    assert t.index.tolist() == ["generator_chosen", "rnn_mdn_full_mbr", "raw_pool_mbr", "random_replay_rmbr"]
    assert t.loc["generator_chosen", "how it answers"] == "each fold's validation choice"
    assert t.loc["raw_pool_mbr", "how it answers"] == "competitor"
    f = evaluate.flow  # the flow makes its own start: its rows name no start
    assert how_it_answers("flow_rmbr", evaluate) == (
        f"whole-trajectory flow on raw features; of {f.rmbr_candidates} samples "
        "the one the retrieved pool agrees with most"
    )
    mbr = next(d for d in evaluate.decodings if d.name == "mbr")
    assert t.loc["rnn_mdn_full_mbr", "how it answers"] == (
        f"DME embedding + start pose: the medoid of {mbr.n_candidates} samples (minimum Bayes risk among them), "
        "from the DME neighbour's start"
    )
    assert t.loc["rnn_mdn_full_mbr", "validation dtw_mt_expert"] == "9.50 [8.00, 10.00]"
    assert t.loc["generator_chosen", "test dtw_mt_expert"] == "8.50 [7.50, 9.50]"
    assert t.loc["generator_chosen", "minus raw_pool_mbr"] == "-1.50 [-2.00, -1.00]"
    assert t.loc["rnn_mdn_full_mbr", "minus raw_pool_mbr"] == "-5.00 [-5.50, -4.50]"
    assert t.loc["raw_pool_mbr", "minus raw_pool_mbr"] == ""
    # an old target.json (before the headline metric) is not read
    write_json(tmp_path / "target.json", {"model": "rnn_mdn_full_mbr", "dtw_mt_paired_diff": {}})
    assert generator_section(tmp_path, evaluate) is None


def _guided_generator(steps=5):
    import torch

    from trajsynth.inference.generator import Generator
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

    # pairs 0 and 1 are identical in words and grid; pair 2 is far: each pair's pick is from another pair
    traj = np.stack([still(0), still(10), still(20), still(30), still(40), still(50)])
    demos = pd.DataFrame({"pair_id": [0, 0, 1, 1, 2, 2]})
    ds = SimpleNamespace(
        traj25=traj,
        traj15=traj,  # the pool pick reads the 15-waypoint trajectories
        demos=demos,
        pc_grid=np.array([[1.0, 0.0], [1.0, 0.0], [0.0, 1.0]]),
        bow=np.array([[1.0], [1.0], [1.0]]),
    )
    s = fold_settings(pool_pairs=1)
    picks = fold_retrieval.leave_pair_out_picks(ds, np.arange(6), np.array([0, 1, 2]), s)
    assert (demos.pair_id.to_numpy()[picks] != demos.pair_id.to_numpy()).all()
    assert picks.tolist() == [2, 2, 0, 0, 0, 0]  # 0 <-> 1 (their twin), 2 -> pair 0 (tie with 1: the lower row)
