"""The seed spread's table and the reproduction check, on hand-made tables and a hand-made clone."""

from __future__ import annotations

import json
import math
import subprocess

import pandas as pd
import pytest

from trajsynth.evaluation.seed_spread import SPREAD_SDS, seed_spread
from trajsynth.workflows.reproduce import compare, flatten, main, verdict

COLS = ["method", "protocol", "metric", "mean", "ci_low", "ci_high", "n_folds", "n_pairs"]


def headline(rows: dict[tuple[str, str], float]) -> pd.DataFrame:
    """A headline table of fair rows (method, metric) -> mean, its interval mean -/+ 1."""
    return pd.DataFrame([(m, "fair", k, v, v - 1, v + 1, 5, 244) for (m, k), v in rows.items()], columns=COLS)


def test_the_spread_of_three_draws():
    tables = {
        0: headline({("flow_rmbr", "dtw_mt_expert"): 1.0, ("chance", "dtw_mt_expert"): 5.0}),
        1: headline({("flow_rmbr", "dtw_mt_expert"): 2.0, ("chance", "dtw_mt_expert"): 5.0}),
        2: headline({("flow_rmbr", "dtw_mt_expert"): 3.0, ("chance", "dtw_mt_expert"): 5.0, ("x", "y"): 1.0}),
    }
    t = seed_spread(tables).set_index("method")
    assert list(t.index) == ["flow_rmbr", "chance"]  # a row one draw lacks is left out
    assert t.loc["flow_rmbr", ["draw_0", "draw_1", "draw_2"]].tolist() == [1.0, 2.0, 3.0]
    assert t.loc["flow_rmbr", "sd"] == 1.0 and t.loc["flow_rmbr", "range"] == 2.0
    assert t.loc["flow_rmbr", "tolerance"] == pytest.approx(SPREAD_SDS * math.sqrt(2.0))
    assert t.loc["chance", "sd"] == 0.0 and t.loc["chance", "tolerance"] == 0.0
    assert (t["n_draws"] == 3).all()
    with pytest.raises(ValueError, match="draw 0"):
        seed_spread({1: tables[1], 2: tables[2]})


def test_a_verdict_at_its_edges():
    assert verdict(1.5, 1.5, None) == "identical"
    assert verdict(math.nan, math.nan, None) == "identical"
    assert verdict(1.5 + 1e-15, 1.5, None) == "differs"  # no spread measured: only the bits count
    assert verdict(2.0, 1.5, 0.5) == "within spread" and verdict(2.0 + 1e-12, 1.5, 0.5) == "differs"
    # a number no draw moves may move by rounding (1e-9 relative), no more
    assert verdict(100.0 + 0.9e-7, 100.0, 0.0) == "within spread" and verdict(100.0 + 1.1e-7, 100.0, 0.0) == "differs"


def test_flatten_keeps_numbers_by_path():
    assert flatten({"a": {"b": 1, "c": [2.5, "x"]}, "ok": True, "s": "t"}) == {"a/b": 1.0, "a/c/0": 2.5}


def _git(root, *args):
    subprocess.run(["git", *args], cwd=root, check=True, capture_output=True)


@pytest.fixture()
def clone(tmp_path):
    """A committed headline (draw 0), its seed spread and metrics, as a fresh clone has them."""
    real = tmp_path / "reports" / "real"
    (real / "metrics").mkdir(parents=True)
    (tmp_path / "reports" / "metrics").mkdir()
    rows = {("flow_rmbr", "dtw_mt_expert"): 11.0, ("raw_pool_mbr", "dtw_mt_expert"): 12.0}
    headline(rows).to_csv(real / "headline.csv", index=False)
    draws = {0: headline(rows), 1: headline({**rows, ("flow_rmbr", "dtw_mt_expert"): 11.2})}
    seed_spread(draws).to_csv(real / "seed_spread.csv", index=False)  # flow: sd 0.1414, tolerance 0.6
    (real / "target.json").write_text(
        json.dumps({"model": "flow_rmbr", "dtw_mt_expert": {"competitor": "raw_pool_mbr"}, "met": False})
    )
    (real / "summary.json").write_text(json.dumps({"generator/dtw_mt_expert": 11.0, "data/n_pairs": 248}))
    (tmp_path / "reports" / "metrics" / "encoder.json").write_text(json.dumps({"nn/dtw_mt": 10.5}))
    _git(tmp_path, "init", "-q")
    _git(tmp_path, "add", "-A")
    _git(tmp_path, "-c", "user.name=t", "-c", "user.email=t@t", "commit", "-qm", "results")
    return tmp_path


