"""The DME on a whole split: the share of (i, j, k) triples meeting Equation 4-1
(:func:`constraints_satisfied`) and the mean hinge loss, in chunks that fit in memory."""

from __future__ import annotations

import math
from dataclasses import dataclass

import torch

from ..models.encoder import DMEEncoder
from .encoder_data import EncoderData
from .encoder_loss import Constraints, most_violating


@dataclass(frozen=True)
class SplitTensors:
    """One split's inputs and constraints as tensors, built once before training."""

    pc: torch.Tensor  # (P_s, G)
    bow: torch.Tensor  # (P_s, V)
    traj: torch.Tensor  # (D_s, 15, 10)
    dissimilar: torch.Tensor  # (P_s, D_s) 0/1 float32 (see hinge_loss)
    delta: torch.Tensor  # (D_s, D_s)
    pos_rows: torch.Tensor  # (N,) long
    pos_cols: torch.Tensor  # (N,) long

    @classmethod
    def build(cls, data: EncoderData, c: Constraints, device: torch.device) -> SplitTensors:
        positives = c.positives
        return cls(
            pc=torch.as_tensor(data.pc_grid[c.pair_idx], dtype=torch.float32, device=device),
            bow=torch.as_tensor(data.bow[c.pair_idx], dtype=torch.float32, device=device),
            traj=torch.as_tensor(data.traj15[c.demo_idx], dtype=torch.float32, device=device),
            dissimilar=torch.as_tensor(c.dissimilar, dtype=torch.float32, device=device),
            delta=torch.as_tensor(c.delta, dtype=torch.float32, device=device),
            pos_rows=torch.as_tensor(positives[:, 0], dtype=torch.long, device=device),
            pos_cols=torch.as_tensor(positives[:, 1], dtype=torch.long, device=device),
        )


def _chunks(n: int, size: int):
    for start in range(0, n, size):
        yield slice(start, min(start + size, n))


@torch.no_grad()
def _scan_split(
    pair_emb: torch.Tensor,
    traj_emb: torch.Tensor,
    rows: torch.Tensor,
    cols: torch.Tensor,
    dissimilar: torch.Tensor,
    delta: torch.Tensor,
    *,
    negatives: str | None,
    margin_scale: float,
    chunk_size: int,
) -> tuple[float, int]:
    """Summed hinge over the (pair, similar demo) samples ``rows, cols`` and the number of
    satisfied triples, in one pass of ``chunk_size`` samples x D demos at a time.
    ``negatives=None`` counts the triples only."""
    sims = pair_emb @ traj_emb.T  # (P_s, D_s)
    loss, satisfied = 0.0, 0
    for part in _chunks(len(rows), chunk_size):
        r, c = rows[part], cols[part]
        sims_r, delta_c = sims[r], delta[c]  # (n, D_s)
        mask = dissimilar[r].to(sims.dtype)  # (n, D_s)
        excess = delta_c + sims_r - sims[r, c][:, None]  # (n, D_s) Delta(j,k) + sim(i,k) - sim(i,j)
        satisfied += int(((excess <= 0) * mask).sum())  # Equation 4-1 holds
        if negatives is None:
            continue
        n_dissimilar = mask.sum(1)  # (n,)
        if negatives == "all":
            loss += float(((torch.relu(excess) * mask).sum(1) / n_dissimilar.clamp_min(1)).sum())
        else:
            k = most_violating(sims_r, delta_c, mask > 0, margin_scale)[:, None]  # (n, 1)
            loss += float((torch.relu(excess.gather(1, k)).squeeze(1) * (n_dissimilar > 0)).sum())
    return loss, satisfied


@torch.no_grad()
def constraints_satisfied(
    pair_emb: torch.Tensor, traj_emb: torch.Tensor, constraints: Constraints, *, chunk_size: int = 4096
) -> float:
    """Share of triples (i, j in T_{i,S}, k in T_{i,D}) with sim(i, j) >= Delta(j, k) + sim(i, k) (Eq. 4-1).

    pair_emb (P_s, M) and traj_emb (D_s, M) follow the rows / columns of ``constraints``.
    Exact, not sampled: the triples are walked as (pair, similar demo) rows against every
    demo, ``chunk_size`` rows at a time, so memory stays at chunk_size x D_s however many
    triples there are (about 1.3e7 at Robobarista size). NaN when the split has no triple.
    """
    device = pair_emb.device
    positives = torch.as_tensor(constraints.positives, dtype=torch.long, device=device)
    _, satisfied = _scan_split(
        pair_emb,
        traj_emb,
        positives[:, 0],
        positives[:, 1],
        torch.as_tensor(constraints.dissimilar, dtype=pair_emb.dtype, device=device),
        torch.as_tensor(constraints.delta, dtype=pair_emb.dtype, device=device),
        negatives=None,
        margin_scale=0.0,
        chunk_size=chunk_size,
    )
    total = constraints.n_triples
    return satisfied / total if total else math.nan


@torch.no_grad()
def evaluate_encoder(
    model: DMEEncoder,
    split: SplitTensors,
    constraints: Constraints,
    *,
    negatives: str,
    margin_scale: float,
    chunk_size: int = 4096,
) -> dict[str, float]:
    """The training loss (mean over every sample of a split) and the share of Eq. 4-1 constraints met."""
    was_training = model.training
    model.eval()
    pair_emb = model.embed_pairs(split.pc, split.bow)  # (P_s, M)
    traj_emb = model.embed_trajs(split.traj)  # (D_s, M)
    model.train(was_training)
    loss, satisfied = _scan_split(
        pair_emb,
        traj_emb,
        split.pos_rows,
        split.pos_cols,
        split.dissimilar,
        split.delta,
        negatives=negatives,
        margin_scale=margin_scale,
        chunk_size=chunk_size,
    )
    n, total = len(split.pos_rows), constraints.n_triples
    return {
        "loss": loss / n if n else math.nan,
        "constraints_satisfied": satisfied / total if total else math.nan,
    }
