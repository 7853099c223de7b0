"""Hand-computed values behind the logged and published training numbers.

Every expected number here is worked out by hand in the comments (most are exact binary
fractions, so they are compared exactly): the encoder's hinge loss (Eq. 4-3, 4-4) and the
share of satisfied constraints (Eq. 4-1) as ``evaluate_encoder`` logs them, the rotation
offsets of Equation 5-3 and their integration, the resume guards of both training loops and
the checkpoint reader's refusals. Small enough for a mutation-testing run: every test trains
at most a couple of steps of a tiny model.
"""

from __future__ import annotations

import dataclasses
import re
import shutil

import numpy as np
import pytest
import torch
from scipy.spatial.transform import Rotation

from tests.helpers.params import decoder_config, encoder_config
from tests.helpers.training import decoder_training, encoder_training
from trajsynth.data.offsets import integrate_offsets, to_offsets
from trajsynth.errors import ConfigError
from trajsynth.models.decoder import TrajectoryDecoder
from trajsynth.models.encoder import DMEEncoder
from trajsynth.training.checkpoint import FORMAT_VERSION, check_resume, load_checkpoint, save_checkpoint
from trajsynth.training.decoder_training import train_decoder
from trajsynth.training.encoder_data import EncoderData
from trajsynth.training.encoder_eval import SplitTensors, _scan_split, constraints_satisfied, evaluate_encoder
from trajsynth.training.encoder_loss import Constraints, build_constraints, hinge_loss, most_violating
from trajsynth.training.encoder_training import _checkpoint_run, train_encoder

SIN10, COS10 = 0.17364817766693033, 0.984807753012208  # sin / cos of 10 degrees
ROOT_HALF = 0.7071067811865476  # sin 45 = cos 45


pytestmark = pytest.mark.usefixtures("one_thread")


# =========================================================================== hinge loss (Eq. 4-3, 4-4)
#
# Three demonstrations embedded as d0 = (1, 0), d1 = (0, 1), d2 = (1, 1). Pair 0 has d0 similar
# and d1, d2 dissimilar; pair 1 has no dissimilar demonstration at all. Delta between demos:
#
#          d0   d1   d2
#     d0 [ 0    4    0.5 ]
#     d1 [ 4    0    2   ]
#     d2 [ 0.5  2    0   ]
#
# Four samples (pair row, similar column, pair embedding) and their hinges
# max(0, Delta(j, k) + sim(i, k) - sim(i, j)) over the dissimilar k = 1, 2:
#
#   A (0, d0, (2, 1)):  sims (2, 1, 3);  k=1: 4 + 1 - 2 = 3;   k=2: 0.5 + 3 - 2 = 1.5
#   B (1, d2, (1, -1)): sims (1, -1, 0); no dissimilar demo -> 0
#   C (0, d0, (3, .5)): sims (3, .5, 3.5); k=1: 4 + .5 - 3 = 1.5; k=2: .5 + 3.5 - 3 = 1
#   D (0, d0, (4, -1)): sims (4, -1, 3); k=1: 4 - 1 - 4 = -1 -> 0; k=2: .5 + 3 - 4 = -.5 -> 0
#
# "all" (mean over the 2 dissimilar demos): A 2.25, B 0, C 1.25, D 0.
# "most_violating", Eq. 4-3 score sim(i, k) + alpha Delta(j, k):
#   alpha = 0.2: A: k=1 1 + .8 = 1.8, k=2 3 + .1 = 3.1 -> k=2, hinge 1.5 (not the larger 3)
#                C: k=1 .5 + .8 = 1.3, k=2 3.5 + .1 = 3.6 -> k=2, hinge 1
#                D: k=1 -1 + .8 = -.2, k=2 3.1 -> k=2, hinge 0 (-.5 clipped)
#   alpha = 1:   A: k=1 1 + 4 = 5, k=2 3.5 -> k=1, hinge 3
#                C: k=1 .5 + 4 = 4.5, k=2 4 -> k=1, hinge 1.5
#                D: k=1 3, k=2 3.5 -> k=2, hinge 0
#   B has no dissimilar demo: its arbitrary column would give relu(0.5 + 1 - 0) = 1.5, but it counts 0.


def hinge_case():
    pair_emb = torch.tensor([[2.0, 1.0], [1.0, -1.0], [3.0, 0.5], [4.0, -1.0]])
    traj_emb = torch.tensor([[1.0, 0.0], [0.0, 1.0], [1.0, 1.0]])
    rows, cols = torch.tensor([0, 1, 0, 0]), torch.tensor([0, 2, 0, 0])
    dissimilar = torch.tensor([[False, True, True], [False, False, False]])
    delta = torch.tensor([[0.0, 4.0, 0.5], [4.0, 0.0, 2.0], [0.5, 2.0, 0.0]])
    return pair_emb, traj_emb, rows, cols, dissimilar, delta


@pytest.mark.parametrize(
    "negatives, margin_scale, per_sample",
    [
        ("all", 0.2, [2.25, 0.0, 1.25, 0.0]),
        ("all", 1.0, [2.25, 0.0, 1.25, 0.0]),  # alpha only picks the negative; "all" takes every one
        ("most_violating", 0.2, [1.5, 0.0, 1.0, 0.0]),
        ("most_violating", 1.0, [3.0, 0.0, 1.5, 0.0]),
    ],
)
def test_hinge_loss_hand_values_for_every_reduction(negatives, margin_scale, per_sample):
    case = hinge_case()
    kw = dict(negatives=negatives, margin_scale=margin_scale)
    assert hinge_loss(*case, reduction="none", **kw).tolist() == per_sample
    assert hinge_loss(*case, reduction="sum", **kw).item() == sum(per_sample)
    assert hinge_loss(*case, reduction="mean", **kw).item() == sum(per_sample) / 4
    assert hinge_loss(*case, **kw).item() == sum(per_sample) / 4  # "mean" is the default


def test_hinge_loss_defaults_are_all_negatives_and_alpha_0_2():
    case = hinge_case()
    assert hinge_loss(*case, negatives="all", margin_scale=0.2).item() == (2.25 + 1.25) / 4  # negatives="all"
    assert hinge_loss(*case, negatives="most_violating", margin_scale=0.2).item() == (1.5 + 1.0) / 4  # alpha = 0.2
    # a float 0/1 dissimilar mask gives the same numbers as a bool one
    pair_emb, traj_emb, rows, cols, dissimilar, delta = case
    for negatives in ("all", "most_violating"):
        assert torch.equal(
            hinge_loss(
                pair_emb,
                traj_emb,
                rows,
                cols,
                dissimilar.float(),
                delta,
                negatives=negatives,
                reduction="none",
                margin_scale=0.2,
            ),
            hinge_loss(*case, negatives=negatives, reduction="none", margin_scale=0.2),
        )