def test_an_unchanged_rerun_is_identical_number_by_number(clone):
    table = compare(clone)
    assert set(table.verdict) == {"identical"}
    assert len(table) == 2 * 3 + 2 + 1  # the headline rows' mean and interval, the summary, the encoder
    assert main(["--root", str(clone)]) == 0


def test_a_rerun_says_which_numbers_moved_within_the_spread_and_which_differ(clone, capsys):
    real = clone / "reports" / "real"
    moved = headline({("flow_rmbr", "dtw_mt_expert"): 11.5, ("raw_pool_mbr", "dtw_mt_expert"): 12.0 + 1e-6})
    moved.to_csv(real / "headline.csv", index=False)
    (real / "summary.json").write_text(json.dumps({"generator/dtw_mt_expert": 11.7, "data/n_pairs": 248}))
    (clone / "reports" / "metrics" / "encoder.json").write_text(json.dumps({"nn/dtw_mt": 10.5000001}))
    table = compare(clone).set_index(["file", "key"])
    v = table["verdict"]
    # the learned row moved 0.5 of its 0.6: within; its interval's ends move with it
    assert v["reports/real/headline.csv", "flow_rmbr|fair|dtw_mt_expert|mean"] == "within spread"
    assert v["reports/real/headline.csv", "flow_rmbr|fair|dtw_mt_expert|ci_high"] == "within spread"
    # the retrieval row no draw moves: 1e-6 is more than rounding
    assert v["reports/real/headline.csv", "raw_pool_mbr|fair|dtw_mt_expert|mean"] == "differs"
    # the summary's generator is read from the flow's row: 0.7 is past its 0.6
    assert v["reports/real/summary.json", "generator/dtw_mt_expert"] == "differs"
    assert v["reports/real/summary.json", "data/n_pairs"] == "identical"
    assert v["reports/metrics/encoder.json", "nn/dtw_mt"] == "differs"  # no spread measured
    assert main(["--root", str(clone)]) == 1
    out = capsys.readouterr().out
    assert "differs: reports/metrics/encoder.json nn/dtw_mt" in out and "no spread measured" in out
    assert "FAILED, 5 numbers differ" in out  # the retrieval row (mean and interval), the summary, the encoder


def test_a_number_the_rerun_lacks_differs(clone):
    (clone / "reports" / "metrics" / "encoder.json").write_text(json.dumps({}))
    v = compare(clone).set_index(["file", "key"])["verdict"]
    assert v["reports/metrics/encoder.json", "nn/dtw_mt"] == "differs"


def test_a_draw_of_the_committed_scores_reproduces_the_headline_with_no_spread():
    """spread_of computes a draw's means as the headline stage computed draw 0's: the committed
    per-pair scores, put through it as another draw, give the committed means to the bit."""
    from trajsynth.paths import ROOT
    from trajsynth.workflows.seed_spread import spread_of

    real = ROOT / "reports" / "real"
    methods = ["flow_rmbr", "chance", "hover_far"]  # no retrieval competitor: no paired rows to bootstrap
    scores = pd.read_parquet(real / "pair_scores.parquet")
    scores = scores[scores.method.isin(methods)].assign(draw=1)
    head = pd.read_csv(real / "headline.csv")
    t = spread_of(head[head.method.isin(methods)], scores, n_resamples=100, seed=0)
    assert set(t.method) == set(methods) and len(t) >= 3 * 4
    assert (t.draw_0 == t.draw_1).all() and (t.sd == 0).all()


def test_the_committed_seed_spread_is_what_its_draws_per_pair_scores_give():
    """reports/real/seed_spread.csv is recomputed from the committed per-pair scores of draws 1
    and 2 and the committed headline (draw 0): every mean, sd and tolerance. The means need no
    bootstrap, so a few resamples do."""
    from trajsynth.paths import ROOT
    from trajsynth.workflows.seed_spread import SCORES_FILE, SPREAD_FILE, spread_of

    real = ROOT / "reports" / "real"
    scores = pd.read_parquet(real / SCORES_FILE)
    assert sorted(scores["draw"].unique()) == [1, 2]
    t = spread_of(pd.read_csv(real / "headline.csv"), scores, n_resamples=10, seed=0)
    committed = pd.read_csv(real / SPREAD_FILE)
    pd.testing.assert_frame_equal(t, committed, check_exact=False, rtol=1e-12, atol=1e-12)
    learned = committed[(committed.method == "generator_chosen") & (committed.protocol == "fair")]
    assert (learned.set_index("metric").loc["dtw_mt_expert", "sd"] > 0) and (learned["n_draws"] == 3).all()
    model_free = committed[committed.method.isin(["raw_pool_mbr", "hover_far", "oracle_retrieval"])]
    assert (model_free["range"] == 0).all()  # the folds stay as they are: no training, no move
