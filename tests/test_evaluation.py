"""The cross-validated evaluation on hand-made inputs: floors and ceilings, the interaction
metric, groups and folds, intervals, the headline table, and the fair protocol's promise."""

from __future__ import annotations

import dataclasses

import numpy as np
import pandas as pd
import pytest
from scipy.spatial.transform import Rotation

from trajsynth.data.groups import export_groups, grouped_folds, validation_split
from trajsynth.evaluation import crossval, folds, methods
from trajsynth.evaluation.crossval import fair_answers, fit_fold, run_fold
from trajsynth.evaluation.folds import FoldSplit
from trajsynth.evaluation.headline import COLUMNS, RETRIEVAL, best_of, headline_table
from trajsynth.evaluation.scoring import score_method, score_set
from trajsynth.evaluation.statistics import mean_ci, paired_difference_ci
from trajsynth.inference import retrieval
from trajsynth.inference.decoding import Decoding
from trajsynth.metrics import dtw_mt, dtw_mt_matrix
from trajsynth.metrics.interaction import gripper_agreement, interaction_error, interaction_index

from .helpers.fold_data import line, tiny_dataset, tiny_settings
from .helpers.params import flow_section

# ----------------------------------------------------------------------------- interaction metric


def test_interaction_pose_is_the_waypoint_closest_to_the_part():
    a = line([0.3, 0, 0], [-0.1, 0, 0], T=5)  # passes x = 0.0 at index 3
    assert interaction_index(a) == 3


def test_interaction_error_by_hand():
    expert = line([0.2, 0, 0], [0.0, 0, 0], T=5)  # interaction pose (0, 0, 0), identity
    turned = Rotation.from_euler("z", 30, degrees=True).as_quat()
    other = line([0.2, 0.03, 0.04], [0.0, 0.03, 0.04], T=5, quat=turned)  # 5 cm off, turned 30 degrees
    trans, rot = interaction_error(other[None], expert[None])
    assert trans[0] == pytest.approx(5.0) and rot[0] == pytest.approx(30.0)
    # a stand-still start far from the part is judged by where it stands
    still = np.repeat(expert[:1], 5, axis=0)
    trans, _ = interaction_error(still[None], expert[None])
    assert trans[0] == pytest.approx(20.0)


def test_gripper_agreement_by_hand():
    e = line([0, 0, 0], [0.1, 0, 0], T=4)
    g = e.copy()
    g[2:, :3] = [0, 1, 0]  # two of four waypoints closed instead of open
    assert gripper_agreement(g[None], e[None])[0] == 0.5
    assert gripper_agreement(np.stack([g, e])[None], e[None]).tolist() == [[0.5, 1.0]]


# ----------------------------------------------------------------------------- floors and ceilings


def test_stand_still_of_a_straight_line_holds_its_first_waypoint():
    a = line([0, 0, 0], [0.2, 0, 0])
    still = methods.stand_still(a[None, 0], 25)
    assert still.shape == (1, 25, 10) and (still[0] == a[0]).all()


def test_start_waypoints_fair_takes_retrieval_thesis_the_experts_pose_only():
    retrieved = line([0.1, 0, 0], [0.2, 0, 0], gripper=1)[None]
    expert = line([0.5, 0, 0], [0.6, 0, 0], gripper=0)[None]
    fair = methods.start_waypoints("fair", retrieved)
    thesis = methods.start_waypoints("thesis", retrieved, expert)
    assert (fair[0] == retrieved[0, 0]).all()
    assert thesis[0, 3] == 0.5 and thesis[0, 1] == 1 and thesis[0, 0] == 0  # expert pose, retrieved gripper
    with pytest.raises(ValueError, match="protocol"):
        methods.start_waypoints("peeking", retrieved)


def test_replay_applies_the_offsets_from_the_new_start():
    src = line([0.1, 0, 0], [0.2, 0, 0], T=5, gripper=2)
    start = line([0.5, 0.1, 0], [0.5, 0.1, 0], T=1)[0]
    out = methods.replay(src[None], start[None])[0]
    assert np.allclose(out[:, 3:6], src[:, 3:6] + [0.4, 0.1, 0])
    assert (out[:, :3] == src[:, :3]).all()