def test_hinge_loss_divides_by_the_number_of_dissimilar_demos():
    # Sample A alone, with one or both dissimilar demos: 1.5 (d2 only), 3 (d1 only), (3 + 1.5) / 2
    pair_emb, traj_emb, _, _, _, delta = hinge_case()
    a = (pair_emb[:1], traj_emb, torch.tensor([0]), torch.tensor([0]))
    for mask, expected in (([False, False, True], 1.5), ([False, True, False], 3.0), ([False, True, True], 2.25)):
        assert hinge_loss(
            *a, torch.tensor([mask]), delta, reduction="none", negatives="all", margin_scale=0.2
        ).tolist() == [expected]
    # "most_violating" with one dissimilar demo takes that one; with both, d2 (alpha 0.2)
    for mask, expected in (([False, False, True], 1.5), ([False, True, False], 3.0), ([False, True, True], 1.5)):
        assert hinge_loss(
            *a, torch.tensor([mask]), delta, negatives="most_violating", reduction="none", margin_scale=0.2
        ).tolist() == [expected]
    # a pair without any dissimilar demo: 0, not 0 / 0
    out = hinge_loss(
        *a, torch.tensor([[False, False, False]]), delta, reduction="none", negatives="all", margin_scale=0.2
    )
    assert out.tolist() == [0.0]
    out = hinge_loss(
        *a, torch.tensor([[False, False, False]]), delta, negatives="most_violating", reduction="none", margin_scale=0.2
    )
    assert out.tolist() == [0.0]


def test_hinge_loss_gradient_is_the_mean_of_the_active_hinges():
    # Sample A, "all": d(loss)/d(pair_emb) = mean over active k of (phi_k - phi_j)
    # = ((d1 - d0) + (d2 - d0)) / 2 = ((-1, 1) + (0, 1)) / 2 = (-0.5, 1)
    pair_emb, traj_emb, _, _, dissimilar, delta = hinge_case()
    emb = pair_emb[:1].clone().requires_grad_(True)
    hinge_loss(
        emb, traj_emb, torch.tensor([0]), torch.tensor([0]), dissimilar, delta, negatives="all", margin_scale=0.2
    ).backward()
    assert emb.grad.tolist() == [[-0.5, 1.0]]
    # "most_violating" at alpha 0.2 picks d2 only: gradient d2 - d0 = (0, 1)
    emb.grad = None
    hinge_loss(
        emb,
        traj_emb,
        torch.tensor([0]),
        torch.tensor([0]),
        dissimilar,
        delta,
        negatives="most_violating",
        margin_scale=0.2,
    ).backward()
    assert emb.grad.tolist() == [[0.0, 1.0]]


def test_most_violating_hand_picks():
    pair_emb, traj_emb, rows, cols, dissimilar, delta = hinge_case()
    sims = pair_emb @ traj_emb.T
    mask = dissimilar[rows]
    # rows A, C, D (B has no dissimilar demo, its pick is arbitrary)
    picks = most_violating(sims, delta[cols], mask, 0.2)
    assert picks[[0, 2, 3]].tolist() == [2, 2, 2]
    assert most_violating(sims, delta[cols], mask, 1.0)[[0, 2, 3]].tolist() == [1, 1, 2]
    # with alpha = 0 the plain largest similarity among the dissimilar demos: d2 (3 > 1)
    assert most_violating(sims, delta[cols], mask, 0.0)[[0, 2, 3]].tolist() == [2, 2, 2]
    # d0, not dissimilar, is never picked, though for D it has the largest similarity (4)
    assert most_violating(sims[3:], delta[cols][3:], torch.tensor([[False, True, False]]), 0.2).tolist() == [1]


def test_hinge_loss_refuses_an_unknown_reduction():
    with pytest.raises(ValueError, match="reduction"):
        hinge_loss(*hinge_case(), reduction="max", negatives="all", margin_scale=0.2)


# =========================================================================== _scan_split, Eq. 4-1 counts
#
# Four demos d0 = (1, 0), d1 = (0, 1), d2 = (1, 1), d3 = (2, 0); pair 0 = (2, 1) with sims
# (2, 1, 3, 4), similar {d0, d3}, dissimilar {d1, d2}; pair 1 = (1, -1), similar {d2}, no
# dissimilar demo. Delta:
#
#          d0   d1   d2   d3
#     d0 [ 0    4    0.5  1   ]
#     d1 [ 4    0    2    3   ]
#     d2 [ 0.5  2    0    1.5 ]
#     d3 [ 1    3    1.5  0   ]
#
# excess Delta(j, k) + sim(i, k) - sim(i, j):
#   (0, d0): k=1 4 + 1 - 2 = 3, k=2 .5 + 3 - 2 = 1.5: neither satisfied; "all" 2.25;
#            m.v. alpha .2: 1 + .8 < 3 + .1 -> k=2, 1.5; alpha 1: 1 + 4 > 3 + .5 -> k=1, 3
#   (0, d3): k=1 3 + 1 - 4 = 0 (satisfied: Eq. 4-1 is >=), k=2 1.5 + 3 - 4 = .5 (not); "all" .25;
#            m.v. alpha .2: 1 + .6 < 3 + .3 -> k=2, .5; alpha 1: 1 + 3 < 3 + 1.5 -> k=2, .5
#   (1, d2): no dissimilar demo -> nothing counted, loss 0
# Summed loss: "all" 2.5, "most_violating" 2.0 (alpha .2) / 3.5 (alpha 1); satisfied triples 1
# of the 4 (2 x 2 + 1 x 0).
#
# With d1 the only dissimilar demo of pair 0: (0, d0) 3 and (0, d3) 0 for both settings (one
# negative: no averaging), 1 triple satisfied (the tie).


def scan_case():
    pair_emb = torch.tensor([[2.0, 1.0], [1.0, -1.0]])
    traj_emb = torch.tensor([[1.0, 0.0], [0.0, 1.0], [1.0, 1.0], [2.0, 0.0]])
    delta = torch.tensor([[0.0, 4.0, 0.5, 1.0], [4.0, 0.0, 2.0, 3.0], [0.5, 2.0, 0.0, 1.5], [1.0, 3.0, 1.5, 0.0]])
    dissimilar = torch.tensor([[0.0, 1.0, 1.0, 0.0], [0.0, 0.0, 0.0, 0.0]])
    similar = np.array([[True, False, False, True], [False, False, True, False]])
    return pair_emb, traj_emb, dissimilar, delta, similar


