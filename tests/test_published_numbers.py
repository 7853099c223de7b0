"""Every function that makes a published number, on hand-made inputs with hand-computed values.

The trajectories come from ``tests/helpers/trajectories.py``: still trajectories at the part
frame's origin, whose DTW-MT is (yaw difference / 3.75 degrees) x (2 if the gripper differs),
so each expected number below can be checked with pencil and paper. The tests pin order,
pairing and column meaning: a table whose rows or columns are swapped fails here.
"""

from __future__ import annotations

import dataclasses
from types import SimpleNamespace

import numpy as np
import pandas as pd
import pytest
from scipy.spatial.transform import Rotation

from tests.helpers.params import decoder_config, fold_settings
from trajsynth.evaluation import fold_answers, fold_retrieval, fold_scoring, fold_training, folds, methods
from trajsynth.evaluation.baselines import evaluate_retrieval, retrieval_distances
from trajsynth.evaluation.headline import COLUMNS, COMPETITORS, RETRIEVAL, best_of, headline_table, wide
from trajsynth.evaluation.scoring import METRICS, score_method, score_set
from trajsynth.evaluation.statistics import mean_ci, paired_difference_ci
from trajsynth.evaluation.synthesis import (
    hallucination_tables,
    score_generator,
    statistics_rows,
    summary_row,
    synthesis_tables,
)
from trajsynth.inference import retrieval
from trajsynth.inference.decoding import Decoding, decode_many
from trajsynth.metrics import dtw_mt, gripper_share_difference

from .helpers.trajectories import GRIPPER, path, quat_z, still, with_statuses

T = 5


class FakeGenerator:
    """Stands in for a trained decoder: sample s of a pair stands still at the start position
    it is given, turned by 7.5 * (s + 1) degrees about z from the start orientation, with the
    first gripper status it is given. Records every call."""

    def __init__(self, variant: str, steps: int = T):
        self.variant, self.steps, self.calls = variant, steps, []

    def generate(self, embedding, start_pose, first_gripper, *, n_samples, bias, seed):
        start_pose, first_gripper = np.asarray(start_pose, float), np.asarray(first_gripper)
        self.calls.append(
            {
                "start_pose": start_pose.copy(),
                "first_gripper": first_gripper.copy(),
                "n_samples": n_samples,
                "bias": bias,
                "seed": seed,
                "embedding": np.asarray(embedding),
            }
        )
        out = np.zeros((len(start_pose), n_samples, self.steps, 10))
        for i, (pose, g) in enumerate(zip(start_pose, first_gripper)):
            for s in range(n_samples):
                turned = (
                    Rotation.from_euler("z", 7.5 * (s + 1), degrees=True) * Rotation.from_quat(pose[3:])
                ).as_quat()
                out[i, s, :, int(g)] = 1.0
                out[i, s, :, 3:6] = pose[:3]
                out[i, s, :, 6:] = turned
        return out

    def hallucinate(self, n, status, *, bias, seed):
        self.calls.append({"status": status, "n": n, "bias": bias, "seed": seed})
        return np.stack([with_statuses([status] * 2 + ["hold"] * 2) for _ in range(n)])


def test_the_helpers_distances_are_what_the_docstring_says():
    assert dtw_mt(still(7.5), still(0)) == pytest.approx(2.0)
    assert dtw_mt(still(45), still(0)) == pytest.approx(12.0)
    assert dtw_mt(still(30, gripper="close"), still(0)) == pytest.approx(16.0)
    assert dtw_mt(still(15, steps=3), still(0, steps=7)) == pytest.approx(4.0)


# ----------------------------------------------------------------------------- scoring


def test_score_set_pins_every_metric():
    expert = still(0)
    cands = np.stack([still(7.5, gripper="close"), still(45)])  # DTW-MT 4 and 12
    s = score_set(cands, expert)
    assert list(s) == [
        "dtw_mt_expert",
        "success",
        "dtw_mt",
        "accuracy",
        "dtw_mt_unweighted",
        "interaction_translation_cm",
        "interaction_rotation_deg",
        "gripper_agreement",
    ]
    assert list(s) == list(METRICS)
    # at the origin every weight is 1: the three weightings agree
    assert s["dtw_mt"] == s["dtw_mt_expert"] == s["dtw_mt_unweighted"] == pytest.approx(8.0)
    assert s["accuracy"] == 0.5  # 4 < 10, 12 is not
    assert s["success"] == 0.5  # 7.5 degrees and DTW-MT 4 succeed; 45 degrees (and 12) do not
    assert s["interaction_translation_cm"] == pytest.approx(0.0)
    assert s["interaction_rotation_deg"] == pytest.approx((7.5 + 45) / 2)
    assert s["gripper_agreement"] == pytest.approx(0.5)


def test_score_set_accuracy_is_strictly_below_ten():
    s = score_set(np.stack([still(37.5 - 1e-6), still(37.5 + 1e-6)]), still(0))
    assert s["accuracy"] == 0.5


def test_score_set_weightings_and_success_by_hand():
    # the expert at the part, a candidate standing 1 m out: the published DTW-MT lets it off
    # (its weight exp(-4) shrinks 1 / ALPHA_T = 133.3 to 2.44, "accurate"), the expert-weighted
    # one and the unweighted one do not, and it never reaches the interaction pose (100 cm off)
    far = still(0, position=(1.0, 0.0, 0.0))
    s = score_set(far[None], still(0))
    assert s["dtw_mt"] == pytest.approx(np.exp(-4) / 0.0075) and s["accuracy"] == 1.0
    assert s["dtw_mt_expert"] == pytest.approx(1 / 0.0075) and s["dtw_mt_unweighted"] == pytest.approx(1 / 0.0075)
    assert s["interaction_translation_cm"] == pytest.approx(100.0) and s["success"] == 0.0
    # 4 cm off the expert's interaction pose, same orientation: DTW-MT (expert) 0.04 / 0.0075 = 5.33, a success;
    # 6 cm off: 8.0 is below 10 and accurate, but 6 cm is past the 5 cm threshold
    s = score_set(np.stack([still(0, position=(0.04, 0.0, 0.0)), still(0, position=(0.06, 0.0, 0.0))]), still(0))
    assert s["dtw_mt_expert"] == pytest.approx((0.04 + 0.06) / 0.0075 / 2)
    assert s["accuracy"] == 1.0 and s["success"] == 0.5


def test_success_thresholds_are_inclusive_on_the_pose_and_strict_on_dtw():
    from trajsynth.metrics.success import (
        SUCCESS_DTW_MT,
        SUCCESS_ROTATION_DEG,
        SUCCESS_TRANSLATION_CM,
        success,
    )

    assert (SUCCESS_TRANSLATION_CM, SUCCESS_ROTATION_DEG, SUCCESS_DTW_MT) == (5.0, 30.0, 10.0)
    assert success(5.0, 30.0, 9.999).tolist() is True
    assert success(5.0001, 0.0, 0.0).tolist() is False
    assert success(0.0, 30.0001, 0.0).tolist() is False
    assert success(0.0, 0.0, 10.0).tolist() is False  # DTW-MT must be strictly below 10, as accuracy
    # broadcast over arrays: each condition on its own
    translation, rotation = np.array([5.0, 5.0001, 1.0, 1.0, 1.0]), np.array([30.0, 1.0, 30.0001, 1.0, 1.0])
    got = success(translation, rotation, [1.0, 1.0, 1.0, 10.0, 9.999])
    assert got.tolist() == [True, False, False, False, True]
    # two orientations exactly 30 degrees apart (45 and 75 degrees about z) measure 30.000000000000036: that passes
    from scipy.spatial.transform import Rotation

    from trajsynth.metrics import rotation_angle

    q = Rotation.from_euler("z", [[45], [75]], degrees=True).as_quat()
    measured = np.degrees(rotation_angle(q[0], q[1]))
    assert measured > 30.0 and abs(measured - 30.0) < 1e-12
    assert success(0.0, measured, 0.0).tolist() is True
    assert success(0.0, 30.0 + 2e-9, 0.0).tolist() is False  # the slack is float noise, not a wider bound


def test_score_set_interaction_translation_by_hand():
    expert = path([(0.3, 0, 0), (0.1, 0, 0), (0.2, 0, 0)])  # interaction waypoint (0.1, 0, 0)
    cand = path([(0.3, 0, 0), (0.2, 0.05, 0), (0.15, 0, 0)])  # interaction waypoint (0.15, 0, 0)
    assert score_set(cand[None], expert)["interaction_translation_cm"] == pytest.approx(5.0)


