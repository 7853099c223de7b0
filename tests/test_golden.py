"""The committed results guard themselves: what needs no trained model is recomputed from the raw
data and compared with what is committed (trajsynth.workflows.golden), on the real export where
../shared is present and on a fabricated twin everywhere (tests/helpers/golden_twin.py); the
headline's every row is the aggregate of the committed per-pair scores.

The twin catches a changed constant upstream of the results; ``python scripts/reintroduce_bugs.py``
shows it on three (a grouping threshold, a resampling detail, a retrieval weight)."""

from __future__ import annotations

import json
import shutil

import numpy as np
import pandas as pd
import pytest

from tests.helpers.golden_twin import PLANTED, TWIN_DIR, centred_corr, twin_export
from trajsynth.config import load_config
from trajsynth.data.dme_npy import load_dme_npy
from trajsynth.paths import DME_EXPORT_DIR, ROOT
from trajsynth.workflows.golden import TOLERANCE, aggregate_mismatches, mismatches, recompute

REAL = ROOT / "reports" / "real"


@pytest.fixture(scope="module")
def config():
    return load_config("headline", ["experiment=real_data"])


@pytest.fixture(scope="module")
def twin(tmp_path_factory, config):
    folder = twin_export(tmp_path_factory.mktemp("twin") / "export")
    return folder, recompute(config, folder)


def test_the_twin_recomputes_its_committed_results(twin):
    _, r = twin
    assert mismatches(r, TWIN_DIR) == []
    assert len(r.scores) == len(pd.read_parquet(TWIN_DIR / "pair_scores.parquet")) > 0


def test_the_twin_keeps_its_planted_edges(twin, config):
    """The planted pairs sit just either side of the params' thresholds, so that moving one past
    its planted value changes the folds or a fold's data (the twin's reason to exist)."""
    folder, _ = twin
    export = load_dme_npy(folder)
    corr = centred_corr(export.pair_pc)
    g = config.evaluate.groups
    (a, b, above), (c, d, below) = PLANTED["adjacent_corr"]
    assert below < g.adjacent_corr < above and abs(b - a) == 1 and abs(d - c) == 1
    assert corr[a, b] == pytest.approx(above, abs=1e-6) and corr[c, d] == pytest.approx(below, abs=1e-6)
    (a, b, above), (c, d, below) = PLANTED["duplicate_corr"]
    assert below < g.duplicate_corr < above and abs(b - a) > 1 and abs(d - c) > 1
    assert corr[a, b] == pytest.approx(above, abs=1e-6) and corr[c, d] == pytest.approx(below, abs=1e-6)
    (inside, outside) = (p[2] for p in PLANTED["copy_tolerance_m"])
    assert inside < g.copy_tolerance_m < outside


@pytest.mark.parametrize(
    "override",
    [
        "evaluate.groups.duplicate_corr=0.9985",  # below the planted 0.9986: two groups join
        "evaluate.groups.copy_tolerance_m=0.0013",  # past the planted 1.2 mm: a new copy
        "preprocess.interp_step_m=0.011",  # a resampling setting
    ],
)  # scripts/reintroduce_bugs.py changes adjacent_corr, a resampling rule and a retrieval weight
def test_the_twin_fails_when_a_setting_upstream_of_the_results_moves(twin, override):
    folder, _ = twin
    found = mismatches(recompute(load_config("headline", ["experiment=real_data", override]), folder), TWIN_DIR)
    assert found, override


def test_a_mismatch_is_named_file_by_file_and_the_tolerance_is_1e_9(tmp_path, twin):
    _, r = twin
    copy = shutil.copytree(TWIN_DIR, tmp_path / "twin")
    headline = pd.read_csv(copy / "headline.csv")
    headline.loc[0, "mean"] += 0.5 * TOLERANCE  # inside the tolerance
    headline.to_csv(copy / "headline.csv", index=False)
    assert mismatches(r, copy) == []
    headline.loc[0, "mean"] += 2 * TOLERANCE  # outside
    headline.to_csv(copy / "headline.csv", index=False)
    folds = pd.read_csv(copy / "folds.csv")
    folds.loc[0, "role"] = "val" if folds.loc[0, "role"] != "val" else "train"
    folds.to_csv(copy / "folds.csv", index=False)
    scores = pd.read_parquet(copy / "pair_scores.parquet")
    scores.loc[3, "value"] = np.nextafter(scores.loc[3, "value"], np.inf)  # one score, by one ulp
    scores.to_parquet(copy / "pair_scores.parquet", index=False)
    card = json.loads((copy / "metrics" / "data_card.json").read_text())
    card["fingerprint"]["traj25"] = "0" * 16
    (copy / "metrics" / "data_card.json").write_text(json.dumps(card))
    found = mismatches(r, copy)
    assert [line.split(":")[0] for line in found] == [
        "processed traj25",
        "folds.csv",
        "pair_scores.parquet",
        "headline.csv",
    ], found
    assert "1 rows differ" in found[1] and "1 of" in found[2] and f"{headline.loc[0, 'method']}/" in found[3]


def test_the_committed_headline_is_the_aggregate_of_the_committed_pair_scores(config):
    """Every row of reports/real/headline.csv, the paired differences and the learned rows
    included, recomputed from reports/real/pair_scores.parquet (to 1e-9)."""
    e = config.evaluate
    assert aggregate_mismatches(REAL, e.bootstrap_resamples, config.seed) == []
    assert aggregate_mismatches(TWIN_DIR, e.bootstrap_resamples, config.seed) == []


@pytest.mark.real_data
@pytest.mark.skipif(not DME_EXPORT_DIR.exists(), reason="../shared/data/robobarista-dme absent")
def test_the_real_export_recomputes_the_committed_model_free_results(config):
    """From a fresh read of the export: the processed data's fingerprint, the groups and folds,
    every model-free score pair by pair and every model-free headline row to 1e-9 (about 60 s)."""
    r = recompute(config, DME_EXPORT_DIR)
    assert mismatches(r, REAL) == []
    assert r.folds.group.nunique() == pd.read_csv(REAL / "folds.csv").group.nunique()


def test_the_synthetic_default_recomputes_its_committed_processed_data(tmp_path):
    """The default data (synthetic, generated by `download`): its processed data, made afresh,
    has the fingerprint the synthetic pipeline's data card records (reports/metrics)."""
    from trajsynth.data.sources import acquire, process, settings

    c = load_config("preprocess")
    acquire(c.data, c.seed, tmp_path / "raw", progress=False)
    ds = process(c.data, tmp_path / "raw", settings(c.preprocess, c.data, c.seed))
    card = json.loads((ROOT / "reports" / "metrics" / "data_card.json").read_text())
    assert ds.fingerprint() == card["fingerprint"]
