"""Point-cloud grids, bag-of-words and splits on hand-made inputs."""

import numpy as np

from trajsynth.data.features import bag_of_words, build_vocabulary, occupancy_grids, tokenize
from trajsynth.data.splits import split_groups


def test_occupancy_grid_counts_and_normalises_by_max():
    # centroid at the origin: points at +-4.5 mm fall into the 4 central 1 cm voxels along x
    pts = np.array([[0.0045, 0.0005, 0.0005]] * 3 + [[-0.0045, 0.0005, 0.0005]])
    g = occupancy_grids(pts, cells=10, voxel_sizes=(0.01,)).reshape(10, 10, 10)
    # centre = (0.00225, 0.0005, 0.0005): x offsets +0.00225 -> voxel 5, -0.00675 -> voxel 4
    assert g[5, 5, 5] == 1.0 and g[4, 5, 5] == 1 / 3
    assert g.sum() == 1 + 1 / 3


def test_two_grids_fine_misses_far_points_coarse_keeps_them():
    pts = np.array([[0.0, 0, 0], [0.08, 0, 0], [-0.08, 0, 0]])
    g = occupancy_grids(pts, cells=10, voxel_sizes=(0.01, 0.025))
    fine, coarse = g[:1000], g[1000:]
    assert g.shape == (2000,) and g.dtype == np.float32
    assert fine.sum() == 1.0  # only the centre point is within +-5 cm
    assert coarse.sum() == 3.0  # +-12.5 cm holds all three
    assert fine.max() == 1.0 and coarse.max() == 1.0


def test_empty_cloud_gives_zero_grid():
    assert occupancy_grids(np.zeros((0, 3)), cells=10, voxel_sizes=(0.01, 0.025)).sum() == 0


def test_bag_of_words_binary_over_vocabulary():
    texts = ["Hold the cup below the nozzle.", "Push the button, push!"]
    vocab = build_vocabulary(texts)
    assert vocab == sorted(set(vocab)) and "the" in vocab and "push" in vocab
    bow = bag_of_words(texts, vocab)
    assert bow.shape == (2, len(vocab))
    assert bow[1, vocab.index("push")] == 1.0  # binary, not a count
    assert bow[0, vocab.index("button")] == 0.0
    assert bow[0].sum() == len(set(tokenize(texts[0])))
    assert bag_of_words(["unknown words"], vocab).sum() == 0


def test_split_by_group_is_disjoint_seeded_and_about_80_20():
    groups = [f"obj{i // 3:03d}" for i in range(300)]
    a = split_groups(groups, 0.2, seed=0)
    b = split_groups(groups, 0.2, seed=0)
    c = split_groups(groups, 0.2, seed=1)
    assert (a == b).all() and (a != c).any()
    g = np.array(groups)
    assert set(g[a == "train"]).isdisjoint(g[a == "test"])
    assert 0.15 < (a == "test").mean() < 0.25


def test_split_uses_folds_when_present():
    groups = ["obj1", "obj2", "obj3", "obj4", "obj1"]
    folds = {"obj1": 1, "obj2": 2, "obj3": 1, "obj4": 3}
    s = split_groups(groups, 0.2, seed=0, folds=folds)
    test_folds = {folds[g] for g, sp in zip(groups, s) if sp == "test"}
    assert len(test_folds) == 1
    assert all((folds[g] in test_folds) == (sp == "test") for g, sp in zip(groups, s))