@pytest.mark.parametrize("chunk_size", [1, 2, 3, 100])
def test_scan_split_hand_values(chunk_size):
    pair_emb, traj_emb, dissimilar, delta, _ = scan_case()
    rows, cols = torch.tensor([0, 0, 1]), torch.tensor([0, 3, 2])

    def scan(negatives, margin_scale=0.2, mask=dissimilar):
        return _scan_split(
            pair_emb,
            traj_emb,
            rows,
            cols,
            mask,
            delta,
            negatives=negatives,
            margin_scale=margin_scale,
            chunk_size=chunk_size,
        )

    assert scan("all") == (2.5, 1)
    assert scan("most_violating") == (2.0, 1)
    assert scan("most_violating", margin_scale=1.0) == (3.5, 1)
    assert scan(None) == (0.0, 1)  # counts only
    only_d1 = torch.tensor([[0.0, 1.0, 0.0, 0.0], [0.0, 0.0, 0.0, 0.0]])
    assert scan("all", mask=only_d1) == (3.0, 1)
    assert scan("most_violating", mask=only_d1) == (3.0, 1)


def test_scan_split_sums_rather_than_averages_each_chunk():
    # the same sample three times: 3 x 2.25, whatever the chunking
    pair_emb, traj_emb, dissimilar, delta, _ = scan_case()
    rows, cols = torch.tensor([0, 0, 0]), torch.tensor([0, 0, 0])
    for chunk_size in (1, 2, 3):
        assert _scan_split(
            pair_emb, traj_emb, rows, cols, dissimilar, delta, negatives="all", margin_scale=0.2, chunk_size=chunk_size
        ) == (6.75, 0)
    # no sample at all: nothing summed
    none = torch.zeros(0, dtype=torch.long)
    assert _scan_split(
        pair_emb, traj_emb, none, none, dissimilar, delta, negatives="all", margin_scale=0.2, chunk_size=2
    ) == (0.0, 0)


def hand_constraints(dissimilar=None) -> Constraints:
    _, _, d, delta, similar = scan_case()
    d = d.numpy() > 0 if dissimilar is None else dissimilar
    return Constraints(
        pair_idx=np.array([0, 1]),
        demo_idx=np.arange(4),
        optimal=np.array([0, 2]),
        similar=similar,
        dissimilar=d,
        delta=delta.numpy(),
    )


def test_constraints_satisfied_hand_count_with_a_tie():
    pair_emb, traj_emb, _, _, _ = scan_case()
    c = hand_constraints()
    assert c.positives.tolist() == [[0, 0], [0, 3]]  # pair 1 has no dissimilar demo: no sample
    assert c.n_triples == 4
    for chunk_size in (1, 4096):
        # 1 of 4: (0, d3, d1) holds with equality (excess exactly 0); (0, d3, d2) misses by 0.5
        assert constraints_satisfied(pair_emb, traj_emb, c, chunk_size=chunk_size) == 0.25
    # push d3 to (2.5, 0), sim 5: then (0, d3, d1) holds by 1, (0, d3, d2) by 0.5; (0, d0, *) still fail
    assert constraints_satisfied(pair_emb, traj_emb * torch.tensor([[1.0, 1.0]] * 3 + [[1.25, 1.0]]), c) == 0.5
    assert constraints_satisfied(pair_emb * 0, traj_emb, c) == 0.0  # all sims 0: 0 >= Delta fails for Delta > 0
    # no triple at all: NaN, not 0
    empty = hand_constraints(dissimilar=np.zeros((2, 4), dtype=bool))
    assert np.isnan(constraints_satisfied(pair_emb, traj_emb, empty))


class FixedEmbeddings(torch.nn.Module):
    """A stand-in encoder returning the hand-made embeddings whatever the input."""

    def __init__(self, pair_emb, traj_emb):
        super().__init__()
        self.pair_emb, self.traj_emb = pair_emb, traj_emb
        self.modes = []

    def embed_pairs(self, pc, bow):
        self.modes.append(self.training)
        return self.pair_emb

    def embed_trajs(self, traj):
        self.modes.append(self.training)
        return self.traj_emb


def test_evaluate_encoder_hand_values():
    pair_emb, traj_emb, dissimilar, delta, _ = scan_case()
    c = hand_constraints()
    split = SplitTensors(
        pc=torch.zeros(2, 1),
        bow=torch.zeros(2, 1),
        traj=torch.zeros(4, 15, 10),
        dissimilar=dissimilar,
        delta=delta,
        pos_rows=torch.tensor([0, 0]),
        pos_cols=torch.tensor([0, 3]),
    )
    model = FixedEmbeddings(pair_emb, traj_emb)
    model.train()
    # loss: the summed hinge over the split's 2 samples, divided by 2; 1 of 4 triples satisfied
    out = evaluate_encoder(model, split, c, negatives="all", margin_scale=0.2, chunk_size=1)
    assert out == {"loss": 2.5 / 2, "constraints_satisfied": 0.25}
    out = evaluate_encoder(model, split, c, negatives="most_violating", margin_scale=0.2, chunk_size=1)
    assert out == {"loss": 2.0 / 2, "constraints_satisfied": 0.25}
    out = evaluate_encoder(model, split, c, negatives="most_violating", margin_scale=1.0)
    assert out == {"loss": 3.5 / 2, "constraints_satisfied": 0.25}
    # embedded in eval mode, and the model's mode is given back
    assert set(model.modes) == {False} and model.training
    model.eval()
    evaluate_encoder(model, split, c, negatives="all", margin_scale=0.2)
    assert not model.training
    # a split without samples or triples: NaN for both, not 0
    none = torch.zeros(0, dtype=torch.long)
    empty_split = dataclasses.replace(split, dissimilar=torch.zeros(2, 4), pos_rows=none, pos_cols=none)
    out = evaluate_encoder(
        model, empty_split, hand_constraints(dissimilar=np.zeros((2, 4), dtype=bool)), negatives="all", margin_scale=0.2
    )
    assert np.isnan(out["loss"]) and np.isnan(out["constraints_satisfied"])


# =========================================================================== logged loss == mean hinge


def hand_dtw(families: np.ndarray, seed: int = 0) -> np.ndarray:
    """Symmetric DTW-MT stand-in: 0.5-7.5 within a family, 10.5-30 across families."""
    rng = np.random.default_rng(seed)
    same = families[:, None] == families[None]
    dtw = np.where(same, rng.uniform(0.5, 7.5, same.shape), rng.uniform(10.5, 30.0, same.shape))
    dtw = np.triu(dtw, 1)
    return dtw + dtw.T