def test_medoid_of_three_is_the_middle_one():
    trajs = [line([0, 0, 0], [0.1, 0, 0]), line([0, 0.05, 0], [0.1, 0.05, 0]), line([0, 0.1, 0], [0.1, 0.1, 0])]
    dtw = dtw_mt_matrix(trajs, progress=False)
    assert methods.medoid(np.array([[0, 1, 2], [2, 0, 1]]), dtw).tolist() == [1, 1]


def test_neighbours_rank_by_dot_product():
    emb = np.array([[1.0, 0.0]])
    train = np.array([[0.5, 0.0], [2.0, 0.0], [0.0, 3.0], [1.0, 1.0]])
    assert retrieval.neighbours(emb, train, 3).tolist() == [[1, 3, 0]]


def test_raw_feature_nn_uses_both_words_and_grid():
    bow = np.array([[1.0, 0], [1.0, 0], [0, 1.0]])
    grid = np.array([[0, 1.0], [1.0, 0], [1.0, 0]])
    f = retrieval.raw_features(grid, bow)
    # the query has pair 0's words and pair 2's grid... and pair 1 shares both halves
    query = retrieval.raw_features(np.array([[1.0, 0]]), np.array([[1.0, 0]]))
    assert retrieval.raw_feature_nn(query, f).tolist() == [1]


def test_oracle_picks_the_training_trajectory_closest_to_the_expert():
    train = np.stack([line([0, 0, 0], [0.3, 0, 0]), line([0, 0, 0], [0.1, 0, 0]), line([0, 0.2, 0], [0.1, 0.2, 0])])
    expert = line([0, 0, 0], [0.11, 0, 0])[None]
    assert methods.oracle(expert, train).tolist() == [1]


def test_score_set_by_hand():
    e = line([0.2, 0, 0], [0.0, 0, 0])
    turned = Rotation.from_euler("x", 90, degrees=True).as_quat()
    wrong = line([0.0, 0.1, 0], [0.0, 0.1, 0], gripper=1, quat=turned)  # still, closed, turned, 10 cm off
    s = score_set(np.stack([e, wrong]), e)
    assert dtw_mt(wrong, e) > 10
    assert s["dtw_mt"] == pytest.approx(dtw_mt(wrong, e) / 2)
    assert s["accuracy"] == 0.5  # one of the two below 10
    assert s["interaction_translation_cm"] == pytest.approx(10.0 / 2)
    assert s["interaction_rotation_deg"] == pytest.approx(90.0 / 2)
    assert s["gripper_agreement"] == pytest.approx(0.5)
    # the headline metric weighs by the expert's waypoints only; success needs the pose and the path
    assert s["dtw_mt_expert"] == pytest.approx(dtw_mt(wrong, e, weighting="expert") / 2)
    assert s["dtw_mt_unweighted"] == pytest.approx(dtw_mt(wrong, e, weighting="none") / 2)
    assert s["success"] == 0.5  # the expert itself succeeds, 10 cm off and turned 90 degrees does not
    assert all(np.isnan(v) for v in score_set(np.zeros((0, 25, 10)), e).values())  # nothing to score: NaN, not 0


def test_score_method_long_table_keeps_pair_ids_and_names():
    e = np.stack([line([0.2, 0, 0], [0.0, 0, 0]), line([0.1, 0, 0], [0.0, 0, 0])])
    t = score_method(e, e, [7, 3], "stand_still", "fair")
    assert set(t.pair_id) == {7, 3} and set(t.method) == {"stand_still"} and set(t.protocol) == {"fair"}
    assert (t[t.metric == "dtw_mt"]["value"] == 0).all()


# ----------------------------------------------------------------------------- groups and folds


