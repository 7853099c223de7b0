"""Training the DME encoder with the loss-augmented hinge of thesis Section 4-3.

The pieces, in the order they are used:

- :func:`~trajsynth.metrics.optimal_demos` (imported): tau*_i, the demonstration of pair i with
  the smallest mean DTW-MT to the pair's other demonstrations (Section 4-3: "a good demonstration").
- :func:`build_constraints`: the similar set T_{i,S} = {tau : Delta(tau*_i, tau) < t_S} and the
  dissimilar set T_{i,D} = {tau : Delta(tau*_i, tau) > t_D} of Equation 4-2 (the thesis prints
  ``<`` for both, a typo; see spec/robobarista.md), over the demonstrations of one split.
- :func:`hinge_loss`: Equation 4-4 for a batch of (pair, similar demonstration) samples,
  against the most violating dissimilar demonstration (Equation 4-3) or the mean over all of
  them (Section 4-4: "gives better performance").
- :func:`constraints_satisfied`: the share of (i, j, k) triples meeting Equation 4-1.
- :func:`train_encoder`: Adam, 256 samples a step, 20,000 steps, checkpoint and resume.

Delta is DTW-MT, passed in as a precomputed (D, D) matrix over all demonstrations of the
dataset: ``Delta(tau_a, tau_b) = dtw[a, b]``. Nothing here computes DTW-MT.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import torch

from ..config.schema import TrainEncoderConfig
from ..errors import CheckpointError, why
from ..metrics.optimal import optimal_demos, validate_dtw_matrix
from ..models.encoder import DMEEncoder
from ..progress import progress_bar
from .checkpoint import START_AFRESH, check_resume, load_checkpoint, save_checkpoint

# --------------------------------------------------------------------------- data


@dataclass(frozen=True)
class EncoderData:
    """The arrays the encoder trains on and the split, as dataset row indices."""

    pc_grid: np.ndarray  # (P, G)
    bow: np.ndarray  # (P, V)
    traj15: np.ndarray  # (D, 15, 10) absolute trajectories
    demo_pair: np.ndarray  # (D,) pair index of every demonstration
    train_pairs: np.ndarray  # (P_train,)
    test_pairs: np.ndarray  # (P_test,)
    train_demos: np.ndarray  # (D_train,)
    test_demos: np.ndarray  # (D_test,)

    def __post_init__(self) -> None:
        n_pairs, n_demos = len(self.pc_grid), len(self.traj15)
        if self.pc_grid.ndim != 2 or self.bow.ndim != 2 or len(self.bow) != n_pairs:
            raise ValueError(
                f"EncoderData: pc_grid {self.pc_grid.shape} and bow {self.bow.shape} must be (P, G) and (P, V)"
            )
        if self.traj15.ndim != 3 or self.traj15.shape[2] != 10:
            raise ValueError(f"EncoderData: traj15 must be (D, T, 10), got {self.traj15.shape}")
        if self.demo_pair.shape != (n_demos,):
            raise ValueError(f"EncoderData: demo_pair must be ({n_demos},), got {self.demo_pair.shape}")
        bad = np.flatnonzero((self.demo_pair < 0) | (self.demo_pair >= n_pairs))
        if bad.size:
            raise ValueError(
                f"EncoderData: demonstration {bad[0]} has pair index {self.demo_pair[bad[0]]}, not in [0, {n_pairs})"
            )
        for name, size in (
            ("train_pairs", n_pairs),
            ("test_pairs", n_pairs),
            ("train_demos", n_demos),
            ("test_demos", n_demos),
        ):
            idx = getattr(self, name)
            if idx.ndim != 1 or (idx.size and (idx.min() < 0 or idx.max() >= size)):
                raise ValueError(f"EncoderData: {name} must be indices in [0, {size})")
        for name in ("pc_grid", "bow", "traj15"):
            values = getattr(self, name)
            if not np.all(np.isfinite(values)):
                row = np.argwhere(~np.isfinite(values))[0][0]
                raise ValueError(f"EncoderData: {name} row {row} is not finite")

    @classmethod
    def from_processed(cls, dataset: Any) -> EncoderData:
        """From a :class:`~trajsynth.data.processed.ProcessedDataset` (or anything with its fields).

        Demonstrations must share their pair's split (the split is by pair), so a test
        pair's demonstrations are all held out.
        """
        demo_pair = dataset.demos["pair_id"].to_numpy().astype(np.int64)
        pair_split = dataset.pairs["split"].to_numpy()
        demo_split = dataset.demos["split"].to_numpy()
        if len(demo_pair) and (demo_pair.min() < 0 or demo_pair.max() >= len(pair_split)):
            raise ValueError(f"demos.pair_id must lie in [0, {len(pair_split)})")
        wrong = np.flatnonzero(demo_split != pair_split[demo_pair])
        if wrong.size:
            d = wrong[0]
            raise ValueError(
                f"demo {d} is in split {demo_split[d]!r} but its pair {demo_pair[d]} is in "
                f"{pair_split[demo_pair[d]]!r} "
                f"({wrong.size} such demos); the split must be by pair"
            )
        return cls(
            pc_grid=np.asarray(dataset.pc_grid, dtype=np.float32),
            bow=np.asarray(dataset.bow, dtype=np.float32),
            traj15=np.asarray(dataset.traj15, dtype=np.float32),
            demo_pair=demo_pair,
            train_pairs=np.flatnonzero(pair_split == "train"),
            test_pairs=np.flatnonzero(pair_split == "test"),
            train_demos=np.flatnonzero(demo_split == "train"),
            test_demos=np.flatnonzero(demo_split == "test"),
        )


# --------------------------------------------------------------------------- constraints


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


# --------------------------------------------------------------------------- loss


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


@dataclass(frozen=True)
class _SplitTensors:
    """One split's inputs and constraints as tensors, built once before training."""

    pc: torch.Tensor  # (P_s, G)
    bow: torch.Tensor  # (P_s, V)
    traj: torch.Tensor  # (D_s, 15, 10)
    dissimilar: torch.Tensor  # (P_s, D_s) 0/1 float32 (see hinge_loss)
    delta: torch.Tensor  # (D_s, D_s)
    pos_rows: torch.Tensor  # (N,) long
    pos_cols: torch.Tensor  # (N,) long

    @classmethod
    def build(cls, data: EncoderData, c: Constraints, device: torch.device) -> _SplitTensors:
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
    split: _SplitTensors,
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