def tiny_encoder_data(demo_pair, train_pairs, seed=0, pc_dim=4, lang_dim=3) -> EncoderData:
    rng = np.random.default_rng(seed)
    demo_pair = np.asarray(demo_pair)
    n_pairs = demo_pair.max() + 1
    train = np.isin(np.arange(n_pairs), train_pairs)
    traj = rng.normal(size=(len(demo_pair), 15, 10)).astype(np.float32)
    return EncoderData(
        pc_grid=rng.normal(size=(n_pairs, pc_dim)).astype(np.float32),
        bow=rng.normal(size=(n_pairs, lang_dim)).astype(np.float32),
        traj15=traj,
        demo_pair=demo_pair,
        train_pairs=np.flatnonzero(train),
        test_pairs=np.flatnonzero(~train),
        train_demos=np.flatnonzero(train[demo_pair]),
        test_demos=np.flatnonzero(~train[demo_pair]),
    )


def tiny_encoder(data: EncoderData, seed: int = 0, **kw) -> DMEEncoder:
    torch.manual_seed(seed)
    sizes = dict(h_pc=4, h_lang=4, h_pair=4, h_traj1=4, h_traj2=4, embed_dim=3)
    return DMEEncoder(encoder_config(pc_dim=data.pc_grid.shape[1], lang_dim=data.bow.shape[1], **{**sizes, **kw}))


def eval_split_case():
    """Three pairs, all training: pairs 0 and 2 of family A, pair 1 of family B; demo 6 (pair 2's
    optimal) is 9 from everything outside its pair, so pair 2 has similar demos but no dissimilar
    one and gives no sample."""
    demo_pair = np.array([0, 0, 0, 1, 1, 1, 2, 2])
    dtw = hand_dtw(np.array([0, 0, 0, 1, 1, 1, 0, 0]))
    dtw[6, :6] = dtw[:6, 6] = 9.0
    dtw[6, 7] = dtw[7, 6] = 0.5  # demo 6 is pair 2's optimal demo
    data = tiny_encoder_data(demo_pair, train_pairs=[0, 1, 2])
    c = build_constraints(dtw, data.demo_pair, data.train_demos, data.train_pairs, t_s=8.0, t_d=10.0)
    return data, c


def test_split_tensors_follow_the_constraints():
    data, c = eval_split_case()
    split = SplitTensors.build(data, c, torch.device("cpu"))
    assert c.optimal[2] == 6 and not c.dissimilar[2].any() and c.similar[2].any()
    assert np.stack([split.pos_rows.numpy(), split.pos_cols.numpy()], 1).tolist() == c.positives.tolist()
    # pair 0: similar d0, d1, d2 and d7 (family A; d6 is 9 away), dissimilar d3-d5; pair 1: similar
    # d3-d5, dissimilar d0-d2, d7; pair 2: no sample. 4 + 3 = 7 samples, 4 x 3 + 3 x 4 = 24 triples.
    assert c.similar[:2].sum(1).tolist() == [4, 3] and c.dissimilar[:2].sum(1).tolist() == [3, 4]
    assert 2 not in split.pos_rows.tolist() and len(split.pos_rows) == 7 and c.n_triples == 24
    assert torch.equal(split.pc, torch.as_tensor(data.pc_grid[c.pair_idx]))
    assert torch.equal(split.bow, torch.as_tensor(data.bow[c.pair_idx]))
    assert torch.equal(split.traj, torch.as_tensor(data.traj15[c.demo_idx]))
    assert torch.equal(split.dissimilar, torch.as_tensor(c.dissimilar, dtype=torch.float32))
    assert torch.equal(split.delta, torch.as_tensor(c.delta))
    assert split.pos_rows.dtype == split.pos_cols.dtype == torch.long


@pytest.mark.parametrize("negatives, margin_scale", [("all", 0.2), ("most_violating", 0.2), ("most_violating", 1.0)])
@pytest.mark.parametrize("chunk_size", [2, 4096])
def test_evaluated_loss_is_the_mean_hinge_over_every_sample(negatives, margin_scale, chunk_size):
    data, c = eval_split_case()
    split = SplitTensors.build(data, c, torch.device("cpu"))
    model = tiny_encoder(data, dropout=0.5)  # dropout: the evaluation must run in eval mode
    model.fit_traj_normalisation(data.traj15[data.train_demos])
    model.train()
    out = evaluate_encoder(model, split, c, negatives=negatives, margin_scale=margin_scale, chunk_size=chunk_size)
    assert model.training  # given back as it was

    model.eval()
    with torch.no_grad():
        rows, cols = split.pos_rows, split.pos_cols
        pair_emb = model.embed_pairs(split.pc, split.bow)
        traj_emb = model.embed_trajs(split.traj)
        per_sample = [
            hinge_loss(
                pair_emb[r : r + 1],
                traj_emb,
                rows[n : n + 1],
                cols[n : n + 1],
                split.dissimilar,
                split.delta,
                negatives=negatives,
                margin_scale=margin_scale,
            ).item()
            for n, r in enumerate(rows.tolist())
        ]
        batched = hinge_loss(
            pair_emb[rows],
            traj_emb,
            rows,
            cols,
            split.dissimilar,
            split.delta,
            negatives=negatives,
            margin_scale=margin_scale,
        )
    assert len(per_sample) == 7  # more than chunk_size=2: the scan goes in 4 chunks
    assert max(per_sample) > 0 and len(set(per_sample)) > 3  # not a degenerate case
    assert out["loss"] == pytest.approx(np.mean(per_sample), rel=1e-6)
    assert out["loss"] == pytest.approx(batched.item(), rel=1e-6)
    assert out["constraints_satisfied"] == constraints_satisfied(pair_emb, traj_emb, c)


def test_train_encoder_logs_the_mean_hinge_of_both_splits():
    """iterations=0: only the step-0 evaluation, on the untouched weights, is logged."""
    demo_pair = np.repeat(np.arange(4), 3)
    dtw = hand_dtw(np.repeat([0, 1, 0, 1], 3), seed=1)
    data = tiny_encoder_data(demo_pair, train_pairs=[0, 1], seed=1)
    for negatives, margin_scale in (("all", 0.2), ("most_violating", 1.0)):
        model = tiny_encoder(data)
        logged = []
        out = train_encoder(
            model,
            data,
            dtw,
            encoder_training(iterations=0, negatives=negatives, margin_scale=margin_scale),
            seed=0,
            progress=False,
            log_fn=lambda m, step, logged=logged: logged.append((step, m)),
        )
        assert [s for s, _ in logged] == [0] and out["history"] == [{"step": 0, **logged[0][1]}]
        for name, pairs, demos in (
            ("train", data.train_pairs, data.train_demos),
            ("test", data.test_pairs, data.test_demos),
        ):
            c = build_constraints(dtw, data.demo_pair, demos, pairs, t_s=8.0, t_d=10.0)
            with torch.no_grad():
                pair_emb = model.embed_pairs(
                    torch.as_tensor(data.pc_grid[c.pair_idx]), torch.as_tensor(data.bow[c.pair_idx])
                )
                traj_emb = model.embed_trajs(torch.as_tensor(data.traj15[c.demo_idx]))
                pos = torch.as_tensor(c.positives)
                expected = hinge_loss(
                    pair_emb[pos[:, 0]],
                    traj_emb,
                    pos[:, 0],
                    pos[:, 1],
                    torch.as_tensor(c.dissimilar),
                    torch.as_tensor(c.delta),
                    negatives=negatives,
                    margin_scale=margin_scale,
                ).item()
            assert expected > 0
            assert logged[0][1][f"{name}/loss"] == pytest.approx(expected, rel=1e-6), name
            assert logged[0][1][f"{name}/constraints_satisfied"] == constraints_satisfied(pair_emb, traj_emb, c)
        assert out["n_train_samples"] == 6 and out["train_triples"] == out["test_triples"] == 18