def test_export_groups_rule():
    rng = np.random.default_rng(0)
    base = rng.random((6, 50))
    pc = base.copy()
    pc[1] = base[0] + 0.001 * rng.random(50)  # adjacent to 0, near-identical: one object
    pc[4] = base[2] * 1.0000001  # a duplicate of 2, not adjacent
    bow = np.eye(6)
    bow[5] = bow[3]  # 3 and 5 share the instruction word for word
    rule = dict(adjacent_corr=0.9, duplicate_corr=0.999)  # the thresholds this fabricated data is built around
    g = export_groups(pc, bow, **rule, same_instruction=True)
    assert g[0] == g[1] and g[2] == g[4] and g[3] == g[5]
    assert len({g[0], g[2], g[3]}) == 3
    g2 = export_groups(pc, bow, **rule, same_instruction=False)
    assert g2[3] != g2[5]


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_folds_never_share_a_group_and_cover_every_pair(seed):
    groups = np.random.default_rng(seed).integers(0, 40, size=200)
    folds = grouped_folds(groups, 5, seed)
    assert set(folds) == set(range(5))
    for g in np.unique(groups):
        assert len(set(folds[groups == g])) == 1
    train = np.flatnonzero(folds != 0)
    fit, val = validation_split(train, groups, 0.2, seed)
    assert not set(groups[fit]) & set(groups[val]) and set(fit) | set(val) == set(train)


def _shifted(traj, dx=0.0, dy=0.0, dz=0.0):
    out = traj.copy()
    out[:, 3:6] += [dx, dy, dz]
    return out


def test_copy_labels_tolerance_edge_and_orientation_ignored():
    from trajsynth.data.copies import copy_labels

    base = line([0.2, 0, 0], [0.0, 0.05, 0], T=5)
    other = line([0.0, 0.2, 0], [0.0, 0.0, 0.1], T=5)
    # 0.9 mm along x: a copy at 1 mm; 1.1 mm: not
    assert len(set(copy_labels(np.stack([base, _shifted(base, 0.0009)]), 1e-3))) == 1
    assert len(set(copy_labels(np.stack([base, _shifted(base, 0.0011)]), 1e-3))) == 2
    # per coordinate (Chebyshev): 0.9 mm along each axis is 1.56 mm away, still a copy
    assert len(set(copy_labels(np.stack([base, _shifted(base, 0.0009, 0.0009, -0.0009)]), 1e-3))) == 1
    # every waypoint must be within: one waypoint 1.1 mm off is another path
    one_off = base.copy()
    one_off[2, 4] += 0.0011
    assert len(set(copy_labels(np.stack([base, one_off]), 1e-3))) == 2
    # orientation and gripper are not compared
    quarter_turn = Rotation.from_euler("x", 90, degrees=True).as_quat()
    turned = line([0.2, 0, 0], [0.0, 0.05, 0], T=5, gripper=2, quat=quarter_turn)
    labels = copy_labels(np.stack([base, other, turned]), 1e-3)
    assert labels[0] == labels[2] != labels[1]
    # copy sets are connected components: 0.9 mm, then 0.9 mm further, is one set though 1.8 mm apart
    chain = copy_labels(np.stack([base, _shifted(base, 0.0009), _shifted(base, 0.0018), other]), 1e-3)
    assert chain[0] == chain[1] == chain[2] != chain[3]
    with pytest.raises(ValueError, match="copy_tolerance_m must be >= 0"):
        copy_labels(np.stack([base]), -1e-3)


def test_copy_labels_of_no_demonstrations_is_empty():
    from trajsynth.data.copies import copy_labels

    assert copy_labels(np.zeros((0, 5, 10)), 1e-3).shape == (0,)


def test_copies_of_and_distinct():
    from trajsynth.data.copies import copies_of, distinct

    labels = np.array([0, 0, 1, 2, 1])
    assert copies_of(labels, [1]).tolist() == [0, 1]  # itself included
    assert copies_of(labels, [3, 2]).tolist() == [2, 3, 4]  # sorted ids
    assert copies_of(labels, np.array([], dtype=int)).tolist() == []
    assert distinct(labels, [4, 1, 0, 2]).tolist() == [4, 1]  # the first of each set, in the given order
    assert distinct(labels, [3, 2, 4]).tolist() == [3, 2]
    assert distinct(np.arange(5), [3, 1]).tolist() == [3, 1]  # no copies: all kept