# --------------------------------------------------------------------------- checkpoints


def _checkpoint_run(path: Path) -> dict:
    """The settings a checkpoint was written with, read before anything is loaded into the model."""
    try:
        payload = torch.load(path, map_location="cpu", weights_only=True)
    except Exception as exc:  # a corrupt or foreign file: say which one
        raise CheckpointError(f"{path}: not a readable checkpoint ({why(exc)}); {START_AFRESH}") from exc
    run = payload.get("extra", {}).get("encoder_run") if isinstance(payload, dict) else None
    if not isinstance(run, dict):
        raise CheckpointError(f"{path}: not an encoder checkpoint (no encoder_run settings); {START_AFRESH}")
    return run


# --------------------------------------------------------------------------- training


def _batch_indices(seed: int, step: int, n: int, batch_size: int) -> np.ndarray:
    """The samples of one step, a function of (seed, step) only, so a resumed run repeats them."""
    return np.random.default_rng([seed, step]).integers(0, n, size=batch_size)


# Out of the mutation run (pyproject [tool.mutmut]): the training loop; the tests that guard it train models
# (loss falls, resume equals an uninterrupted run), too slow to repeat for every mutant.
def train_encoder(
    model: DMEEncoder,
    data: EncoderData | Any,
    dtw: np.ndarray,
    settings: TrainEncoderConfig,
    *,
    seed: int,
    checkpoint_path: str | Path | None = None,
    log_fn: Callable[[dict[str, float], int], None] | None = None,
    progress: bool = True,
    stop: Callable[[int], bool] | None = None,
) -> dict:  # pragma: no mutate block
    """Train ``model`` in place on the training split (Section 4-4); returns the run's record.

    ``data``: an :class:`EncoderData` or a ProcessedDataset(-like) object; ``dtw`` (D, D)
    DTW-MT over all its demonstrations; ``settings`` the values of the ``train_encoder`` section
    (validated by the schema; ``eval_every=0`` evaluates only at the start and the end). A step
    draws ``batch_size`` (pair, similar demo) samples uniformly from all such samples of the
    training split (a pair counts once per similar demo), embeds every training demonstration,
    and applies :func:`hinge_loss`.
    Adam at ``lr``, multiplied by ``lr_decay`` every ``decay_every`` steps ("a small decay
    after every 10,000 steps").

    Every ``eval_every`` steps (and at step 0 and the end) ``log_fn(metrics, step)`` gets
    ``train/loss``, ``train/constraints_satisfied``, ``test/loss``, ``test/constraints_satisfied``;
    the test split's constraints are built on its own demos. ``stop(step)``, asked after each
    of those evaluations, ends training there when it returns True (early stopping). With ``checkpoint_path`` the
    state is saved atomically every ``checkpoint_every`` steps and at the end, and a run
    finding the file resumes from it: batches depend only on (seed, step) and the torch RNG
    (dropout) is restored, so on CPU with fixed threads a resumed run equals an
    uninterrupted one exactly. The global torch RNG of the caller is left untouched.

    Returns ``{"step", "metrics" (the last evaluation), "history" (all evaluations),
    "seconds", "train_triples", "test_triples", "n_train_samples"}``; the model is left in
    eval mode.
    """
    iterations, batch_size, negatives = settings.iterations, settings.batch_size, settings.negatives
    t_s, t_d, margin_scale, eval_every = settings.t_s, settings.t_d, settings.margin_scale, settings.eval_every
    lr, lr_decay, decay_every = settings.lr, settings.lr_decay, settings.decay_every
    if not isinstance(data, EncoderData):
        data = EncoderData.from_processed(data)
    device = next(model.parameters()).device

    train_c = build_constraints(dtw, data.demo_pair, data.train_demos, data.train_pairs, t_s, t_d)
    test_c = build_constraints(dtw, data.demo_pair, data.test_demos, data.test_pairs, t_s, t_d)
    train = _SplitTensors.build(data, train_c, device)
    test = _SplitTensors.build(data, test_c, device)
    n_samples = len(train.pos_rows)
    if n_samples == 0:
        raise ValueError(
            f"no training sample: no training pair has both a similar (DTW-MT < {t_s}) and a "
            f"dissimilar (DTW-MT > {t_d}) demonstration among {len(data.train_demos)} training demos"
        )
    if model.config.normalise_traj:
        model.fit_traj_normalisation(data.traj15[data.train_demos])

    # The fused kernel is ~20% faster per step on CPU than the per-parameter loop.
    optimizer = torch.optim.Adam(model.parameters(), lr=lr, fused=device.type in ("cpu", "cuda"))
    scheduler = torch.optim.lr_scheduler.StepLR(optimizer, step_size=decay_every, gamma=lr_decay)
    # What a checkpoint must agree on to be resumed (iterations may grow).
    run = {
        "batch_size": batch_size,
        "lr": lr,
        "lr_decay": lr_decay,
        "decay_every": decay_every,
        "negatives": negatives,
        "t_s": t_s,
        "t_d": t_d,
        "margin_scale": margin_scale,
        "seed": seed,
        "n_train_samples": n_samples,
        "train_triples": train_c.n_triples,
        "test_triples": test_c.n_triples,
        "model": model.config.to_dict(),
    }

    def evaluate() -> dict[str, float]:
        metrics = {}
        for name, split, c in (("train", train, train_c), ("test", test, test_c)):
            for key, value in evaluate_encoder(model, split, c, negatives=negatives, margin_scale=margin_scale).items():
                metrics[f"{name}/{key}"] = value
        return metrics

    def record(step: int) -> None:
        metrics = evaluate()
        history.append({"step": step, **metrics})
        if log_fn is not None:
            log_fn(metrics, step)
        bar.set_postfix(
            loss=f"{metrics['train/loss']:.3g}",
            sat=f"{metrics['train/constraints_satisfied']:.3f}",
            test_sat=f"{metrics['test/constraints_satisfied']:.3f}",
        )

    checkpoint_path = Path(checkpoint_path) if checkpoint_path is not None else None
    history: list[dict[str, float]] = []
    start = 0
    began = time.perf_counter()
    # Dropout draws from the global torch RNG: seed it for this run, and fork it so the
    # caller's RNG is left as it was.
    rng_devices = [device.index or 0] if device.type == "cuda" else []
    with torch.random.fork_rng(devices=rng_devices):
        torch.manual_seed(seed)
        if checkpoint_path is not None and checkpoint_path.exists():
            check_resume(checkpoint_path, _checkpoint_run(checkpoint_path), run)
            state = load_checkpoint(checkpoint_path, model=model, optimizer=optimizer, scheduler=scheduler)
            start, history = int(state["epoch"]), list(state["history"])

        def save(step: int) -> None:
            save_checkpoint(
                checkpoint_path,
                model=model,
                epoch=step,
                optimizer=optimizer,
                scheduler=scheduler,
                history=history,
                extra={"encoder_run": run},
            )

        bar = progress_bar(total=iterations, initial=min(start, iterations), desc="train_encoder", show=progress)
        if start == 0:
            record(0)
        model.train()
        reached = iterations  # the step training ends at: iterations, or where stop() ended it
        for step in range(start, iterations):
            pick = torch.from_numpy(_batch_indices(seed, step, n_samples, batch_size)).to(device)
            rows, cols = train.pos_rows[pick], train.pos_cols[pick]  # (B,), (B,)
            # Each distinct pair of the batch is embedded once: with ~200 training pairs a
            # batch of 256 draws most of them several times, and the point-cloud layer is
            # the costliest matmul of the step. (With dropout, a pair's samples in one batch
            # therefore share one dropout mask.)
            distinct, inverse = torch.unique(rows, return_inverse=True)
            pair_emb = model.embed_pairs(train.pc[distinct], train.bow[distinct])[inverse]  # (B, M)
            traj_emb = model.embed_trajs(train.traj)  # (D_train, M)
            loss = hinge_loss(
                pair_emb,
                traj_emb,
                rows,
                cols,
                train.dissimilar,
                train.delta,
                negatives=negatives,
                margin_scale=margin_scale,
            )
            optimizer.zero_grad(set_to_none=True)
            loss.backward()
            optimizer.step()
            scheduler.step()
            done = step + 1
            evaluated = done == iterations or bool(eval_every and done % eval_every == 0)
            if evaluated:
                record(done)
            stopping = evaluated and stop is not None and stop(done)
            if checkpoint_path is not None and (
                done == iterations or stopping or done % settings.checkpoint_every == 0
            ):
                save(done)
            bar.update(1)
            if stopping:
                reached = done
                break
        bar.close()
    model.eval()
    final = {k: v for k, v in history[-1].items() if k != "step"} if history else {}
    return {
        "step": max(start, reached),
        "metrics": final,
        "history": history,
        "seconds": time.perf_counter() - began,
        "train_triples": train_c.n_triples,
        "test_triples": test_c.n_triples,
        "n_train_samples": n_samples,
    }
