"""The cross-validated evaluation on hand-made inputs: floors and ceilings, the interaction
metric, groups and folds, intervals, the headline table, and the fair protocol's promise."""

from __future__ import annotations

import dataclasses

import numpy as np
import pandas as pd
import pytest
from scipy.spatial.transform import Rotation

from trajsynth.data.groups import export_groups, grouped_folds, validation_split
from trajsynth.evaluation import crossval, methods
from trajsynth.evaluation.crossval import FoldSplit, fair_answers, fit_fold, run_fold
from trajsynth.evaluation.headline import COLUMNS, best_retrieval, headline_table
from trajsynth.evaluation.scoring import score_method, score_set
from trajsynth.evaluation.statistics import mean_ci, paired_difference_ci
from trajsynth.metrics import dtw_mt, dtw_mt_matrix
from trajsynth.metrics.interaction import gripper_agreement, interaction_error, interaction_index

from .helpers.fold_data import line, tiny_dataset, tiny_settings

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
    assert methods.neighbours(emb, train, 3).tolist() == [[1, 3, 0]]


def test_raw_feature_nn_uses_both_words_and_grid():
    bow = np.array([[1.0, 0], [1.0, 0], [0, 1.0]])
    grid = np.array([[0, 1.0], [1.0, 0], [1.0, 0]])
    f = methods.raw_features(grid, bow)
    # the query has pair 0's words and pair 2's grid... and pair 1 shares both halves
    query = methods.raw_features(np.array([[1.0, 0]]), np.array([[1.0, 0]]))
    assert methods.raw_feature_nn(query, f).tolist() == [1]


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
    assert np.isnan(score_set(np.zeros((0, 25, 10)), e)["dtw_mt"])  # nothing to score: NaN, not 0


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
    g = export_groups(pc, bow)
    assert g[0] == g[1] and g[2] == g[4] and g[3] == g[5]
    assert len({g[0], g[2], g[3]}) == 3
    g2 = export_groups(pc, bow, same_instruction=False)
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
    assert best_retrieval(t, "fair") == "knn_medoid"  # not the lowest non-retrieval row
    replayed = _scores()
    replayed.loc[(replayed.method == "stand_still") & (replayed.metric == "dtw_mt"), "method"] = "nn_replay"
    replayed = replayed[replayed.method != "stand_still"]
    replayed.loc[replayed.method == "nn_replay", "value"] = 8.0
    assert best_retrieval(headline_table(replayed, n_resamples=200), "fair") == "nn_replay"  # a retrieval too
    diff = t[t.metric == "dtw_mt_paired_diff"]
    assert diff.method.tolist() == ["rnn_mdn_full"]
    assert diff["mean"].iloc[0] == pytest.approx(7.0 - 8.5) and diff.ci_high.iloc[0] < 0
    acc = t[(t.method == "rnn_mdn_full") & (t.metric == "accuracy")].iloc[0]
    assert acc["mean"] == 1.0


# ----------------------------------------------------------------------------- the fair protocol


def test_fair_protocol_never_reads_the_test_trajectories():
    """The test pairs' demonstrations replaced by NaN: every fair answer is generated and is
    exactly what it was with the real demonstrations (they never entered)."""
    import torch

    torch.set_num_threads(1)
    ds = tiny_dataset()
    split = FoldSplit(fold=0, train_pairs=np.arange(0, 10), val_pairs=np.arange(10, 12), test_pairs=np.arange(12, 16))
    s = tiny_settings(ds)
    dtw = dtw_mt_matrix(list(ds.traj15), progress=False)
    test_demos = np.flatnonzero(np.isin(ds.demos.pair_id, split.test_pairs))
    blind = dataclasses.replace(ds, traj15=ds.traj15.copy(), traj25=ds.traj25.copy())
    blind.traj15[test_demos] = np.nan
    blind.traj25[test_demos] = np.nan
    blind_dtw = dtw.copy()
    blind_dtw[test_demos] = np.nan
    blind_dtw[:, test_demos] = np.nan
    answers = []
    for data, d in ((ds, dtw), (blind, blind_dtw)):
        fitted = fit_fold(data, d, split, s)
        answers.append(fair_answers(data, d, fitted, split, split.test_pairs, s)[1])
    assert set(answers[0]) == {
        "stand_still",
        "nn_replay",
        "dme_nn",
        "knn_medoid",
        "raw_feature_nn",
        "raw_pool_mbr",
        "chance",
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
    for name, a in answers[1].items():
        assert np.isfinite(a).all(), name
        assert np.array_equal(a, answers[0][name]), name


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

    crossval.answers = recording_answers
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
        "oracle_retrieval",
        "same_pair",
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
    for model in ("rnn_mdn_none_mbr", "rnn_mdn_full_rstart_rmbr"):  # a decoding's bias is chosen on validation too
        c = res.choices[model]
        assert set(c) == {"bias", "val_dtw_mt_by_bias"} and set(c["val_dtw_mt_by_bias"]) == {0.0, 1.0}
        assert c["val_dtw_mt_by_bias"][c["bias"]] == min(c["val_dtw_mt_by_bias"].values())
    for model in ("rnn_mdn_none", "rnn_mdn_full"):
        c = res.choices[model]
        assert set(c) == {"best_epoch", "epochs_run", "val_loss", "bias", "val_dtw_mt_by_bias"}
        assert c["bias"] in (0.0, 1.0) and 1 <= c["best_epoch"] <= c["epochs_run"] <= 3
        assert np.isfinite(c["val_loss"]) and set(c["val_dtw_mt_by_bias"]) == {0.0, 1.0}
        assert c["val_dtw_mt_by_bias"][c["bias"]] == min(c["val_dtw_mt_by_bias"].values())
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