# =========================================================================== Equation 5-3 offsets


def waypoints(positions, quats, grippers) -> np.ndarray:
    traj = np.zeros((len(positions), 10))
    traj[np.arange(len(positions)), grippers] = 1.0
    traj[:, 3:6] = positions
    traj[:, 6:] = quats
    return traj


def rot(axis: str, degrees: float) -> Rotation:
    return Rotation.from_euler(axis, degrees, degrees=True)


def test_rotation_offset_of_a_yaw_from_30_to_50_degrees():
    traj = waypoints(
        [[0.1, 0.2, 0.3], [0.4, 0.0, 0.3], [0.4, -0.5, 1.3]],
        [rot("z", 30).as_quat(), rot("z", 50).as_quat(), rot("z", 50).as_quat()],
        [0, 1, 2],
    )
    off = to_offsets(traj)
    np.testing.assert_allclose(off[1, 6:], [0.0, 0.0, SIN10, COS10], atol=1e-12)  # 20 degrees about z
    np.testing.assert_allclose(off[2, 6:], [0.0, 0.0, 0.0, 1.0], atol=1e-12)  # no turn
    # translation offsets p_{t+1} - p_t; row 0: zero translation and the identity rotation
    np.testing.assert_allclose(off[1:, 3:6], [[0.3, -0.2, 0.0], [0.0, -0.5, 1.0]], atol=1e-12)
    assert off[0, 3:].tolist() == [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0]
    # every row keeps its own gripper status, the first one included
    assert off[:, :3].tolist() == [[1, 0, 0], [0, 1, 0], [0, 0, 1]]
    # the quaternions are normalised before use: a scaled input gives the same offsets
    scaled = traj.copy()
    scaled[:, 6:] *= np.array([[2.0], [0.5], [3.0]])
    np.testing.assert_allclose(to_offsets(scaled), off, atol=1e-12)


def test_rotation_offset_is_q_next_times_q_inverse_for_non_commuting_rotations():
    # q_t = 90 deg about x; q_{t+1} = the same, then 90 deg about z in the world frame
    q_t = rot("x", 90)
    q_next = rot("z", 90) * q_t
    np.testing.assert_allclose(q_next.as_quat(), [0.5, 0.5, 0.5, 0.5], atol=1e-12)
    off = to_offsets(waypoints([[0, 0, 0], [0, 0, 0]], [q_t.as_quat(), q_next.as_quat()], [0, 0]))
    # q' = q_{t+1} q_t^-1 = Rz(90); the other order q_t^-1 q_{t+1} would be Ry(90) = (0, .707, 0, .707)
    np.testing.assert_allclose(off[1, 6:], [0.0, 0.0, ROOT_HALF, ROOT_HALF], atol=1e-12)


def test_rotation_offset_takes_the_short_way_round():
    # yaw 170 -> yaw -170 is a 20-degree turn through 180, not 340 degrees back: w >= 0
    off = to_offsets(waypoints([[0, 0, 0], [0, 0, 0]], [rot("z", 170).as_quat(), rot("z", -170).as_quat()], [0, 0]))
    np.testing.assert_allclose(off[1, 6:], [0.0, 0.0, SIN10, COS10], atol=1e-12)
    # the sign of an input quaternion does not matter
    off = to_offsets(waypoints([[0, 0, 0], [0, 0, 0]], [-rot("z", 30).as_quat(), rot("z", 50).as_quat()], [0, 0]))
    np.testing.assert_allclose(off[1, 6:], [0.0, 0.0, SIN10, COS10], atol=1e-12)


def test_integrate_offsets_applies_q_prime_times_q():
    off = np.zeros((3, 10))
    off[:, 0] = [1, 0, 0]
    off[:, 1] = [0, 1, 1]
    off[0, 3:] = [9.0, 9.0, 9.0, 0.3, 0.1, 0.2, 0.9]  # row 0's offset is ignored
    off[1, 3:] = [0.1, 0.0, -0.2, 0.0, 0.0, ROOT_HALF, ROOT_HALF]  # Rz(90)
    off[2, 3:] = [0.0, 0.5, 0.0, 0.0, 0.0, 0.0, 3.0]  # identity, not unit: renormalised
    start_q = np.array([ROOT_HALF, 0.0, 0.0, ROOT_HALF])  # Rx(90)
    out = integrate_offsets(off, [1.0, 2.0, 3.0], start_q)
    np.testing.assert_allclose(out[:, 3:6], [[1.0, 2.0, 3.0], [1.1, 2.0, 2.8], [1.1, 2.5, 2.8]], atol=1e-12)
    # q_1 = Rz(90) Rx(90) = (.5, .5, .5, .5); the other order Rx(90) Rz(90) would be (.5, -.5, .5, .5)
    np.testing.assert_allclose(
        out[:, 6:], [[ROOT_HALF, 0, 0, ROOT_HALF], [0.5, 0.5, 0.5, 0.5], [0.5, 0.5, 0.5, 0.5]], atol=1e-12
    )
    assert out[:, :3].tolist() == [[1, 0, 0], [0, 1, 0], [0, 1, 0]]
    # the start quaternion is normalised too
    np.testing.assert_allclose(integrate_offsets(off, [1.0, 2.0, 3.0], 4 * start_q), out, atol=1e-12)


def test_offsets_of_the_non_commuting_case_integrate_back():
    q_t = rot("x", 90)
    traj = waypoints([[0.0, 0.1, 0.2], [0.3, 0.1, 0.0]], [q_t.as_quat(), (rot("z", 90) * q_t).as_quat()], [2, 0])
    back = integrate_offsets(to_offsets(traj), traj[0, 3:6], traj[0, 6:])
    np.testing.assert_allclose(back, traj, atol=1e-12)


# =========================================================================== decoder resume guard