def test_fold_demos_leave_out_exactly_the_copies_of_held_out_demonstrations():
    demo_pair = np.array([0, 0, 1, 1, 2, 2, 3, 3])  # pairs 0, 1 train, 2 validation, 3 test
    # demo 0 copies test demo 6; demo 2 copies validation demo 4; validation demo 5 copies test demo 7;
    # demos 1 and 3 copy each other, both in training
    labels = np.array([0, 1, 2, 1, 2, 3, 0, 3])
    split = FoldSplit(fold=0, train_pairs=np.array([0, 1]), val_pairs=np.array([2]), test_pairs=np.array([3]))
    train, val = folds.fold_demos(demo_pair, split)
    assert train.tolist() == [0, 1, 2, 3] and val.tolist() == [4, 5]  # no copy labels: every demonstration
    train, val = folds.fold_demos(demo_pair, dataclasses.replace(split, copy_labels=labels))
    assert val.tolist() == [4]  # demo 5 copies a test demonstration
    assert train.tolist() == [1, 3]  # 0 copies a test one, 2 a validation one; copies within training stay
    assert folds.experts_with_copy(labels, np.array([6, 7]), np.array([0, 1, 2, 3])) == 1  # 6 has demo 0
    assert folds.experts_with_copy(labels, np.array([6, 7]), train) == 0
    assert folds.experts_with_copy(None, np.array([6, 7]), np.arange(4)) == 0


def test_too_few_groups_is_refused():
    with pytest.raises(ValueError, match="groups"):
        grouped_folds([0, 0, 1, 1], 3, 0)


# ----------------------------------------------------------------------------- intervals


def test_bootstrap_interval_covers_the_true_mean_about_95_percent():
    rng = np.random.default_rng(0)
    trials = 300
    hits = 0
    for k in range(trials):
        x = rng.exponential(2.0, size=60)  # skewed, true mean 2
        _, lo, hi, n = mean_ci(x, n_resamples=1000, seed=k)
        hits += lo <= 2.0 <= hi
    assert n == 60
    assert 0.90 <= hits / trials <= 0.98  # percentile bootstrap runs slightly below nominal


def test_mean_ci_ignores_nan_and_paired_difference_pairs():
    m, lo, hi, n = mean_ci([1.0, np.nan, 3.0])
    assert (m, n) == (2.0, 2) and lo <= 2.0 <= hi
    d = paired_difference_ci([5.0, 6.0, 7.0, 8.0], [4.0, 5.0, 6.0, 7.0])
    assert d[:3] == (1.0, 1.0, 1.0)  # a constant difference has a zero-width interval


# ----------------------------------------------------------------------------- headline table


def _scores():
    rows = []
    for fold in (0, 1):
        for pair in range(10):
            pid = fold * 10 + pair
            for method, v in (
                ("dme_nn", 10.0),
                ("knn_medoid", 8.0 + pair % 2),
                ("raw_feature_nn", 12.0),
                ("rnn_mdn_full", 7.0),
                ("stand_still", 15.0),
            ):
                rows.append((fold, pid, method, "fair", "dtw_mt", v))
                rows.append((fold, pid, method, "fair", "accuracy", float(v < 10)))
    return pd.DataFrame(rows, columns=["fold", "pair_id", "method", "protocol", "metric", "value"])


def test_headline_table_means_counts_and_paired_difference():
    t = headline_table(_scores(), n_resamples=500)
    assert list(t.columns) == COLUMNS
    row = t[(t.method == "knn_medoid") & (t.metric == "dtw_mt")].iloc[0]
    assert row["mean"] == pytest.approx(8.5) and row.n_folds == 2 and row.n_pairs == 20
    assert best_of(t, "fair", RETRIEVAL, "dtw_mt") == "knn_medoid"  # not the lowest non-retrieval row
    replayed = _scores()
    replayed.loc[(replayed.method == "stand_still") & (replayed.metric == "dtw_mt"), "method"] = "nn_replay"
    replayed = replayed[replayed.method != "stand_still"]
    replayed.loc[replayed.method == "nn_replay", "value"] = 8.0
    replayed_table = headline_table(replayed, n_resamples=200)
    assert best_of(replayed_table, "fair", RETRIEVAL, "dtw_mt") == "nn_replay"  # a retrieval too
    diff = t[t.metric == "dtw_mt_paired_diff"]
    assert diff.method.tolist() == ["rnn_mdn_full"]
    assert diff["mean"].iloc[0] == pytest.approx(7.0 - 8.5) and diff.ci_high.iloc[0] < 0
    acc = t[(t.method == "rnn_mdn_full") & (t.metric == "accuracy")].iloc[0]
    assert acc["mean"] == 1.0