def test_score_method_pairs_each_set_with_its_own_expert():
    experts = np.stack([still(0), still(15)])
    one_each = np.stack([still(7.5), still(15)])  # DTW-MT 2 and 0 to their own experts (2 and 4 swapped)
    t = score_method(one_each, experts, [7, 3], "m", "fair")
    assert list(t.columns) == ["pair_id", "method", "protocol", "metric", "value"]
    d = t[t.metric == "dtw_mt"]
    assert d.pair_id.tolist() == [7, 3] and d.value.tolist() == pytest.approx([2.0, 0.0])
    ragged = [np.stack([still(7.5), still(45)]), still(45)[None]]  # k = 2 then k = 1
    d = score_method(ragged, experts, [0, 1], "m", "thesis").query("metric == 'dtw_mt'")
    assert d.value.tolist() == pytest.approx([7.0, 8.0]) and set(d.protocol) == {"thesis"}


# ----------------------------------------------------------------------------- intervals


def test_mean_ci_is_a_95_percent_interval_of_the_right_width():
    x = np.array([0.0] * 50 + [1.0] * 50)  # mean 0.5, standard error 0.05
    m, lo, hi, n = mean_ci(x, n_resamples=4000)
    assert (m, n) == (0.5, 100)
    assert lo == pytest.approx(0.5 - 1.96 * 0.05, abs=0.02) and hi == pytest.approx(0.5 + 1.96 * 0.05, abs=0.02)
    m90, lo90, hi90, _ = mean_ci(x, confidence=0.90, n_resamples=4000)
    assert hi90 - lo90 == pytest.approx(2 * 1.645 * 0.05, abs=0.02)


def test_mean_ci_is_the_seeded_percentile_bootstrap_of_the_mean():
    from scipy.stats import bootstrap

    x = np.array([1.0, 2.0, 2.5, 7.0, 9.0, 30.0])  # skewed: percentile and BCa intervals differ
    want = bootstrap(
        (x,),
        np.mean,
        confidence_level=0.95,
        n_resamples=2000,
        method="percentile",
        random_state=np.random.default_rng(3),
    ).confidence_interval
    assert mean_ci(x, seed=3) == (pytest.approx(x.mean()), pytest.approx(want.low), pytest.approx(want.high), 6)
    assert mean_ci(x, seed=3) == mean_ci(x, seed=3) != mean_ci(x, seed=4)
    assert mean_ci(x, n_resamples=500, seed=3)[1] != mean_ci(x, seed=3)[1]
    m, lo, hi, n = mean_ci([1.0, 3.0])
    assert (m, lo, hi, n) == (2.0, 1.0, 3.0, 2)  # two values: resample means are 1, 2 or 3


def test_mean_ci_degenerate_inputs():
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no "mean of empty slice" or degenerate-bootstrap warning on the way
        assert mean_ci([4.0])[0] == 4.0 and np.isnan(mean_ci([4.0])[1]) and np.isnan(mean_ci([4.0])[2])
        assert mean_ci([4.0])[3] == 1
        assert mean_ci([3.0, 3.0, np.nan]) == (3.0, 3.0, 3.0, 2)
        m, lo, hi, n = mean_ci([np.nan, np.inf])
        assert n == 0 and np.isnan(m) and np.isnan(lo) and np.isnan(hi)


def test_mean_ci_reads_missing_entries_as_nan():
    assert mean_ci([1.0, None, 3.0], n_resamples=100)[::3] == (2.0, 2)
    m, lo, hi, n = paired_difference_ci([1.0, None, 4.0], [0.0, 0.0, None])
    assert (m, n) == (1.0, 1) and np.isnan(lo) and np.isnan(hi)


def test_paired_difference_passes_its_settings_on():
    a, b = np.array([3.0, 5.0, 4.0, 9.0, 1.0]), np.array([1.0, 1.0, 2.0, 2.0, 0.5])
    for kwargs in ({"seed": 5}, {"n_resamples": 300, "seed": 1}, {"confidence": 0.5}):
        assert paired_difference_ci(a, b, **kwargs) == mean_ci(a - b, **kwargs)
    assert paired_difference_ci(a, b, confidence=0.5)[1] > paired_difference_ci(a, b)[1]


def test_paired_difference_is_a_minus_b_over_pairs_both_scored():
    m, lo, hi, n = paired_difference_ci([3.0, 5.0, np.nan, 7.0], [1.0, 1.0, 1.0, 1.0], n_resamples=500)
    assert (m, n) == (4.0, 3) and 2.0 <= lo <= m <= hi <= 6.0


# ----------------------------------------------------------------------------- headline


def _long(rows):
    return pd.DataFrame(rows, columns=["fold", "pair_id", "method", "protocol", "metric", "value"])