def test_check_resume_names_the_first_setting_that_differs(tmp_path):
    path = tmp_path / "run.pt"
    saved = {"a": 1, "b": 2.5, "c": {"x": [1, 2]}, "epochs": 3, "p": None}
    check_resume(path, saved, {"a": 1, "b": 2.5, "c": {"x": [1, 2]}, "p": None})  # equal: no error; extra keys ignored
    check_resume(path, saved, {})
    with pytest.raises(ConfigError) as err:
        check_resume(path, saved, {"a": 1, "b": 3.0, "c": {"x": [1]}})
    assert err.value.key == "b"  # the first difference, in the order of the run's settings
    assert str(err.value).startswith(f"config error: b: {path} was written with b=2.5, this run has 3.0; ")
    with pytest.raises(ConfigError) as err:
        check_resume(path, saved, {"a": 1, "c": {"x": [1, 3]}})
    assert err.value.key == "c"
    # a setting the checkpoint never recorded is refused, even when this run's value is None
    with pytest.raises(ConfigError) as err:
        check_resume(path, saved, {"a": 1, "q": None})
    assert err.value.key == "q" and "was written with q=None, this run has None" in str(err.value)
    with pytest.raises(ConfigError, match="p"):
        check_resume(path, saved, {"p": 0})


def tiny_decoder(seed=0, **kw) -> TrajectoryDecoder:
    torch.manual_seed(seed)
    return TrajectoryDecoder(
        decoder_config(context_dim=0, hidden_size=4, num_layers=1, n_mix_trans=1, n_mix_rot=1, **kw)
    )


def decoder_sequences(n, seed=0, T=4):
    rng = np.random.default_rng(seed)
    seq = rng.normal(size=(n, T, 10)).astype(np.float32)
    seq[..., :3] = np.eye(3, dtype=np.float32)[rng.integers(0, 3, size=(n, T))]
    return seq


DECODER_RUN = dict(batch_size=2, lr=1e-3, lr_decay=0.9, clip=5.0, alpha=1.0, beta=1.0, gamma=100.0, seed=0)
X_TRAIN, X_TEST = decoder_sequences(4), decoder_sequences(2, seed=1)


def decoder_args(run: dict, epochs: int) -> tuple:
    """A DECODER_RUN-like dict as train_decoder takes it: the typed settings, then the keywords."""
    optimiser = ("batch_size", "lr", "lr_decay", "clip")
    return (
        decoder_training(epochs=epochs, **{k: run[k] for k in optimiser}),
        {k: v for k, v in run.items() if k not in optimiser},
    )


@pytest.fixture(scope="module")
def decoder_checkpoint(tmp_path_factory):
    path = tmp_path_factory.mktemp("decoder") / "decoder.pt"
    settings, kw = decoder_args(DECODER_RUN, epochs=1)
    train_decoder(tiny_decoder(), X_TRAIN, None, X_TEST, None, settings, checkpoint_path=path, progress=False, **kw)
    return path


@pytest.fixture
def decoder_ckpt(decoder_checkpoint, tmp_path):
    path = tmp_path / "decoder.pt"
    shutil.copy2(decoder_checkpoint, path)
    return path


@pytest.mark.parametrize(
    "key, change",
    [
        ("batch_size", {"batch_size": 3}),
        ("lr", {"lr": 2e-3}),
        ("lr_decay", {"lr_decay": 0.8}),
        ("clip", {"clip": 4.0}),
        ("alpha", {"alpha": 0.5}),
        ("beta", {"beta": 0.5}),
        ("gamma", {"gamma": 50.0}),
        ("seed", {"seed": 1}),
        ("model_config", {"model": {"dropout": 0.1}}),
        ("model_config", {"model": {"eps": 1e-3}}),
        ("n_train", {"x_train": X_TRAIN[:3]}),
        ("patience", {"patience": 2}),
    ],
)
def test_decoder_resume_refuses_a_changed_setting(decoder_ckpt, key, change):
    change = dict(change)
    model = tiny_decoder(**change.pop("model", {}))
    x_train = change.pop("x_train", X_TRAIN)
    logged = []
    with pytest.raises(ConfigError, match=re.escape(key)) as err:
        settings, kw = decoder_args({**DECODER_RUN, **change}, epochs=2)
        train_decoder(
            model,
            x_train,
            None,
            X_TEST,
            None,
            settings,
            checkpoint_path=decoder_ckpt,
            progress=False,
            log_fn=lambda m, step: logged.append(step),
            **kw,
        )
    assert err.value.key == key
    assert str(decoder_ckpt) in str(err.value)
    assert logged == []  # refused before any epoch
    assert load_checkpoint(decoder_ckpt, model=tiny_decoder(), restore_rng=False)["epoch"] == 1


def test_decoder_resume_with_more_epochs_goes_on(decoder_ckpt):
    logged = []
    settings, kw = decoder_args(DECODER_RUN, epochs=3)
    out = train_decoder(
        tiny_decoder(seed=5),
        X_TRAIN,
        None,
        X_TEST,
        None,
        settings,
        checkpoint_path=decoder_ckpt,
        progress=False,
        log_fn=lambda m, step: logged.append(step),
        **kw,
    )
    assert logged == [2, 3] and out["epoch"] == 3
    state = load_checkpoint(decoder_ckpt, model=tiny_decoder(), restore_rng=False)
    assert state["epoch"] == 3 and [h["epoch"] for h in state["history"]] == [1, 2, 3]
    assert state["extra"]["settings"] == {
        **DECODER_RUN,
        "model_config": dataclasses.asdict(tiny_decoder().config),
        "n_train": 4,
        "patience": None,
    }


# =========================================================================== encoder resume guard


def resume_dtw() -> np.ndarray:
    """Pairs 0, 1 train, 2, 3 test, three demos each; pairs 0, 2 of family A, 1, 3 of B.
    Within a family 2, across 20: each split has 2 x 3 samples and 2 x 3 x 3 = 18 triples."""
    fam = np.repeat([0, 1, 0, 1], 3)
    dtw = np.where(fam[:, None] == fam[None], 2.0, 20.0)
    np.fill_diagonal(dtw, 0.0)
    return dtw


RESUME_DATA = tiny_encoder_data(np.repeat(np.arange(4), 3), train_pairs=[0, 1], seed=2)
ENCODER_RUN = dict(
    batch_size=4, lr=1e-3, lr_decay=0.9, decay_every=10000, negatives="all", t_s=8.0, t_d=10.0, margin_scale=0.2, seed=0
)


def encoder_args(run: dict, iterations: int, **settings) -> tuple:
    """An ENCODER_RUN-like dict as train_encoder takes it: the typed settings, then the seed."""
    values = {k: v for k, v in run.items() if k != "seed"}
    return encoder_training(iterations=iterations, **values, **settings), {"seed": run["seed"]}