def _generator_scores():
    """Two folds of ten pairs; fold 0 chose rnn_mdn_full, fold 1 rnn_mdn_none (rows generator_chosen)."""
    values = {  # method: (dtw_mt_expert, dtw_mt, success) per pair
        "raw_pool_mbr": lambda p: (10.0, 8.0, float(p % 2)),  # best competitor on dtw_mt_expert and success
        "random_replay_rmbr": lambda p: (11.0, 6.0, 0.0),  # best competitor on dtw_mt
        "dme_nn": lambda p: (12.0, 7.0, float(p % 5 == 0)),
        "hover_far": lambda p: (50.0, 1.0, 0.0),  # lowest dtw_mt of all, but not a competitor
        "rnn_mdn_full": lambda p: (7.0, 5.0, 1.0),
        "rnn_mdn_none": lambda p: (9.0, 8.0, 0.0),
    }
    rows = []
    for fold, chosen in ((0, "rnn_mdn_full"), (1, "rnn_mdn_none")):
        for pair in range(10):
            pid = fold * 10 + pair
            for method, f in values.items():
                for metric, v in zip(("dtw_mt_expert", "dtw_mt", "success"), f(pair)):
                    rows.append((fold, pid, method, "fair", metric, v))
                    if method == chosen:
                        rows.append((fold, pid, "generator_chosen", "fair", metric, v))
            # same_pair: a single distinct demonstration in every pair of fold 0 (NaN)
            rows.append((fold, pid, "same_pair", "fair", "dtw_mt_expert", np.nan if fold == 0 else 3.0))
    return pd.DataFrame(rows, columns=["fold", "pair_id", "method", "protocol", "metric", "value"])


def test_headline_table_paired_differences_of_every_generator_and_the_chosen_one():
    t = headline_table(_generator_scores(), n_resamples=300)
    diff = t[t.metric.str.endswith("_paired_diff")].set_index(["method", "metric"])
    assert sorted(set(diff.index.get_level_values("metric"))) == [
        "dtw_mt_expert_paired_diff",
        "dtw_mt_expert_vs_control_paired_diff",
        "dtw_mt_paired_diff",
        "success_paired_diff",
    ]
    assert sorted(set(diff.index.get_level_values("method"))) == ["generator_chosen", "rnn_mdn_full", "rnn_mdn_none"]
    # every generator row also against the control (11) on the headline metric, whoever is best
    control = diff.loc[("generator_chosen", "dtw_mt_expert_vs_control_paired_diff")]
    assert control["mean"] == pytest.approx(((7 - 11) + (9 - 11)) / 2) and control.n_pairs == 20
    assert diff.loc[("rnn_mdn_none", "dtw_mt_expert_vs_control_paired_diff"), "mean"] == pytest.approx(-2.0)
    # generator_chosen: fold 0's pairs from rnn_mdn_full, fold 1's from rnn_mdn_none, against raw_pool_mbr (10)
    chosen = diff.loc[("generator_chosen", "dtw_mt_expert_paired_diff")]
    assert chosen["mean"] == pytest.approx(((7 - 10) + (9 - 10)) / 2) and (chosen.n_folds, chosen.n_pairs) == (2, 20)
    assert chosen.ci_low < -2.0 < chosen.ci_high < -1.0
    # on dtw_mt its competitor is the control (6): (5 - 6) on fold 0, (8 - 6) on fold 1
    assert diff.loc[("generator_chosen", "dtw_mt_paired_diff"), "mean"] == pytest.approx(0.5)
    # success is better higher: the competitor is raw_pool_mbr (0.5), 1 - 0.5 then 0 - 0.5
    assert diff.loc[("generator_chosen", "success_paired_diff"), "mean"] == pytest.approx(0.0)
    full = diff.loc[("rnn_mdn_full", "dtw_mt_expert_paired_diff")]
    assert (full["mean"], full.ci_low, full.ci_high) == (pytest.approx(-3.0), pytest.approx(-3.0), pytest.approx(-3.0))
    assert diff.loc[("rnn_mdn_none", "dtw_mt_paired_diff"), "mean"] == pytest.approx(8.0 - 6.0)
    assert "dtw_mt_paired_diff_nn" not in set(t.metric)
    # NaN values are left out per method before the mean: same_pair has fold 1's ten pairs only
    same = t[(t.method == "same_pair") & (t.metric == "dtw_mt_expert")].iloc[0]
    assert (same["mean"], same.n_folds, same.n_pairs) == (3.0, 1, 10)


