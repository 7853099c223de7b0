"""Copies across folds on the real export: the same demonstration on both sides of a fold lets
retrieval look the answer up. The cross-validation leaves every copy of a held-out demonstration
out of the fold's training data (trajsynth.evaluation.folds.fold_demos); on the real export
this test shows that no test demonstration, hence no test expert, then has a copy in its fold's
training demonstrations, and that without the rule many had one."""

from __future__ import annotations

import numpy as np
import pytest
import yaml

from trajsynth.data.copies import copy_labels
from trajsynth.data.dme_npy import load_dme_npy
from trajsynth.data.groups import export_groups, grouped_folds, validation_split
from trajsynth.evaluation.folds import FoldSplit, experts_with_copy, fold_demos
from trajsynth.paths import DME_EXPORT_DIR, ROOT


def _evaluate_params() -> dict:
    params = yaml.safe_load((ROOT / "params.yaml").read_text())
    return {"seed": params["seed"], **params["evaluate"]}


def _splits(pc, bow, traj, e):
    g = e["groups"]
    groups = export_groups(
        pc,
        bow,
        adjacent_corr=g["adjacent_corr"],
        duplicate_corr=g["duplicate_corr"],
        same_instruction=g["same_instruction"],
    )
    folds = grouped_folds(groups, e["n_folds"], e["seed"])
    labels = copy_labels(traj, g["copy_tolerance_m"])
    for fold in range(e["n_folds"]):
        train, val = validation_split(np.flatnonzero(folds != fold), groups, e["val_fraction"], e["seed"] + fold)
        yield FoldSplit(fold, train, val, np.flatnonzero(folds == fold), copy_labels=labels)


@pytest.mark.real_data
@pytest.mark.skipif(not DME_EXPORT_DIR.exists(), reason="../shared/data/robobarista-dme absent")
def test_no_test_demonstration_has_a_copy_in_its_folds_training_data():
    export = load_dme_npy(DME_EXPORT_DIR)
    e = _evaluate_params()
    labels = copy_labels(export.traj, e["groups"]["copy_tolerance_m"])
    sizes = np.bincount(labels)
    assert (sizes[labels] > 1).sum() == 440  # demonstrations with a copy (docs/evaluation.md, data/copies.py)
    before = after = 0
    for split in _splits(export.pair_pc, export.pair_lang, export.traj, e):
        test = np.flatnonzero(np.isin(export.demo_pair, split.test_pairs))
        train, val = fold_demos(export.demo_pair, split)
        unfiltered = np.flatnonzero(np.isin(export.demo_pair, split.train_pairs))
        before += experts_with_copy(labels, test, unfiltered)
        after += experts_with_copy(labels, test, train)
        assert experts_with_copy(labels, test, val) == 0 and experts_with_copy(labels, val, train) == 0
        assert len(train) > 0.8 * len(unfiltered)  # the rule leaves most training data in
    assert after == 0
    assert before > 50  # without the rule: test demonstrations with a copy in training