def _between(dtw, a, b, value=9.0):
    dtw[a, b] = dtw[b, a] = value
    return dtw


def dtw_fewer_samples():
    # demo 1 of pair 0 lies 9 from its pair (neither similar nor dissimilar): 5 samples, not 6
    return _between(_between(resume_dtw(), 0, 1), 1, 2)


def dtw_fewer_train_triples():
    # demo 4 (pair 1) is 9 from demo 0, pair 0's optimal: pair 0 keeps samples but loses a triple
    return _between(resume_dtw(), 0, 4)


def dtw_fewer_test_triples():
    return _between(resume_dtw(), 6, 10)  # the same in the test split (pair 2's optimal is demo 6)


@pytest.fixture(scope="module")
def encoder_checkpoint(tmp_path_factory):
    path = tmp_path_factory.mktemp("encoder") / "encoder.pt"
    settings, kw = encoder_args(ENCODER_RUN, iterations=1, eval_every=0)
    out = train_encoder(
        tiny_encoder(RESUME_DATA), RESUME_DATA, resume_dtw(), settings, checkpoint_path=path, progress=False, **kw
    )
    assert (out["n_train_samples"], out["train_triples"], out["test_triples"]) == (6, 18, 18)
    return path


@pytest.fixture
def encoder_ckpt(encoder_checkpoint, tmp_path):
    path = tmp_path / "encoder.pt"
    shutil.copy2(encoder_checkpoint, path)
    return path


@pytest.mark.parametrize(
    "key, change",
    [
        ("batch_size", {"batch_size": 3}),
        ("lr", {"lr": 2e-3}),
        ("lr_decay", {"lr_decay": 0.8}),
        ("decay_every", {"decay_every": 5000}),
        ("negatives", {"negatives": "most_violating"}),
        ("t_s", {"t_s": 7.0}),
        ("t_d", {"t_d": 12.0}),
        ("margin_scale", {"margin_scale": 0.3}),
        ("seed", {"seed": 1}),
        ("n_train_samples", {"dtw": dtw_fewer_samples}),
        ("train_triples", {"dtw": dtw_fewer_train_triples}),
        ("test_triples", {"dtw": dtw_fewer_test_triples}),
        ("model", {"model": {"dropout": 0.1}}),
        ("model", {"model": {"normalise_traj": False}}),
    ],
)
def test_encoder_resume_refuses_a_changed_setting(encoder_ckpt, key, change):
    change = dict(change)
    model = tiny_encoder(RESUME_DATA, **change.pop("model", {}))
    dtw = change.pop("dtw", resume_dtw)()
    before = {k: v.clone() for k, v in model.state_dict().items()}
    with pytest.raises(ConfigError, match=re.escape(key)) as err:
        settings, kw = encoder_args({**ENCODER_RUN, **change}, iterations=2, eval_every=0)
        train_encoder(model, RESUME_DATA, dtw, settings, checkpoint_path=encoder_ckpt, progress=False, **kw)
    assert err.value.key == key
    assert str(encoder_ckpt) in str(err.value)
    # nothing was loaded into the model: the check comes first
    for name, value in model.state_dict().items():
        if name not in ("traj_mean", "traj_std"):  # the normalisation is fitted on the data before the check
            assert torch.equal(value, before[name]), name


def test_the_changed_data_cases_change_only_their_own_count():
    counts = {}
    for name, make in (
        ("base", resume_dtw),
        ("samples", dtw_fewer_samples),
        ("train", dtw_fewer_train_triples),
        ("test", dtw_fewer_test_triples),
    ):
        d = make()
        train = build_constraints(
            d, RESUME_DATA.demo_pair, RESUME_DATA.train_demos, RESUME_DATA.train_pairs, t_s=8.0, t_d=10.0
        )
        test = build_constraints(
            d, RESUME_DATA.demo_pair, RESUME_DATA.test_demos, RESUME_DATA.test_pairs, t_s=8.0, t_d=10.0
        )
        counts[name] = (len(train.positives), train.n_triples, test.n_triples)
    assert counts == {"base": (6, 18, 18), "samples": (5, 15, 18), "train": (6, 15, 18), "test": (6, 18, 15)}


def test_encoder_resume_with_more_iterations_goes_on(encoder_ckpt):
    logged = []
    settings, kw = encoder_args(ENCODER_RUN, iterations=2, eval_every=0)
    out = train_encoder(
        tiny_encoder(RESUME_DATA, seed=5),
        RESUME_DATA,
        resume_dtw(),
        settings,
        checkpoint_path=encoder_ckpt,
        progress=False,
        log_fn=lambda m, step: logged.append(step),
        **kw,
    )
    assert logged == [2] and out["step"] == 2
    assert [h["step"] for h in out["history"]] == [0, 1, 2]
    run = _checkpoint_run(encoder_ckpt)
    assert run == {
        **ENCODER_RUN,
        "n_train_samples": 6,
        "train_triples": 18,
        "test_triples": 18,
        "model": tiny_encoder(RESUME_DATA).config.to_dict(),
    }


def test_train_encoder_refuses_a_decoder_checkpoint(decoder_checkpoint, tmp_path):
    path = tmp_path / "decoder.pt"
    shutil.copy2(decoder_checkpoint, path)
    with pytest.raises(RuntimeError, match=re.escape(f"{path}: not an encoder checkpoint")):
        settings, kw = encoder_args(ENCODER_RUN, iterations=2)
        train_encoder(
            tiny_encoder(RESUME_DATA), RESUME_DATA, resume_dtw(), settings, checkpoint_path=path, progress=False, **kw
        )


# =========================================================================== checkpoint reader


def saved_checkpoint(path, with_optimizer=True, with_scheduler=True):
    model = tiny_decoder()
    opt = torch.optim.Adam(model.parameters(), lr=1e-3)
    sched = torch.optim.lr_scheduler.ExponentialLR(opt, gamma=0.5)
    save_checkpoint(
        path,
        model=model,
        epoch=2,
        optimizer=opt if with_optimizer else None,
        scheduler=sched if with_scheduler else None,
        history=[{"epoch": 2}],
        extra={"k": 1},
    )
    return path


def fresh():
    model = tiny_decoder(seed=1)
    opt = torch.optim.Adam(model.parameters(), lr=1e-3)
    return model, opt, torch.optim.lr_scheduler.ExponentialLR(opt, gamma=0.5)