def test_headline_paired_difference_aligns_pairs_not_rows():
    base = [10.0, 20.0, 30.0, 40.0]
    rows = [(p // 2, p, "raw_feature_nn", "fair", "dtw_mt", v) for p, v in enumerate(base)]
    model = [9.0, 18.0, 27.0, 36.0]  # 1, 2, 3, 4 below the baseline on each pair
    rows += [(p // 2, p, "rnn_mdn_full", "fair", "dtw_mt", v) for p, v in reversed(list(enumerate(model)))]
    rows += [(p // 2, p, "stand_still", "fair", "dtw_mt", 1.0) for p in range(4)]  # not a retrieval
    t = headline_table(_long(rows), n_resamples=1000)
    assert list(t.columns) == COLUMNS
    diff = t[t.metric == "dtw_mt_paired_diff"].iloc[0]
    assert diff.method == "rnn_mdn_full" and diff.protocol == "fair"
    assert diff["mean"] == pytest.approx(-2.5) and -4.0 <= diff.ci_low < diff.ci_high <= -1.0
    assert (diff.n_folds, diff.n_pairs) == (2, 4)
    base_row = t[(t.method == "raw_feature_nn") & (t.metric == "dtw_mt")].iloc[0]
    assert base_row["mean"] == 25.0 and base_row.ci_low >= 10.0 and base_row.ci_high <= 40.0


def test_headline_rows_keep_first_appearance_order_and_are_reproducible():
    rows = [
        (0, p, m, "fair", k, float(p * len(m) % 7))
        for m in ("stand_still", "dme_nn", "rnn_mdn_full")
        for k in ("dtw_mt", "accuracy")
        for p in range(6)
    ]
    scores = _long(rows)
    t = headline_table(scores, n_resamples=300, seed=2)
    assert t.method.tolist()[:6] == ["stand_still", "stand_still", "dme_nn", "dme_nn", "rnn_mdn_full", "rnn_mdn_full"]
    assert t.metric.tolist()[:2] == ["dtw_mt", "accuracy"] and t.index.tolist() == list(range(len(t)))
    pd.testing.assert_frame_equal(t, headline_table(scores, n_resamples=300, seed=2))
    values = scores[(scores.method == "dme_nn") & (scores.metric == "dtw_mt")].value
    row = t[(t.method == "dme_nn") & (t.metric == "dtw_mt")].iloc[0]
    assert (row.ci_low, row.ci_high) == mean_ci(values, n_resamples=300, seed=2)[1:3]
    diff = t[t.metric == "dtw_mt_paired_diff"].iloc[0]
    model = scores[(scores.method == "rnn_mdn_full") & (scores.metric == "dtw_mt")].value.to_numpy()
    assert (diff.ci_low, diff.ci_high) == paired_difference_ci(model, values.to_numpy(), n_resamples=300, seed=2)[1:3]
    assert diff.ci_low < diff.ci_high  # the differences vary, so the seed and resample count matter


def test_best_of_reads_only_its_protocol_metric_and_candidates():
    rows = [
        ("dme_nn", "fair", "dtw_mt", 5.0),
        ("raw_feature_nn", "fair", "dtw_mt", 6.0),
        ("raw_feature_nn", "fair", "accuracy", 0.1),
        ("knn_medoid", "thesis", "dtw_mt", 1.0),
        ("nn_replay", "thesis", "dtw_mt", 2.0),
        ("oracle_retrieval", "fair", "dtw_mt", 0.5),  # a ceiling, never a competitor
        ("random_replay_rmbr", "fair", "dtw_mt", 4.0),  # the control: a competitor, not a retrieval
        ("dme_nn", "fair", "dtw_mt_expert", 9.0),
        ("raw_pool_mbr", "fair", "dtw_mt_expert", 8.0),
        ("random_replay_rmbr", "fair", "dtw_mt_expert", 8.5),
        ("dme_nn", "fair", "success", 0.2),
        ("raw_pool_mbr", "fair", "success", 0.1),
        ("random_replay_rmbr", "fair", "success", 0.3),
    ]
    t = pd.DataFrame([(m, p, k, v, v, v, 1, 1) for m, p, k, v in rows], columns=COLUMNS)
    assert COMPETITORS == (*RETRIEVAL, "random_replay_rmbr")
    assert best_of(t, "fair", RETRIEVAL, "dtw_mt") == "dme_nn"
    assert best_of(t, "fair", COMPETITORS, "dtw_mt") == "random_replay_rmbr"
    assert best_of(t, "thesis", RETRIEVAL, "dtw_mt") == "knn_medoid"
    assert best_of(t, "fair") == "raw_pool_mbr"  # defaults: every competitor, on the headline metric
    assert best_of(t, "fair", RETRIEVAL) == "raw_pool_mbr"
    # success is better higher
    assert best_of(t, "fair", COMPETITORS, "success") == "random_replay_rmbr"
    assert best_of(t, "fair", RETRIEVAL, "success") == "dme_nn"


def test_wide_formats_mean_and_interval_and_sorts_by_dtw():
    t = pd.DataFrame(
        [
            ("a", "fair", "dtw_mt", 9.0, 8.0, 10.0, 1, 4),
            ("b", "fair", "dtw_mt", 3.0, np.nan, np.nan, 1, 1),
            ("a", "fair", "accuracy", 0.25, 0.0, 0.5, 1, 4),
            ("b", "fair", "accuracy", 1.0, 1.0, 1.0, 1, 1),
            ("c", "thesis", "dtw_mt", 1.0, 1.0, 1.0, 1, 1),
        ],
        columns=COLUMNS,
    )
    w = wide(t, "fair", metrics=("dtw_mt", "accuracy"))
    assert w.index.tolist() == ["b", "a"] and w.columns.tolist() == ["dtw_mt", "accuracy"]
    assert w.loc["a", "dtw_mt"] == "9.00 [8.00, 10.00]" and w.loc["b", "dtw_mt"] == "3.00"
    assert w.loc["a", "accuracy"] == "0.25 [0.00, 0.50]"
    # by default: the headline metric first, rows sorted by it; metrics absent from the table are left out
    t = pd.DataFrame(
        [
            ("a", "fair", "dtw_mt_expert", 9.0, 8.0, 10.0, 1, 4),
            ("b", "fair", "dtw_mt_expert", 12.0, 11.0, 13.0, 1, 4),
            ("a", "fair", "dtw_mt", 9.0, 8.0, 10.0, 1, 4),
            ("b", "fair", "dtw_mt", 2.0, 1.0, 3.0, 1, 4),  # better on the published metric: not the order
            ("a", "fair", "success", 0.5, 0.25, 0.75, 1, 4),
            ("b", "fair", "success", 0.0, 0.0, 0.0, 1, 4),
        ],
        columns=COLUMNS,
    )
    w = wide(t, "fair")
    assert w.index.tolist() == ["a", "b"] and w.columns.tolist() == ["dtw_mt_expert", "success", "dtw_mt"]
    assert w.loc["b", "success"] == "0.00 [0.00, 0.00]"


# ----------------------------------------------------------------------------- retrieval methods


def test_raw_feature_nn_is_cosine_not_dot_product():
    train = np.array([[10.0, 0.0], [1.0, 1.0]])
    assert retrieval.raw_feature_nn(np.array([[1.0, 0.9]]), train).tolist() == [1]  # dot would pick row 0


def test_raw_features_normalise_each_half():
    f = retrieval.raw_features(
        np.array([[0.0, 2.0], [0.0, 0.0], [0.0, 0.5]]), np.array([[3.0, 4.0], [1.0, 0.0], [0.3, 0.4]])
    )
    np.testing.assert_allclose(f, [[0.6, 0.8, 0.0, 1.0], [1.0, 0.0, 0.0, 0.0], [0.6, 0.8, 0.0, 1.0]])
    short = np.array([[0.3, 0.0], [0.0, 0.5]])  # training rows shorter than 1 are normalised too
    assert retrieval.raw_feature_nn(np.array([[1.0, 1.1]]), short).tolist() == [1]


def test_neighbours_keep_the_order_of_equals():
    sims = np.random.default_rng(0).integers(0, 3, size=200).astype(float)  # many ties
    train = np.stack([sims, np.zeros(200)], axis=1)
    got = retrieval.neighbours(np.array([[1.0, 0.0]]), train, 200)[0]
    want = [i for v in (2.0, 1.0, 0.0) for i in np.flatnonzero(sims == v)]  # by value, then by row
    assert got.tolist() == want


def test_chance_draws_edges():
    from trajsynth.evaluation.baselines import chance_baseline

    assert chance_baseline(3, 1, n_draws=1, seed=0).tolist() == [[0], [0], [0]]  # one demonstration, one draw
    assert chance_baseline(0, 4, n_draws=2).shape == (0, 2)
    assert chance_baseline(0, 4, n_draws=2, pair_major=True).shape == (0, 2)
    with pytest.raises(ValueError, match="n_queries >= 0"):
        chance_baseline(-1, 4, n_draws=2)
    with pytest.raises(ValueError, match="no training demonstration"):
        chance_baseline(3, 0)


def test_neighbours_and_medoid_break_ties_towards_the_first():
    assert retrieval.neighbours(np.array([[1.0, 0.0]]), np.array([[1.0, 0.0], [1.0, 0.0], [2.0, 0.0]]), 3).tolist() == [
        [2, 0, 1]
    ]
    dtw = np.array([[0, 1, 1], [1, 0, 1], [1, 1, 0.0]])  # every candidate equally central
    assert methods.medoid(np.array([[2, 0, 1]]), dtw).tolist() == [2]
    dtw = np.array([[0, 1, 5], [1, 0, 1], [5, 1, 0.0]])  # 1 is the middle one
    assert methods.medoid(np.array([[0, 2, 1], [0, 2, 1]]), dtw).tolist() == [1, 1]


def test_stand_still_and_replay_by_hand():
    start = still(30, steps=1, gripper="hold", position=(0.1, 0.2, 0.3))[0]
    held = methods.stand_still(start[None], 4)
    assert held.shape == (1, 4, 10) and (held[0] == start).all()
    src = path([(0, 0, 0), (0.1, 0, 0), (0.1, 0.2, 0)], yaw_deg=10.0, gripper="close")
    src[1:, 6:] = quat_z(25.0)  # turns 15 degrees after the first waypoint
    out = methods.replay(src[None], start[None])[0]
    np.testing.assert_allclose(out[:, 3:6], [[0.1, 0.2, 0.3], [0.2, 0.2, 0.3], [0.2, 0.4, 0.3]], atol=1e-12)
    np.testing.assert_allclose(np.abs(out[:, 6:] @ quat_z(45.0))[1:], 1.0, atol=1e-12)  # 30 + 15 degrees
    assert (out[:, GRIPPER["close"]] == 1).all()


# ----------------------------------------------------------------------------- baselines


def test_retrieval_distances_pair_draws_with_the_experts():
    experts = np.stack([still(0), still(15)])
    draws = np.stack([np.stack([still(7.5), still(15)]), np.stack([still(45), still(0)])])  # (2 draws, 2 pairs)
    np.testing.assert_allclose(retrieval_distances(draws, experts), [[2.0, 0.0], [12.0, 4.0]])
    r = evaluate_retrieval(draws, experts)
    assert r == {"dtw_mt_mean": pytest.approx(4.5), "accuracy": 0.75}


def test_expert_of_demo_zero_is_an_expert():
    from trajsynth.evaluation.baselines import expert_demos

    dtw = np.array([[0.0, 1.0, 9.0], [1.0, 0.0, 9.0], [9.0, 9.0, 0.0]])
    assert expert_demos(dtw, np.array([0, 0, 1]), np.array([0, 1])).tolist() == [0, 2]


def test_nearest_neighbour_shapes():
    from trajsynth.evaluation.baselines import nearest_neighbour

    assert nearest_neighbour(np.array([[1.0, 2.0]]), np.array([[3.0, 0.0]])).tolist() == [0]  # one demo is enough
    for bad in (np.array([1.0, 2.0]), np.ones((1, 3))):
        with pytest.raises(ValueError, match=r"\(P, M\) and \(D, M\)"):
            nearest_neighbour(bad, np.ones((2, 2)))
    with pytest.raises(ValueError, match=r"\(P, M\) and \(D, M\)"):
        nearest_neighbour(np.ones((1, 2)), np.ones(2))
    with pytest.raises(ValueError, match="no training demonstration"):
        nearest_neighbour(np.ones((1, 2)), np.ones((0, 2)))


def test_retrieval_of_one_pair_and_refused_shapes():
    assert evaluate_retrieval(still(7.5)[None], still(0)[None]) == {"dtw_mt_mean": pytest.approx(2.0), "accuracy": 1.0}
    with pytest.raises(ValueError, match="same n"):
        retrieval_distances(np.stack([still(0)] * 2), still(0))  # experts not (n, T, 10)
    with pytest.raises(ValueError, match="same n"):
        retrieval_distances(still(0), still(0)[None])  # retrieved not (n, T, 10)
    with pytest.raises(ValueError, match="nothing to evaluate"):
        evaluate_retrieval(np.zeros((0, T, 10)), np.zeros((0, T, 10)))


# ----------------------------------------------------------------------------- the synthesis tables


def test_gripper_share_difference_pairs_samples_with_their_expert_and_keeps_column_order():
    experts = np.stack([with_statuses(["open"] * 4), with_statuses(["close"] * 4)])
    one = np.stack([with_statuses(["open", "open", "close", "hold"]), with_statuses(["close"] * 4)])
    np.testing.assert_allclose(gripper_share_difference(one, experts), [0.25, 0.125, 0.125])  # pair 0: .5 .25 .25
    samples = np.stack(
        [
            np.stack([with_statuses(["close"] * 4), with_statuses(["open"] * 4)]),
            np.stack([with_statuses(["hold"] * 4), with_statuses(["close"] * 4)]),
        ]
    )  # (2, 2, 4, 10)
    # cases: (close vs open) 1 1 0, (open vs open) 0 0 0, (hold vs close) 0 1 1, (close vs close) 0 0 0
    np.testing.assert_allclose(gripper_share_difference(samples, experts), [0.25, 0.5, 0.25])


def test_statistics_rows_group_by_initial_status():
    trajs = np.stack(
        [
            with_statuses(["open", "open", "close", "close"]),
            with_statuses(["open", "hold", "hold", "hold"]),
            with_statuses(["close", "close", "close", "close"]),
        ]
    )
    rows = statistics_rows(trajs, "train")
    assert rows.index.tolist() == ["open (train)", "close (train)"]  # no trajectory starts with hold
    assert rows.columns.tolist() == [
        "n",
        "pct_open",
        "pct_close",
        "pct_hold",
        "transitions",
        "translation_m",
        "rotation_rad",
    ]
    assert rows.loc["open (train)", "n"] == 2 and rows.loc["close (train)", "n"] == 1
    assert rows.loc["open (train)", ["pct_open", "pct_close", "pct_hold"]].tolist() == [37.5, 25.0, 37.5]
    assert rows.loc["open (train)", "transitions"] == 1.0 and rows.loc["close (train)", "transitions"] == 0.0


def test_hallucination_tables_ask_for_every_status_with_its_own_seed():
    gen = FakeGenerator("none")
    train = np.stack([with_statuses(["hold"] * 4)])
    test = np.stack([with_statuses(["close"] * 4)])
    table, samples = hallucination_tables(gen, train, test, n=3, bias=2.0, seed=10)
    assert [c["status"] for c in gen.calls] == ["open", "close", "hold"]
    assert [c["seed"] for c in gen.calls] == [10, 11, 12] and {c["bias"] for c in gen.calls} == {2.0}
    assert list(samples) == ["open", "close", "hold"] and samples["close"].shape == (3, 4, 10)
    assert table.index.tolist() == [
        "open (sampled)",
        "close (sampled)",
        "hold (sampled)",
        "hold (train)",
        "close (test)",
    ]
    assert table.loc["close (sampled)", "n"] == 3 and table.loc["close (sampled)", "pct_hold"] == 50.0


def test_summary_row_by_hand():
    experts = np.stack([still(0), still(15)])
    sets = np.stack([np.stack([still(7.5), still(45)]), np.stack([still(15), still(15)])])  # pair means 7 and 0
    row = summary_row("m", sets, experts)
    assert list(row) == [
        "model",
        "dtw_mt",
        "dtw_mt_ci_low",
        "dtw_mt_ci_high",
        "accuracy",
        "interaction_translation_cm",
        "interaction_rotation_deg",
    ]
    assert row["model"] == "m" and row["dtw_mt"] == pytest.approx(3.5)
    assert 0.0 <= row["dtw_mt_ci_low"] <= 3.5 <= row["dtw_mt_ci_high"] <= 7.0
    assert row["accuracy"] == pytest.approx((0.5 + 1.0) / 2)
    assert row["interaction_rotation_deg"] == pytest.approx(((7.5 + 45) / 2 + 0) / 2)


def _synthesis_inputs():
    # demo 0, 1: the experts (open, yaw 0 and 15); demo 2: the neighbour of both (closed, yaw 45);
    # demo 3: the chance draw (hold, yaw 30)
    traj25 = np.stack([still(0), still(15), still(45, gripper="close"), still(30, gripper="hold")])
    return traj25, np.zeros((2, 3)), np.array([0, 1]), np.array([2, 2]), np.array([[3, 3], [3, 3]])


def test_synthesis_tables_by_hand():
    traj25, emb, expert_ids, nn_ids, chance_ids = _synthesis_inputs()
    gens = {"none": FakeGenerator("none"), "full": FakeGenerator("full")}
    out = synthesis_tables(gens, "full", traj25, emb, expert_ids, nn_ids, chance_ids, n_samples=2, bias=1.0, seed=5)

    t53 = out["table_5_3"].set_index("model")
    assert t53.index.tolist() == ["none", "full", "stand_still", "nn_replay"]
    # from the expert's pose with the neighbour's (closed) gripper: samples 7.5 and 15 degrees off, doubled
    assert t53.loc["full", "dtw_mt"] == pytest.approx(6.0) and t53.loc["full", "accuracy"] == 1.0
    assert t53.loc["stand_still", "dtw_mt"] == pytest.approx(0.0)  # the expert's pose held: zero cost
    assert t53.loc["nn_replay", "dtw_mt"] == pytest.approx(0.0)  # the neighbour does not move either
    thesis_call = gens["full"].calls[0]
    np.testing.assert_allclose(thesis_call["start_pose"], traj25[expert_ids, 0, 3:10])
    assert thesis_call["first_gripper"].tolist() == [1, 1] and thesis_call["seed"] == 6 and thesis_call["bias"] == 1.0

    t54 = out["table_5_4"].set_index("model")
    assert t54.index.tolist() == ["nearest_neighbour", "stand_still", "rnn_none", "rnn_full"]
    assert t54.loc["nearest_neighbour", "dtw_mt"] == pytest.approx((24.0 + 16.0) / 2)  # 45 and 30 degrees, doubled
    assert t54.loc["stand_still", "dtw_mt"] == pytest.approx(20.0)
    # from the neighbour's pose (45 degrees): 52.5, 60 against 0 and 37.5, 45 against 15, doubled
    assert t54.loc["rnn_full", "dtw_mt"] == pytest.approx(((28 + 32) / 2 + (20 + 24) / 2) / 2)
    assert t54.loc["rnn_full", "accuracy"] == 0.0
    fair_call = gens["full"].calls[1]
    np.testing.assert_allclose(fair_call["start_pose"], traj25[nn_ids, 0, 3:10])
    assert fair_call["seed"] == 5 + 100 + 1 and gens["none"].calls[1]["seed"] == 5 + 100

    t55 = out["table_5_5"].set_index("model")
    assert t55.index.tolist() == ["chance", "nearest_neighbour", "rnn_none", "rnn_full"]
    assert t55.columns.tolist() == ["open", "close", "hold"]
    assert t55.loc["chance"].tolist() == [1.0, 0.0, 1.0]  # hold instead of open
    assert t55.loc["nearest_neighbour"].tolist() == [1.0, 1.0, 0.0]  # closed instead of open
    assert t55.loc["rnn_full"].tolist() == [1.0, 1.0, 0.0]  # starts from the neighbour's closed gripper
    assert out["expert"].shape == (2, T, 10) and (out["nn"] == traj25[nn_ids]).all()
    assert out["generated"]["full"].shape == (2, 2, T, 10) and out["from_nn"]["none"].shape == (2, 2, T, 10)
    assert all(
        c["bias"] == 1.0 and c["embedding"] is not None and c["embedding"].shape == (2, 3)
        for g in gens.values()
        for c in g.calls
    )


def test_synthesis_tables_without_the_unconditioned_model_still_score_the_main_one():
    traj25, emb, expert_ids, nn_ids, chance_ids = _synthesis_inputs()
    out = synthesis_tables(
        {"full": FakeGenerator("full")},
        "full",
        traj25,
        emb,
        expert_ids,
        nn_ids,
        chance_ids,
        n_samples=1,
        bias=0.0,
        seed=0,
    )
    assert out["table_5_4"].model.tolist() == ["nearest_neighbour", "stand_still", "rnn_full"]
    assert out["table_5_5"].model.tolist() == ["chance", "nearest_neighbour", "rnn_full"]


def test_encoder_baselines_score_the_rows_the_synthesis_tables_publish():
    """The train_encoder stage's nn/* and chance/* metrics come from the functions behind the
    nearest-neighbour rows of Tables 5-4 and 5-5 and the chance row of Table 5-5: equal, not close."""
    from trajsynth.evaluation.baselines import retrieval_baselines

    traj25, emb, expert_ids, nn_ids, _ = _synthesis_inputs()
    traj25 = np.concatenate([traj25, still(10, gripper="close")[None]])
    chance_ids = np.array([[3, 4, 2], [4, 3, 0]])  # (n, draws): not every draw the same, so the layout matters
    out = synthesis_tables(
        {"full": FakeGenerator("full")},
        "full",
        traj25,
        emb,
        expert_ids,
        nn_ids,
        chance_ids,
        n_samples=1,
        bias=0.0,
        seed=0,
    )
    got = retrieval_baselines(traj25[nn_ids], traj25[chance_ids], traj25[expert_ids])
    t54, t55 = out["table_5_4"].set_index("model"), out["table_5_5"].set_index("model")
    assert got["nn/dtw_mt"] == t54.loc["nearest_neighbour", "dtw_mt"]
    assert got["nn/accuracy"] == t54.loc["nearest_neighbour", "accuracy"]
    for status in ("open", "close", "hold"):
        assert got[f"nn/share_diff_{status}"] == t55.loc["nearest_neighbour", status]
        assert got[f"chance/share_diff_{status}"] == t55.loc["chance", status]
    # chance: the mean over every (draw, pair) case, each draw against its own pair's expert
    expert = traj25[expert_ids]
    cases = [dtw_mt(traj25[chance_ids[i, k]], expert[i]) for k in range(3) for i in range(2)]
    assert got["chance/dtw_mt"] == pytest.approx(np.mean(cases))
    assert got["chance/accuracy"] == pytest.approx(np.mean(np.array(cases) < 10))


def test_chance_draw_orders_lay_out_one_stream():
    """Draw by draw and pair by pair read the same generator numbers, in two layouts."""
    from trajsynth.evaluation.baselines import chance_baseline

    by_draw = chance_baseline(4, 50, n_draws=3, seed=7)
    by_pair = chance_baseline(4, 50, n_draws=3, seed=7, pair_major=True)
    assert by_draw.shape == by_pair.shape == (4, 3)
    np.testing.assert_array_equal(by_draw.T.ravel(), by_pair.ravel())
    assert not np.array_equal(by_draw, by_pair)


def test_score_generator_both_ways():
    traj25, emb, expert_ids, nn_ids, _ = _synthesis_inputs()
    traj25[2, 1:] = still(60, steps=T - 1, gripper="open")  # only the neighbour's first waypoint is its start
    gen = FakeGenerator("full")
    out = score_generator(gen, traj25, emb, expert_ids, nn_ids, n_samples=2, bias=0.5, seed=1)
    assert out["dtw_mt"] == pytest.approx(6.0) and out["accuracy"] == 1.0
    assert out["dtw_mt_from_nn"] == pytest.approx(26.0) and out["accuracy_from_nn"] == 0.0
    assert "model" not in out and "model_from_nn" not in out
    assert {c["bias"] for c in gen.calls} == {0.5} and [c["seed"] for c in gen.calls] == [1, 1]
    assert all(c["embedding"] is emb for c in gen.calls)
    assert [c["first_gripper"].tolist() for c in gen.calls] == [[1, 1], [1, 1]]  # the neighbour's, both ways


# ----------------------------------------------------------------------------- one fold's pieces


def _fold_dataset():
    # pairs 0, 1 train (demos 0-2 and 3-4), pair 2 test (demos 5, 6)
    traj = np.stack(
        [still(0), still(7.5), still(60), still(30, gripper="hold"), still(37.5, gripper="hold"), still(5), still(50)]
    )
    demos = pd.DataFrame({"pair_id": [0, 0, 0, 1, 1, 2, 2]})
    dtw = np.array([[dtw_mt(a, b) for b in traj] for a in traj])
    ds = SimpleNamespace(
        traj25=traj,
        traj15=traj,
        demos=demos,
        pc_grid=np.array([[1.0, 0.0], [0.0, 1.0], [0.1, 1.0]]),
        bow=np.array([[1.0], [1.0], [1.0]]),
    )
    return ds, dtw


def test_optimal_among_reads_only_the_candidates():
    ds, dtw = _fold_dataset()
    demo_pair = ds.demos.pair_id.to_numpy()
    # pair 0 among all its demos: demo 1 (7.5) is closest on average to 0 and 60
    assert folds.optimal_among(dtw, demo_pair, np.array([0, 1]), np.arange(5)).tolist() == [1, 3]
    # with demo 1 not a candidate, pair 0's optimal is demo 0; pair 2 has no candidate: -1
    assert folds.optimal_among(dtw, demo_pair, np.array([0, 2]), np.array([0, 2, 3, 4])).tolist() == [0, -1]


def test_retrieve_maps_every_answer_to_dataset_demos():
    ds, dtw = _fold_dataset()
    s = fold_settings(k=2, chance_draws=3, seed=5)
    train_demos = np.arange(5)
    train_emb = np.array([[0.0, 1.0], [0.0, 2.0], [0.0, 0.5], [1.0, 0.0], [3.0, 0.0]])
    pair_emb = np.array([[9.0, 9.0], [9.0, 9.0], [1.0, 0.1]])  # pair 2 looks like demos 4 then 3
    r = fold_retrieval.retrieve(ds, dtw, np.array([2]), pair_emb, train_emb, train_demos, np.array([0, 1]), s)
    assert r.nn.tolist() == [4] and r.knn_medoid.tolist() == [4]  # k=2: medoid of (4, 3) on ties is the first
    # raw features: pair 2's grid is closest to pair 1's, whose optimal demo (of two) is the first, demo 3
    assert r.raw_nn.tolist() == [3]
    from trajsynth.evaluation.baselines import chance_baseline

    assert r.chance.tolist() == train_demos[chance_baseline(1, 5, n_draws=3, seed=5)].tolist()  # the fold's seed
    # the control's candidates: control_candidates (100) training demonstrations from a stream of their own
    want = train_demos[np.random.default_rng(5 + 7).integers(0, 5, size=(1, 100))]
    assert r.random_demos.shape == (1, 100) and (r.random_demos == want).all()
    # the pool: every demonstration of both training pairs, each with its pair's weight
    assert [p.tolist() for p in r.pool] == [[0, 1, 2, 3, 4]]
    cos0, cos1 = (1 + 0.1 / np.hypot(0.1, 1)) / 2, (1 + 1 / np.hypot(0.1, 1)) / 2  # pair 2 against pairs 0 and 1
    w = r.pool_weights[0]
    assert w.sum() == pytest.approx(1.0) and w[0] / w[3] == pytest.approx(
        np.exp(-(cos1 - cos0) / s.evaluate.pool_temperature)
    )


@pytest.mark.parametrize("temperature, pick", [(1e6, 1), (0.1, 3)])
def test_pool_pick_is_the_weighted_medoid(temperature, pick):
    # yaws 0, 7.5, 60 (open) and 30, 37.5 (hold): summed DTW-MT 54, 44, 58, 46, 50, so demo 1 when both
    # pairs weigh alike; when pair 1 (demos 3, 4) dominates, demos 3 and 4 tie at 2 + w0 * (44 vs 48): demo 3
    ds, dtw = _fold_dataset()
    s = fold_settings(k=2, pool_pairs=2, pool_temperature=temperature)
    r = fold_retrieval.retrieve(
        ds, dtw, np.array([2]), np.ones((3, 2)), np.ones((5, 2)), np.arange(5), np.array([0, 1]), s
    )
    assert r.pool_mbr.tolist() == [pick]
    one = fold_settings(k=2, pool_pairs=1, pool_temperature=temperature)
    r1 = fold_retrieval.retrieve(
        ds, dtw, np.array([2]), np.ones((3, 2)), np.ones((5, 2)), np.arange(5), np.array([0, 1]), one
    )
    assert r1.pool[0].tolist() == [3, 4] and r1.pool_weights[0].tolist() == [0.5, 0.5]  # the nearest pair alone


def test_answers_give_each_method_its_own_trajectories():
    ds, _ = _fold_dataset()
    r = fold_retrieval.Retrieval(
        nn=np.array([3]),
        knn_medoid=np.array([1]),
        raw_nn=np.array([2]),
        chance=np.array([[0, 4]]),
        pool=[np.array([0, 1])],
        pool_weights=[np.array([0.5, 0.5])],
        pool_mbr=np.array([0]),
        random_demos=np.array([[3, 1]]),  # the control's candidates: hold (yaw 30), open (yaw 7.5)
        far_direction=np.array([3.0, 0.0, 4.0]),
    )
    s = fold_settings(
        n_samples=2,
        decodings=[
            Decoding("rmbr", start="pool", selection="pool", n_candidates=2),
            Decoding("mbr", start="nn", selection="self", n_candidates=3),
        ],
    )
    gens = {"none": FakeGenerator("none"), "full": FakeGenerator("full")}
    bias = {"none": 0.0, "full": 3.0, "none_rmbr": 0.5, "none_mbr": 0.0, "full_rmbr": 2.5, "full_mbr": 3.5}
    out = fold_answers.answers(ds, r, np.zeros((1, 2)), gens, bias, s, "fair", seed=7)
    assert list(out) == [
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
        "rnn_mdn_none",
        "rnn_mdn_full",
        "rnn_mdn_none_rmbr",
        "rnn_mdn_none_mbr",
        "rnn_mdn_full_rmbr",
        "rnn_mdn_full_mbr",
    ]
    assert (out["dme_nn"] == ds.traj25[[3]]).all() and (out["knn_medoid"] == ds.traj25[[1]]).all()
    assert (out["raw_feature_nn"] == ds.traj25[[2]]).all() and (out["chance"] == ds.traj25[[[0, 4]]]).all()
    assert (out["raw_pool_mbr"] == ds.traj25[[0]]).all()
    assert (out["stand_still"] == ds.traj25[3][:1]).all()
    # 1 m along the training demonstrations' mean start direction (3, 0, 4) / 5, identity, closed
    np.testing.assert_allclose(out["hover_far"], still(0, steps=T, gripper="close", position=(0.6, 0, 0.8))[None])
    # the control: both candidates replayed from the pool pick's start (yaw 0); against the pool (yaw 0 and
    # 7.5, open) the closed-gripper one costs 0.5 * 0 + 0.5 * 2 * 2 = 2, the open one 0.5 * 0 + 0.5 * 2 = 1
    np.testing.assert_allclose(out["random_replay_rmbr"], still(0, steps=T)[None], atol=1e-12)
    # one draw per generator, start and bias (seed + 100 * k + group), as many samples as its largest decoding:
    # none's samples and its mbr share the neighbour's start and bias 0, so one draw of 3 serves both
    plain, rmbr, mbr = gens["full"].calls
    assert [(c["bias"], c["seed"], c["n_samples"]) for c in (plain, rmbr, mbr)] == [
        (3.0, 107, 2),
        (2.5, 108, 2),
        (3.5, 109, 3),
    ]
    assert plain["first_gripper"].tolist() == [GRIPPER["hold"]]
    assert [(c["bias"], c["seed"], c["n_samples"]) for c in gens["none"].calls] == [(0.0, 7, 3), (0.5, 8, 2)]
    assert out["rnn_mdn_none"].shape == (1, 2, T, 10)  # the first 2 of the shared 3: yaw 37.5, 45 (hold)
    np.testing.assert_allclose(out["rnn_mdn_none"][0, 1], still(45, steps=T, gripper="hold"), atol=1e-12)
    np.testing.assert_allclose(rmbr["start_pose"], ds.traj25[[0], 0, 3:10])  # the pool pick's start (yaw 0, open)
    assert rmbr["first_gripper"].tolist() == [GRIPPER["open"]]
    np.testing.assert_allclose(mbr["start_pose"], ds.traj25[[3], 0, 3:10])  # the neighbour's (yaw 30, hold)
    # pool selection: samples at yaw 7.5 and 15 against the pool (yaw 0, 7.5): 1.0 vs 3.0, the first
    np.testing.assert_allclose(out["rnn_mdn_full_rmbr"], still(7.5, steps=T)[None], atol=1e-12)
    # self selection: samples at yaw 37.5, 45, 52.5 (hold): the middle one is their medoid
    np.testing.assert_allclose(out["rnn_mdn_full_mbr"], still(45, steps=T, gripper="hold")[None], atol=1e-12)
    thesis = fold_answers.answers(ds, r, np.zeros((1, 2)), gens, bias, s, "thesis", expert_traj=ds.traj25[[5]], seed=0)
    # under the thesis protocol the pool decoding starts from the expert's pose with the pick's gripper
    np.testing.assert_allclose(gens["full"].calls[-2]["start_pose"], ds.traj25[[5], 0, 3:10])
    assert gens["full"].calls[-2]["first_gripper"].tolist() == [GRIPPER["open"]]
    np.testing.assert_allclose(thesis["stand_still"][0, :, 3:10], np.repeat(ds.traj25[5, :1, 3:10], T, axis=0))
    assert (thesis["stand_still"][0, :, GRIPPER["hold"]] == 1).all()  # the retrieved gripper, never the expert's


def test_answers_far_away_and_scaled_floors_by_hand():
    # demo 0: the pool pick, 10 cm out along x; demo 1: the neighbour (hold, yaw 30), 20 cm out along y;
    # demo 2: the expert (yaw 5) at (0.3, 0, 0.4), read only by the thesis protocol
    traj = np.stack(
        [
            still(0, steps=T, position=(0.1, 0, 0)),
            still(30, steps=T, gripper="hold", position=(0, 0.2, 0)),
            still(5, steps=T, position=(0.3, 0, 0.4)),
        ]
    )
    ds = SimpleNamespace(traj25=traj, traj15=traj)
    r = fold_retrieval.Retrieval(
        nn=np.array([1]),
        knn_medoid=np.array([0]),
        raw_nn=np.array([0]),
        chance=np.array([[0]]),
        pool=[np.array([0, 1])],
        pool_weights=[np.array([0.5, 0.5])],
        pool_mbr=np.array([0]),
        random_demos=np.array([[0]]),
        far_direction=np.array([0.0, 0.0, -2.0]),
    )
    s = fold_settings()
    fair = fold_answers.answers(ds, r, np.zeros((1, 2)), {}, {}, s, "fair", seed=0)
    thesis = fold_answers.answers(ds, r, np.zeros((1, 2)), {}, {}, s, "thesis", expert_traj=traj[[2]], seed=0)
    hover = still(0, steps=T, gripper="close", position=(0, 0, -1.0))[None]
    for out in (fair, thesis):  # neither reads the start pose
        np.testing.assert_allclose(out["hover_far"], hover)
        np.testing.assert_allclose(out["raw_pool_mbr_x2"], still(0, steps=T, position=(0.2, 0, 0))[None])
        np.testing.assert_allclose(out["raw_pool_mbr_x3"], still(0, steps=T, position=(0.3, 0, 0))[None])
    # the protocol's start pushed out along its own direction to 1 m, orientation and gripper kept
    far_start = still(30, steps=T, gripper="hold", position=(0, 1.0, 0))[None]
    np.testing.assert_allclose(fair["stand_still_far"], far_start, atol=1e-12)
    # thesis: the expert's pose (0.3, 0, 0.4) -> (0.6, 0, 0.8), yaw 5, with the retrieved (hold) gripper
    far_expert = still(5, steps=T, gripper="hold", position=(0.6, 0, 0.8))[None]
    np.testing.assert_allclose(thesis["stand_still_far"], far_expert, atol=1e-12)
    # the control replays its one candidate (the pool pick itself) from the pool pick's start, or the expert's
    np.testing.assert_allclose(fair["random_replay_rmbr"], traj[[0]], atol=1e-12)
    np.testing.assert_allclose(thesis["random_replay_rmbr"], traj[[2]], atol=1e-12)


class BiasedGenerator(FakeGenerator):
    """Worse the further the bias is from 2: sample yaw grows with |bias - 2|."""

    def generate(self, embedding, start_pose, first_gripper, *, n_samples, bias, seed):
        out = super().generate(embedding, start_pose, first_gripper, n_samples=n_samples, bias=bias, seed=seed)
        out[..., 6:] = quat_z(7.5 * abs(bias - 2.0))
        return out


def test_choose_bias_takes_the_lowest_validation_score():
    ds, _ = _fold_dataset()
    r = fold_retrieval.Retrieval(
        nn=np.array([0]),
        knn_medoid=np.array([0]),
        raw_nn=np.array([0]),
        chance=np.array([[0]]),
        pool=[np.array([3])],
        pool_weights=[np.array([1.0])],
        pool_mbr=np.array([3]),
        random_demos=np.array([[0]]),
        far_direction=np.zeros(3),
    )
    s = fold_settings(bias_grid=[0.0, 1.0, 2.0, 3.0], n_samples=2, seed=4)
    gen = BiasedGenerator("full")
    chosen = fold_answers.choose_biases("full", gen, ds, r, np.zeros((1, 2)), np.array([0]), s)
    bias, per = chosen["full"]  # the thesis's samples: no decodings in s
    assert set(chosen) == {"full"} and bias == 2.0
    assert per == pytest.approx({0.0: 4.0, 1.0: 2.0, 2.0: 0.0, 3.0: 2.0})
    assert {c["n_samples"] for c in gen.calls} == {2} and {c["seed"] for c in gen.calls} == {4}
    # a decoding is chosen the same way, from its own start (the pool pick, demo 3: hold) with its own samples;
    # decodings of one start draw once per bias, as many samples as the largest needs
    s.evaluate.decodings = [
        Decoding("d", start="pool", selection="self", n_candidates=3),
        Decoding("e", start="pool", selection="none", n_candidates=5),
    ]
    gen = BiasedGenerator("full")
    chosen = fold_answers.choose_biases("full", gen, ds, r, np.zeros((1, 2)), np.array([0]), s)
    assert set(chosen) == {"full", "full_d", "full_e"}
    bias, per = chosen["full_d"]
    assert bias == 2.0 and per[0.0] == pytest.approx(8.0)  # yaw 15 off (4) and hold against open (x 2)
    assert chosen["full_e"][1] == pytest.approx(per)  # the same start and samples, scored as a set
    assert len(gen.calls) == 2 * len(s.evaluate.bias_grid)  # one draw per start and bias
    by_start = {c["first_gripper"].tolist()[0]: c["n_samples"] for c in gen.calls}
    assert by_start[GRIPPER["hold"]] == 5 and by_start[GRIPPER["open"]] == 2


def test_decode_many_draws_once_when_the_starts_agree():
    # the thesis protocol gives every decoding the expert's start: "nn" and "pool" then share one draw
    start = np.concatenate([[0.0, 0.0, 1.0], np.zeros(3), [0.0, 0.0, 0.0, 1.0]])[None]  # open, at the origin
    gen = FakeGenerator("full")
    decodings = [
        ("a", Decoding("a", start="nn", selection="none", n_candidates=2), 1.0),
        ("b", Decoding("b", start="pool", selection="none", n_candidates=4), 1.0),
        ("c", Decoding("c", start="pool", selection="none", n_candidates=1), 2.0),
    ]
    pool = [still(0, steps=T)[None]]
    out = decode_many(gen, decodings, np.zeros((1, 2)), {"nn": start, "pool": start.copy()}, pool, [[1.0]], seed=3)
    assert [(c["n_samples"], c["bias"], c["seed"]) for c in gen.calls] == [(4, 1.0, 3), (1, 2.0, 4)]
    assert list(out) == ["a", "b", "c"] and out["a"].shape == (1, 2, T, 10) and out["b"].shape == (1, 4, T, 10)
    np.testing.assert_array_equal(out["a"], out["b"][:, :2])  # the first n of the group's draw
    other = FakeGenerator("full")
    decode_many(other, decodings[:2], np.zeros((1, 2)), {"nn": start, "pool": start + 0.1}, pool, [[1.0]], seed=3)
    assert [c["n_samples"] for c in other.calls] == [2, 4]  # different starts: a draw each


def test_score_fold_adds_the_three_ceilings():
    ds, _ = _fold_dataset()
    answers = {"fair": {"dme_nn": ds.traj25[[3]]}, "thesis": {"dme_nn": ds.traj25[[3]]}}
    t = fold_scoring.score_fold(ds, answers, np.array([2]), np.array([5]), oracle_pool=np.arange(5))
    dtw = t[t.metric == "dtw_mt"].set_index(["protocol", "method"])["value"]
    assert sorted(dtw.index) == sorted(
        (p, m) for p in ("fair", "thesis") for m in ("dme_nn", "oracle_retrieval", "same_pair", "same_pair_medoid")
    )
    assert dtw[("fair", "dme_nn")] == pytest.approx(2 * 25 / 3.75)  # hold vs open, 25 degrees
    assert dtw[("fair", "oracle_retrieval")] == pytest.approx(2.5 / 3.75)  # demo 1: 2.5 degrees off
    assert dtw[("thesis", "same_pair_medoid")] == pytest.approx(45 / 3.75)  # the pair's other demo: 50 vs 5
    assert dtw[("thesis", "same_pair")] == pytest.approx(45 / 3.75)  # two demos: 5 vs 50 and 50 vs 5
    assert set(t.pair_id) == {2}


def test_same_pair_is_every_two_distinct_demonstrations_and_same_pair_medoid_the_others_against_the_expert():
    ds, _ = _fold_dataset()
    answers = {"fair": {"dme_nn": ds.traj25[[3, 0]]}}
    pairs, experts = np.array([0, 1]), np.array([1, 3])
    t = fold_scoring.score_fold(ds, answers, pairs, experts, oracle_pool=np.arange(7))
    dtw = t[t.metric == "dtw_mt"].set_index(["method", "pair_id"])["value"]
    # pair 0 (yaws 0, 7.5, 60): medoid 1's others (0 and 60) cost 2 and 14, mean 8; every ordered
    # pair of two: (2 + 2 + 16 + 16 + 14 + 14) / 6 = 32 / 3, more than against the medoid
    assert dtw[("same_pair_medoid", 0)] == pytest.approx(8.0)
    assert dtw[("same_pair", 0)] == pytest.approx(32 / 3)
    assert dtw[("same_pair", 1)] == dtw[("same_pair_medoid", 1)] == pytest.approx(2.0)  # yaws 30, 37.5 (hold)
    # demo 1 a copy of demo 0 and demo 4 of demo 3: same_pair compares distinct demonstrations only,
    # pair 1 has one left (NaN), same_pair_medoid is unchanged
    labels = np.array([0, 0, 1, 2, 2, 3, 4])
    t = fold_scoring.score_fold(ds, answers, pairs, experts, oracle_pool=np.arange(7), copy_labels=labels)
    dtw = t[t.metric == "dtw_mt"].set_index(["method", "pair_id"])["value"]
    assert dtw[("same_pair", 0)] == pytest.approx(60 / 3.75)  # 0 vs 60, both ways
    assert np.isnan(dtw[("same_pair", 1)]) and dtw[("same_pair_medoid", 1)] == pytest.approx(2.0)
    assert dtw[("same_pair_medoid", 0)] == pytest.approx(8.0)
    assert t[(t.method == "same_pair") & (t.pair_id == 1)]["value"].isna().all()  # every metric


def test_pairwise_scores_by_hand():
    from trajsynth.evaluation.scoring import pairwise_scores

    s = pairwise_scores(np.stack([still(0), still(10), still(45)]))
    assert list(s) == list(METRICS)
    # ordered pairs: 0-10 (8/3), 0-45 (12), 10-45 (28/3), each both ways: (8/3 + 12 + 28/3) * 2 / 6
    assert s["dtw_mt"] == s["dtw_mt_expert"] == pytest.approx(8.0)
    assert s["interaction_rotation_deg"] == pytest.approx((10 + 45 + 35) * 2 / 6)
    assert s["success"] == pytest.approx(2 / 6)  # only 0 and 10 are within 30 degrees (both ways)
    # expert-weighted: each member scored against the other as the expert, with that one's weights
    far, near = still(0, position=(1.0, 0, 0)), still(0)
    s = pairwise_scores(np.stack([far, near]))
    assert s["dtw_mt_expert"] == pytest.approx((1 + np.exp(-8)) / 0.0075 / 2)
    assert all(np.isnan(v) for v in pairwise_scores(still(0)[None]).values())  # one demonstration: nothing to compare


# ----------------------------------------------------------------------------- the real generator


def _tiny_generator(variant: str):
    import torch

    from trajsynth.inference.generator import Generator
    from trajsynth.models.decoder import TrajectoryDecoder, context_dim_for

    torch.manual_seed(0)
    model = TrajectoryDecoder(
        decoder_config(hidden_size=8, num_layers=1, n_mix_trans=2, n_mix_rot=2, context_dim=context_dim_for(variant, 3))
    )
    return Generator(model.eval(), variant, np.zeros(7), np.full(7, 0.01), steps=4)


def test_generator_starts_every_sample_at_its_start_pose_with_its_first_status():
    gen = _tiny_generator("full")
    start = np.stack([still(30, steps=1, position=(0.1, 0, 0))[0, 3:10], still(0, steps=1)[0, 3:10]])
    out = gen.generate(np.ones((2, 3)), start, ["close", 2], n_samples=3, bias=1.0, seed=0)
    assert out.shape == (2, 3, 4, 10)
    np.testing.assert_allclose(out[:, :, 0, 3:10], np.repeat(start[:, None], 3, axis=1), atol=1e-6)
    assert (out[0, :, 0, GRIPPER["close"]] == 1).all() and (out[1, :, 0, GRIPPER["hold"]] == 1).all()
    again = gen.generate(np.ones((2, 3)), start, ["close", 2], n_samples=3, bias=1.0, seed=0)
    np.testing.assert_array_equal(out, again)
    other = gen.generate(np.zeros((2, 3)), start, ["close", 2], n_samples=3, bias=1.0, seed=0)
    assert not np.allclose(out, other)  # the embedding is read


def test_hallucination_starts_at_the_identity_pose_and_needs_the_unconditioned_model():
    gen = _tiny_generator("none")
    out = gen.hallucinate(2, "hold", bias=0.5, seed=3)
    assert out.shape == (2, 4, 10)
    direct = gen.generate(
        np.zeros((2, 0)), np.tile([0, 0, 0, 0, 0, 0, 1.0], (2, 1)), ["hold"] * 2, n_samples=1, bias=0.5, seed=3
    )[:, 0]
    np.testing.assert_array_equal(out, direct)
    np.testing.assert_allclose(out[:, 0, 3:10], np.tile([0, 0, 0, 0, 0, 0, 1.0], (2, 1)), atol=1e-6)
    assert (out[:, 0, GRIPPER["hold"]] == 1).all()
    with pytest.raises(ValueError, match="variant 'none'"):
        _tiny_generator("full").hallucinate(2, "open", bias=0.0, seed=0)


# ----------------------------------------------------------------------------- metrics refusals and edges


def test_metrics_name_the_bad_trajectory_and_handle_edges():
    from trajsynth.metrics import gripper_shares, trajectory_table, translation_rmse

    bad = still(0)
    bad[1, :3] = 0.0
    with pytest.raises(ValueError, match=r"^trajectory: waypoint 1"):
        gripper_shares(bad)
    with pytest.raises(ValueError, match=r"^trajectory 1 \(trajs\[1\]\): waypoint 1"):
        gripper_share_difference([still(0), bad], [still(0), still(0)])
    empty = trajectory_table([])
    assert len(empty) == 0 and empty.columns.tolist() == [
        "initial_gripper",
        "pct_open",
        "pct_close",
        "pct_hold",
        "transitions",
        "translation_m",
        "rotation_rad",
    ]
    assert translation_rmse(np.array([0.0, 3.0, 4.0]), np.zeros(3)) == pytest.approx(5.0)  # one step, (3,)


def test_encoder_data_refuses_a_pair_index_past_the_end():
    from trajsynth.training.encoder_data import EncoderData

    ds = SimpleNamespace(
        pairs=pd.DataFrame({"split": ["train", "test"]}),
        demos=pd.DataFrame({"pair_id": [0, 2], "split": ["train", "test"]}),
        pc_grid=np.ones((2, 3)),
        bow=np.ones((2, 2)),
        traj15=np.stack([still(0, 15)] * 2),
    )
    with pytest.raises(ValueError, match=r"pair_id must lie in \[0, 2\)"):
        EncoderData.from_processed(ds)
    ds.demos["pair_id"] = [0, 1]
    data = EncoderData.from_processed(ds)
    assert data.train_demos.tolist() == [0] and data.test_pairs.tolist() == [1] and data.pc_grid.dtype == np.float32


# ----------------------------------------------------------------------------- what a fold trains and keeps


def test_fold_encoder_keeps_the_snapshot_with_the_best_validation_neighbours():
    import torch

    from trajsynth.metrics import dtw_mt_matrix

    from .helpers.fold_data import tiny_dataset, tiny_settings

    torch.set_num_threads(1)
    ds = tiny_dataset(2)
    split = folds.FoldSplit(
        fold=0, train_pairs=np.arange(0, 10), val_pairs=np.arange(10, 13), test_pairs=np.arange(13, 16)
    )
    s = tiny_settings(ds)
    s.encoder_training = dataclasses.replace(s.encoder_training, iterations=20, eval_every=5)
    logged = []
    model, choice = fold_training.train_fold_encoder(
        ds,
        dtw_mt_matrix(list(ds.traj15), progress=False),
        split,
        s,
        log=lambda metrics, step: logged.append((step, dict(metrics))),
    )
    by_step = {step: m["val/nn_dtw_mt"] for step, m in logged}
    assert sorted(by_step) == [0, 5, 10, 15, 20] and all("train/loss" in m for _, m in logged)
    best = min(by_step, key=lambda k: (by_step[k], k))  # the first of equals: a later one must be better
    assert choice == {"encoder_best_step": best, "encoder_val_nn_dtw_mt": by_step[best]}
    assert not model.training
    # the model handed back is that snapshot: its validation neighbours score what was logged
    demo_pair = ds.demos.pair_id.to_numpy()
    train_demos = np.flatnonzero(np.isin(demo_pair, split.train_pairs))
    val_demos = np.flatnonzero(np.isin(demo_pair, split.val_pairs))
    with torch.no_grad():
        pe = model.embed_pairs(torch.as_tensor(ds.pc_grid[split.val_pairs]), torch.as_tensor(ds.bow[split.val_pairs]))
        de = model.embed_trajs(torch.as_tensor(ds.traj15[train_demos], dtype=torch.float32))
    nn = train_demos[retrieval.neighbours(pe.numpy(), de.numpy(), 1)[:, 0]]
    dtw15 = dtw_mt_matrix(list(ds.traj15), progress=False)
    experts = ds.traj25[folds.optimal_among(dtw15, demo_pair, split.val_pairs, val_demos)]
    assert np.mean([dtw_mt(a, b) for a, b in zip(ds.traj25[nn], experts)]) == pytest.approx(by_step[best])


def test_fold_decoder_normalises_with_the_training_demonstrations_only():
    import torch

    from trajsynth.data.preprocess import decoder_inputs

    from .helpers.fold_data import tiny_dataset, tiny_settings

    torch.set_num_threads(1)
    ds = tiny_dataset(3)
    ds = type(ds)(**{**ds.__dict__, "traj25": ds.traj25[:, :20]})  # 20 waypoints: the generator keeps them
    s = tiny_settings(ds)
    train, val = np.arange(0, 30), np.arange(30, 36)
    emb = np.random.default_rng(0).normal(size=(len(ds.pairs), 4)).astype(np.float32)
    logged = []
    gen, final = fold_training.train_fold_decoder(
        "full", ds, emb, train, val, s, log=lambda m, step: logged.append(step)
    )
    _, mean, std = decoder_inputs(ds.traj25[train], np.arange(len(train)))
    np.testing.assert_allclose(gen.norm_mean, mean)
    np.testing.assert_allclose(gen.norm_std, std)
    assert gen.steps == 20 and gen.variant == "full" and not gen.model.training
    assert logged and 1 <= final["best_epoch"] <= final["epochs_run"] <= 3
    again, _ = fold_training.train_fold_decoder("full", ds, emb, train, val, s)
    for a, b in zip(gen.model.parameters(), again.model.parameters()):
        assert torch.equal(a, b)  # a function of the fold's seed


# ----------------------------------------------------------------------------- boundaries


def test_a_dtw_mt_of_exactly_ten_is_not_accurate():
    assert dtw_mt(still(37.5), still(0)) == 10.0
    assert score_set(still(37.5)[None], still(0))["accuracy"] == 0.0


def test_equal_thresholds_are_allowed_and_every_sample_can_be_drawn():
    from trajsynth.training.encoder_loss import build_constraints
    from trajsynth.training.encoder_training import _batch_indices

    dtw = np.array([[0.0, 9.0], [9.0, 0.0]])
    c = build_constraints(dtw, np.array([0, 1]), np.array([0, 1]), np.array([0, 1]), t_s=9.0, t_d=9.0)
    assert c.n_triples == 0  # 9 is neither below t_s nor above t_d
    drawn = np.concatenate([_batch_indices(0, step, 3, 8) for step in range(20)])
    assert set(drawn.tolist()) == {0, 1, 2}


def test_per_sample_metrics_keep_pairs_and_samples_apart():
    from trajsynth.metrics.interaction import gripper_agreement, interaction_error

    experts = np.stack([with_statuses(["open"] * 4), with_statuses(["close"] * 4)])
    single = np.stack([with_statuses(["open", "open", "close", "close"]), with_statuses(["close"] * 4)])
    assert gripper_agreement(single, experts).tolist() == [0.5, 1.0]
    samples = np.stack(
        [np.stack([still(0, 4), still(30, 4), still(60, 4)]), np.stack([still(10, 4), still(10, 4), still(10, 4)])]
    )  # (2 pairs, 3 samples)
    trans, rot = interaction_error(samples, np.stack([still(0, 4), still(10, 4)]))
    assert trans.shape == rot.shape == (2, 3)
    np.testing.assert_allclose(rot, [[0, 30, 60], [0, 0, 0]], atol=1e-6)