# ----------------------------------------------------------------------------- the fair protocol


def _real_configuration_settings(ds):
    """tiny_settings with every decoding, the pool grid and the model list of params.yaml's
    ``evaluate`` section (the real pipeline's configuration), at the configured candidate counts."""
    import yaml

    from trajsynth.paths import ROOT

    e = yaml.safe_load((ROOT / "params.yaml").read_text())["evaluate"]
    s = tiny_settings(ds)
    evaluate = dataclasses.replace(
        s.evaluate,
        models=list(e["models"]),
        decodings=[Decoding(**d) for d in e["decodings"]],
        guided=bool(e["guided"]),
        pool_pairs_grid=list(e["pool_pairs_grid"]),
        pool_temperature_grid=list(e["pool_temperature_grid"]),
        control_candidates=int(e["control_candidates"]),
        # the real flow's candidate counts and noise grid, a tiny network and few steps
        flow=flow_section(iterations=30, batch_size=16, hidden=32, blocks=1, feature_dim=4, sample_steps=4),
    )
    return dataclasses.replace(s, evaluate=evaluate)


@pytest.mark.integration  # fits and scores every method of a fold end to end
def test_fair_protocol_never_reads_the_test_trajectories():
    """Everything derived from the test pairs' demonstrations (their 15- and 25-waypoint
    trajectories, their decoder inputs, their rows and columns of the DTW-MT matrix) replaced by
    NaN: every fair answer of every method and every decoding of the real configuration is
    generated and is exactly what it was, and so is every choice made on validation (they never
    entered). The copy labels are part of the split (like the folds, made before any method runs)
    and are the same in both runs."""
    import torch

    from trajsynth.data.copies import copy_labels

    torch.set_num_threads(1)
    ds = tiny_dataset()
    ds.traj15[13], ds.traj25[13] = ds.traj15[40], ds.traj25[40]  # a training demo that copies a test one
    labels = copy_labels(ds.traj15, 1e-3)
    split = FoldSplit(
        fold=0,
        train_pairs=np.arange(0, 10),
        val_pairs=np.arange(10, 12),
        test_pairs=np.arange(12, 16),
        copy_labels=labels,
    )
    s = _real_configuration_settings(ds)
    dtw = dtw_mt_matrix(list(ds.traj15), progress=False)
    test_demos = np.flatnonzero(np.isin(ds.demos.pair_id, split.test_pairs))
    blind = dataclasses.replace(ds, traj15=ds.traj15.copy(), traj25=ds.traj25.copy(), dec_inputs=ds.dec_inputs.copy())
    for a in (blind.traj15, blind.traj25, blind.dec_inputs):
        a[test_demos] = np.nan
    blind_dtw = dtw.copy()
    blind_dtw[test_demos] = np.nan
    blind_dtw[:, test_demos] = np.nan
    answers, choices = [], []
    for data, d in ((ds, dtw), (blind, blind_dtw)):
        fitted = fit_fold(data, d, split, s)
        answers.append(fair_answers(data, d, fitted, split, split.test_pairs)[1])
        choices.append(fitted.choices)
    decodings = {f"rnn_mdn_{v}_{d.name}" for v in [*s.evaluate.models, "guided"] for d in s.decodings}
    assert {d.name for d in s.decodings} == {"mbr", "rstart", "rstart_mbr", "rstart_rmbr"}
    assert set(answers[0]) == {
        "stand_still",
        "nn_replay",
        "dme_nn",
        "knn_medoid",
        "raw_feature_nn",
        "raw_pool_mbr",
        "chance",
        "hover_far",
        "stand_still_far",
        "raw_pool_mbr_x2",
        "raw_pool_mbr_x3",
        "random_replay_rmbr",
        *(f"rnn_mdn_{v}" for v in [*s.evaluate.models, "guided"]),
        *decodings,
        "flow_mbr",
        "flow_rmbr",
    }
    for name, a in answers[1].items():
        assert np.isfinite(a).all(), name
        assert np.array_equal(a, answers[0][name]), name
    assert choices[0] == choices[1]
    assert choices[0]["copies"]["train_demos_left_out"] == 1  # demo 13 copies test demo 40: left out
    assert choices[0]["generator_chosen"].startswith(("rnn_mdn_", "flow_"))
    assert set(choices[0]["flow"]["noise_scale"]) == {"flow_mbr", "flow_rmbr"}
    assert set(choices[0]["pool"]) == {"pool_pairs", "pool_temperature", "val_by_setting"}