def test_a_saved_checkpoint_has_the_format_version(tmp_path):
    payload = torch.load(saved_checkpoint(tmp_path / "a.pt"), weights_only=True)
    assert FORMAT_VERSION == 1 and payload["format_version"] == 1
    assert set(payload) == {"format_version", "epoch", "model", "optimizer", "scheduler", "rng", "history", "extra"}
    model, opt, sched = fresh()
    assert load_checkpoint(tmp_path / "a.pt", model=model, optimizer=opt, scheduler=sched) == {
        "epoch": 2,
        "history": [{"epoch": 2}],
        "extra": {"k": 1},
    }


@pytest.mark.parametrize("reader", ["load_checkpoint", "_checkpoint_run"])
def test_a_corrupt_file_is_named(tmp_path, reader):
    path = tmp_path / "corrupt.pt"
    good = saved_checkpoint(tmp_path / "good.pt").read_bytes()
    path.write_bytes(good[: len(good) // 2])  # a truncated write
    read = (lambda p: load_checkpoint(p, model=tiny_decoder())) if reader == "load_checkpoint" else _checkpoint_run
    with pytest.raises(RuntimeError, match=re.escape(f"{path}: not a readable checkpoint")):
        read(path)


@pytest.mark.parametrize("payload", [{"weights": torch.zeros(2)}, [1, 2, 3], {"format_version": 2}])
def test_a_foreign_payload_is_named(tmp_path, payload):
    path = tmp_path / "foreign.pt"
    torch.save(payload, path)
    with pytest.raises(RuntimeError, match=re.escape(f"{path}: not a trajsynth checkpoint of format 1")):
        load_checkpoint(path, model=tiny_decoder())
    with pytest.raises(RuntimeError, match=re.escape(f"{path}: not an encoder checkpoint")):
        _checkpoint_run(path)


def test_a_format_version_mismatch_is_refused(tmp_path):
    path = saved_checkpoint(tmp_path / "old.pt")
    payload = torch.load(path, weights_only=True)
    for version in (0, 2, None):
        payload["format_version"] = version
        torch.save(payload, path)
        model = tiny_decoder(seed=1)
        before = [p.clone() for p in model.parameters()]
        with pytest.raises(RuntimeError, match=re.escape(f"{path}: not a trajsynth checkpoint of format 1")):
            load_checkpoint(path, model=model)
        assert all(torch.equal(a, b) for a, b in zip(before, model.parameters()))  # nothing loaded


def test_missing_optimizer_or_scheduler_state_is_refused(tmp_path):
    no_opt = saved_checkpoint(tmp_path / "no_opt.pt", with_optimizer=False)
    no_sched = saved_checkpoint(tmp_path / "no_sched.pt", with_scheduler=False)
    model, opt, sched = fresh()
    with pytest.raises(RuntimeError, match=re.escape(f"{no_opt}: checkpoint has no optimizer state")):
        load_checkpoint(no_opt, model=model, optimizer=opt, scheduler=sched)
    with pytest.raises(RuntimeError, match=re.escape(f"{no_sched}: checkpoint has no scheduler state")):
        load_checkpoint(no_sched, model=model, optimizer=opt, scheduler=sched)
    # asking for no optimizer / scheduler is fine
    assert load_checkpoint(no_opt, model=model, scheduler=sched)["epoch"] == 2
    assert load_checkpoint(no_sched, model=model, optimizer=opt)["epoch"] == 2


def test_restore_rng_false_leaves_the_rng_alone(tmp_path):
    path = saved_checkpoint(tmp_path / "rng.pt")
    model = tiny_decoder(seed=1)
    torch.manual_seed(123)
    state = torch.get_rng_state()
    load_checkpoint(path, model=model, restore_rng=False)
    assert torch.equal(torch.get_rng_state(), state)
    load_checkpoint(path, model=model)  # restores the state saved with the checkpoint
    assert not torch.equal(torch.get_rng_state(), state)


# ----------------------------------------------------------------------------- the boundaries of the input checks


def test_decoder_inputs_shapes_are_checked_against_the_model():
    from trajsynth.models.decoder import TrajectoryDecoder
    from trajsynth.training.decoder_training import _prepare

    plain = TrajectoryDecoder(decoder_config(hidden_size=4, num_layers=1, n_mix_trans=1, n_mix_rot=1, context_dim=0))
    x, c = _prepare(plain, np.zeros((3, 2, 10)), None, "train")  # T = 2 is the shortest usable
    assert x.dtype == torch.float32 and x.shape == (3, 2, 10) and c is None
    assert _prepare(plain, np.zeros((3, 2, 10)), np.zeros((3, 0)), "train")[1] is None  # an empty context is none
    for bad in (np.zeros((3, 1, 10)), np.zeros((3, 2, 9)), np.zeros((2, 10))):
        with pytest.raises(ValueError, match=r"train_inputs must be \(N, T >= 2, 10\)"):
            _prepare(plain, bad, None, "train")
    with pytest.raises(ValueError, match="train_inputs must be a float array"):
        _prepare(plain, torch.zeros(3, 2, 10, dtype=torch.int64), None, "train")
    with pytest.raises(ValueError, match="context_dim=0"):
        _prepare(plain, np.zeros((3, 2, 10)), np.zeros((3, 2)), "train")
    ctx = TrajectoryDecoder(decoder_config(hidden_size=4, num_layers=1, n_mix_trans=1, n_mix_rot=1, context_dim=2))
    x, c = _prepare(ctx, torch.zeros(3, 2, 10, dtype=torch.float64), np.ones((3, 2)), "val")
    assert x.dtype == c.dtype == torch.float32 and c.shape == (3, 2)
    with pytest.raises(ValueError, match=r"val_context is None"):
        _prepare(ctx, np.zeros((3, 2, 10)), None, "val")
    for bad in (np.ones((2, 2)), np.ones((3, 3))):
        with pytest.raises(ValueError, match=r"val_context must be \(N=3, 2\)"):
            _prepare(ctx, np.zeros((3, 2, 10)), bad, "val")


def test_dtw_sets_are_checked():
    from trajsynth.metrics import dtw_mt_matrix

    from .helpers.trajectories import still

    np.testing.assert_allclose(dtw_mt_matrix(np.stack([still(0), still(7.5)]), progress=False), [[0, 2], [2, 0]])
    np.testing.assert_allclose(
        dtw_mt_matrix((t for t in [still(0), still(7.5, steps=3)]), progress=False), [[0, 2], [2, 0]]
    )  # any iterable of trajectories
    for bad, match in (
        (np.zeros((2, 3, 9)), r"shape \(K, n, 10\)"),
        (np.zeros((2, 0, 10)), r"n >= 1"),
        (np.zeros((1, 2, 3, 10)), "wrap a single trajectory"),
        (still(0), "wrap a single trajectory"),
    ):
        with pytest.raises(ValueError, match=match):
            dtw_mt_matrix(bad, progress=False)
    assert dtw_mt_matrix([], progress=False).shape == (0, 0)
