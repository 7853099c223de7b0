"""The loss-augmented hinge of thesis Section 4-3: the similar and dissimilar sets of Equation
4-2 over a split's demonstrations (:func:`build_constraints`) and Equation 4-4 for a batch
(:func:`hinge_loss`), against the most violating dissimilar demonstration (Equation 4-3) or
the mean over all of them.

Delta is DTW-MT, passed in as a precomputed (D, D) matrix over all demonstrations of the
dataset: ``Delta(tau_a, tau_b) = dtw[a, b]``. Nothing here computes DTW-MT."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import torch

from ..metrics.optimal import optimal_demos, validate_dtw_matrix


@dataclass(frozen=True)
class Constraints:
    """Equation 4-2 for one split: rows are pairs, columns are demonstrations.

    ``similar[r, c]``: column c is in T_{r,S}; ``dissimilar[r, c]``: in T_{r,D}. A pair with no
    demonstration in the split has ``optimal = -1`` and empty sets.
    """

    pair_idx: np.ndarray  # (P_s,) dataset pair indices of the rows
    demo_idx: np.ndarray  # (D_s,) dataset demo indices of the columns
    optimal: np.ndarray  # (P_s,) column of tau*_i, -1 where the pair has no demo
    similar: np.ndarray  # (P_s, D_s) bool
    dissimilar: np.ndarray  # (P_s, D_s) bool
    delta: np.ndarray  # (D_s, D_s) float32, Delta between the columns

    @property
    def positives(self) -> np.ndarray:
        """(N, 2) (row, column) of every (pair, similar demo) sample that has a constraint.

        Pairs without any dissimilar demonstration have no constraint (and no loss), so
        they are left out: a training batch spends no samples on them.
        """
        usable = self.similar & self.dissimilar.any(1, keepdims=True)
        return np.argwhere(usable)

    @property
    def n_triples(self) -> int:
        """The number of (i, j, k) triples of Equation 4-1: sum over pairs of |T_S| * |T_D|."""
        return int((self.similar.sum(1).astype(np.int64) * self.dissimilar.sum(1)).sum())


def build_constraints(
    dtw: np.ndarray,
    demo_pair: np.ndarray,
    demo_idx: np.ndarray,
    pair_idx: np.ndarray,
    t_s: float,
    t_d: float,
) -> Constraints:
    """Similar / dissimilar sets (Equation 4-2) of ``pair_idx`` among the demos ``demo_idx``.

    ``dtw`` is the (D, D) DTW-MT matrix over all demonstrations and ``demo_pair`` (D,) the pair
    of each. The optimal demonstration of a pair is chosen among its own demos in
    ``demo_idx``; similar means DTW-MT to it < t_s, dissimilar means > t_d (demos in
    between are neither). Pass the training split's indices for training, the test
    split's for test constraints.
    """
    demo_pair = np.asarray(demo_pair)
    dtw = validate_dtw_matrix(dtw, len(demo_pair))
    demo_idx = np.asarray(demo_idx, dtype=np.int64)
    pair_idx = np.asarray(pair_idx, dtype=np.int64)
    if len(np.unique(demo_idx)) != len(demo_idx) or len(np.unique(pair_idx)) != len(pair_idx):
        raise ValueError("build_constraints: demo_idx and pair_idx must not repeat an index")
    optimal_demo = optimal_demos(dtw, demo_pair, pair_idx, demo_idx)  # (P_s,) dataset indices
    column_of = np.full(len(demo_pair), -1, dtype=np.int64)
    column_of[demo_idx] = np.arange(len(demo_idx))
    has_demo = optimal_demo >= 0
    optimal = np.where(has_demo, column_of[np.maximum(optimal_demo, 0)], -1)

    to_optimal = dtw[np.ix_(np.maximum(optimal_demo, 0), demo_idx)]  # (P_s, D_s) Delta(tau*_i, tau)
    similar = (to_optimal < t_s) & has_demo[:, None]
    dissimilar = (to_optimal > t_d) & has_demo[:, None]
    return Constraints(
        pair_idx=pair_idx,
        demo_idx=demo_idx,
        optimal=optimal,
        similar=similar,
        dissimilar=dissimilar,
        delta=dtw[np.ix_(demo_idx, demo_idx)].astype(np.float32),
    )


def most_violating(
    sims: torch.Tensor, delta_rows: torch.Tensor, dissimilar: torch.Tensor, margin_scale: float
) -> torch.Tensor:
    """Equation 4-3: argmax over dissimilar tau of sim(pair, tau) + alpha * Delta(tau_j, tau).

    sims (B, D) similarities of each sample's pair to every demo, delta_rows (B, D)
    Delta(tau_j, .) from each sample's similar demo, dissimilar (B, D) bool. Returns (B,)
    column indices (a row without dissimilar demos gets an arbitrary column).
    """
    score = (sims + margin_scale * delta_rows).masked_fill(~dissimilar, -math.inf)  # (B, D)
    return score.argmax(1)


def hinge_loss(
    pair_emb: torch.Tensor,
    traj_emb: torch.Tensor,
    pair_rows: torch.Tensor,
    similar_cols: torch.Tensor,
    dissimilar: torch.Tensor,
    delta: torch.Tensor,
    *,
    negatives: str,
    margin_scale: float,
    reduction: str = "mean",
) -> torch.Tensor:
    """The loss-augmented hinge of Equation 4-4 for B samples (pair i_b, similar demo j_b).

    pair_emb (B, M): Phi_{P,L} of each sample's pair; traj_emb (D, M): Phi_tau of every
    demonstration of the split (one matmul gives all similarities); pair_rows (B,) and
    similar_cols (B,): the sample's row / column in ``dissimilar`` (P, D) (bool or 0/1 float) and
    ``delta`` (D, D). Per triple the hinge is max(0, Delta(j, k) + sim(i, k) - sim(i, j)).

    ``negatives="all"``: the mean hinge over every dissimilar k of the pair;
    ``"most_violating"``: the hinge of k' of Equation 4-3 only. A sample whose pair has no
    dissimilar demo contributes 0. ``reduction``: "mean" | "sum" | "none" (B,).
    """
    sims = pair_emb @ traj_emb.T  # (B, D)
    sim_pos = sims.gather(1, similar_cols[:, None])  # (B, 1) sim(i, j)
    delta_rows = delta[similar_cols]  # (B, D) Delta(tau_j, .)
    # A float 0/1 mask: multiplying by it is several times faster on CPU than masked_fill.
    mask = dissimilar[pair_rows].to(sims.dtype)  # (B, D)
    n_dissimilar = mask.sum(1)  # (B,)
    if negatives == "all":
        hinge = torch.relu(delta_rows + sims - sim_pos) * mask  # (B, D)
        per_sample = hinge.sum(1) / n_dissimilar.clamp_min(1)  # (B,)
    else:
        k = most_violating(sims.detach(), delta_rows, mask > 0, margin_scale)[:, None]  # (B, 1)
        hinge = torch.relu(delta_rows.gather(1, k) + sims.gather(1, k) - sim_pos).squeeze(1)  # (B,)
        per_sample = hinge * (n_dissimilar > 0)
    if reduction == "mean":
        return per_sample.mean()
    if reduction == "sum":
        return per_sample.sum()
    if reduction == "none":
        return per_sample
    raise ValueError(f"hinge_loss: reduction must be 'mean', 'sum' or 'none', got {reduction!r}")