@pytest.mark.integration  # fits and scores every method of a fold end to end
def test_run_fold_scores_every_method_under_both_protocols():
    import torch

    torch.set_num_threads(1)
    ds = tiny_dataset(1)
    split = FoldSplit(fold=3, train_pairs=np.arange(0, 10), val_pairs=np.arange(10, 12), test_pairs=np.arange(12, 16))
    logged = []
    seeds = []
    real_answers = crossval.answers

    def recording_answers(*args, **kwargs):
        seeds.append((args[6], kwargs["seed"]))  # (protocol, seed)
        return real_answers(*args, **kwargs)

    crossval.answers = recording_answers  # where fit_fold and run_fold look it up
    try:
        res = run_fold(
            ds,
            dtw_mt_matrix(list(ds.traj15), progress=False),
            split,
            tiny_settings(ds),
            log=lambda metrics, step: logged.append(set(metrics)),
        )
    finally:
        crossval.answers = real_answers
    # validation, test (fair) and test (thesis) answers each draw from their own seed
    assert seeds == [("fair", 0), ("fair", 1000), ("thesis", 2000)]
    logged_keys = set().union(*logged)
    assert any(k.startswith("encoder/") for k in logged_keys) and any(
        k.startswith("rnn_mdn_full/") for k in logged_keys
    )
    sc = res.scores
    assert list(sc.columns) == ["fold", "pair_id", "method", "protocol", "metric", "value"]
    assert list(res.val_scores.columns) == list(sc.columns) and set(res.val_scores.fold) == {3}
    assert set(sc.protocol) == {"fair", "thesis"} and set(sc.fold) == {3}
    assert set(sc.pair_id) == set(split.test_pairs)
    expected = {
        "stand_still",
        "nn_replay",
        "dme_nn",
        "knn_medoid",
        "raw_feature_nn",
        "raw_pool_mbr",
        "chance",
        "hover_far",
        "stand_still_far",
        "raw_pool_mbr_x2",
        "raw_pool_mbr_x3",
        "random_replay_rmbr",
        "oracle_retrieval",
        "same_pair",
        "same_pair_medoid",
        "generator_chosen",
        "rnn_mdn_none",
        "rnn_mdn_full",
        "rnn_mdn_none_mbr",
        "rnn_mdn_full_mbr",
        "rnn_mdn_none_rstart_rmbr",
        "rnn_mdn_full_rstart_rmbr",
        "rnn_mdn_guided",
        "rnn_mdn_guided_mbr",
        "rnn_mdn_guided_rstart_rmbr",
    }
    assert set(sc.method) == expected
    dtw = sc[sc.metric == "dtw_mt"].pivot_table(index="method", columns="protocol", values="value")
    # the oracle is the best any retrieval can do; the retrieval rows ignore the protocol
    assert (dtw.loc["oracle_retrieval"] <= dtw.loc[["dme_nn", "knn_medoid", "raw_feature_nn"]].min() + 1e-9).all()
    assert dtw.loc["dme_nn", "fair"] == dtw.loc["dme_nn", "thesis"]
    # fair: replaying the neighbour from its own start is the neighbour
    assert dtw.loc["nn_replay", "fair"] == pytest.approx(dtw.loc["dme_nn", "fair"])
    assert set(res.val_scores.pair_id) == set(split.val_pairs)
    assert set(res.choices) == {
        "dme",
        "pool",
        "copies",
        "generator_chosen",
        "rnn_mdn_none",
        "rnn_mdn_full",
        "rnn_mdn_none_mbr",
        "rnn_mdn_full_mbr",
        "rnn_mdn_none_rstart_rmbr",
        "rnn_mdn_full_rstart_rmbr",
        "rnn_mdn_guided",
        "rnn_mdn_guided_mbr",
        "rnn_mdn_guided_rstart_rmbr",
    }
    assert set(res.choices["dme"]) == {"encoder_best_step", "encoder_val_nn_dtw_mt"}
    assert res.choices["pool"] == {}  # an empty pool grid: the settings' pool, nothing chosen
    assert res.choices["copies"] == {  # no copy labels in this split
        "train_demos_left_out": 0,
        "val_demos_left_out": 0,
        "test_experts_with_copy_in_training": 0,
    }
    # the generator chosen is the rnn_mdn_* row with the lowest validation dtw_mt_expert of this fold,
    # and its test rows are copied as generator_chosen under both protocols
    v = res.val_scores[(res.val_scores.metric == "dtw_mt_expert") & res.val_scores.method.str.startswith("rnn_mdn_")]
    chosen = res.choices["generator_chosen"]
    assert chosen == v.groupby("method")["value"].mean().idxmin()
    key = ["protocol", "pair_id", "metric"]
    for table in (sc, res.val_scores):
        a = table[table.method == "generator_chosen"].drop(columns="method").sort_values(key).reset_index(drop=True)
        b = table[table.method == chosen].drop(columns="method").sort_values(key).reset_index(drop=True)
        pd.testing.assert_frame_equal(a, b)
    for model in ("rnn_mdn_none_mbr", "rnn_mdn_full_rstart_rmbr"):  # a decoding's bias is chosen on validation too
        c = res.choices[model]
        assert set(c) == {"bias", "val_by_bias"} and set(c["val_by_bias"]) == {0.0, 1.0}
        assert c["val_by_bias"][c["bias"]] == min(c["val_by_bias"].values())
    for model in ("rnn_mdn_none", "rnn_mdn_full"):
        c = res.choices[model]
        assert set(c) == {"best_epoch", "epochs_run", "val_loss", "bias", "val_by_bias"}
        assert c["bias"] in (0.0, 1.0) and 1 <= c["best_epoch"] <= c["epochs_run"] <= 3
        assert np.isfinite(c["val_loss"]) and set(c["val_by_bias"]) == {0.0, 1.0}
        assert c["val_by_bias"][c["bias"]] == min(c["val_by_bias"].values())
    assert set(sc.method) - {"oracle_retrieval", "same_pair"} == set(res.val_scores.method) - {
        "oracle_retrieval",
        "same_pair",
    }
    assert set(res.val_scores.protocol) == {"fair"}
    assert any(k.startswith("rnn_mdn_none/") for k in logged_keys)


def test_difficulty_of_a_dataset_whose_inputs_give_the_family_away():
    from trajsynth.data.difficulty import difficulty

    ds = tiny_dataset()
    kind = np.arange(len(ds.pairs)) % 4
    ds.pairs["family"] = [f"f{k}" for k in kind]
    d = difficulty(ds)
    # words and grids name the kind: every pair's nearest other pair is of its family
    assert d["nearest_pair_same_family_words"] == 1.0 and d["nearest_pair_same_family_shape"] == 1.0
    # demonstrations of one pair are noisy copies of one line: far closer than two pairs' (mostly other kinds)
    assert 0 < d["spread_ratio_m"] < 0.5
    ds.pairs["family"] = ""
    assert set(difficulty(ds)) == {
        "within_pair_m",
        "between_pairs_m",
        "within_pair_deg",
        "between_pairs_deg",
        "spread_ratio_m",
    }
