"""Training the DME encoder with the loss-augmented hinge of thesis Section 4-3.

The pieces, in the order they are used:

- :func:`~trajsynth.metrics.optimal_demos`: tau*_i, the demonstration of pair i with the
  smallest mean DTW-MT to the pair's other demonstrations (Section 4-3: "a good demonstration").
- :func:`~.encoder_loss.build_constraints`: the similar set T_{i,S} = {tau : Delta(tau*_i, tau) < t_S}
  and the dissimilar set T_{i,D} = {tau : Delta(tau*_i, tau) > t_D} of Equation 4-2 (the thesis
  prints ``<`` for both, a typo; see spec/robobarista.md), over the demonstrations of one split.
- :func:`~.encoder_loss.hinge_loss`: Equation 4-4 for a batch of (pair, similar demonstration)
  samples, against the most violating dissimilar demonstration (Equation 4-3) or the mean over
  all of them (Section 4-4: "gives better performance").
- :func:`~.encoder_eval.constraints_satisfied`: the share of (i, j, k) triples meeting Equation 4-1.
- :func:`train_encoder` (here): Adam, 256 samples a step, 20,000 steps, checkpoint and resume.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import torch

from ..config.schema import TrainEncoderConfig
from ..errors import CheckpointError, why
from ..models.encoder import DMEEncoder
from ..progress import progress_bar
from .checkpoint import START_AFRESH, check_resume, load_checkpoint, save_checkpoint
from .encoder_data import EncoderData
from .encoder_eval import SplitTensors, evaluate_encoder
from .encoder_loss import build_constraints, hinge_loss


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


def _batch_indices(seed: int, step: int, n: int, batch_size: int) -> np.ndarray:
    """The samples of one step, a function of (seed, step) only, so a resumed run repeats them."""
    return np.random.default_rng([seed, step]).integers(0, n, size=batch_size)


def _splits(data: EncoderData, dtw: np.ndarray, t_s: float, t_d: float, device) -> tuple:
    """(train constraints, test constraints, train tensors, test tensors): each split's constraints
    built on its own demonstrations; refuses a training split without a single sample."""
    train_c = build_constraints(dtw, data.demo_pair, data.train_demos, data.train_pairs, t_s, t_d)
    test_c = build_constraints(dtw, data.demo_pair, data.test_demos, data.test_pairs, t_s, t_d)
    train = SplitTensors.build(data, train_c, device)
    if len(train.pos_rows) == 0:
        raise ValueError(
            f"no training sample: no training pair has both a similar (DTW-MT < {t_s}) and a "
            f"dissimilar (DTW-MT > {t_d}) demonstration among {len(data.train_demos)} training demos"
        )
    return train_c, test_c, train, SplitTensors.build(data, test_c, device)


def _step(
    model: DMEEncoder, train: SplitTensors, pick: torch.Tensor, optimizer, *, negatives: str, margin_scale: float
):
    """One optimiser step on the (pair, similar demonstration) samples ``pick`` of the split."""
    rows, cols = train.pos_rows[pick], train.pos_cols[pick]  # (B,), (B,)
    # Each distinct pair of the batch is embedded once: with ~200 training pairs a batch of 256
    # draws most of them several times, and the point-cloud layer is the costliest matmul of the
    # step. (With dropout, a pair's samples in one batch therefore share one dropout mask.)
    distinct, inverse = torch.unique(rows, return_inverse=True)
    pair_emb = model.embed_pairs(train.pc[distinct], train.bow[distinct])[inverse]  # (B, M)
    traj_emb = model.embed_trajs(train.traj)  # (D_train, M)
    loss = hinge_loss(
        pair_emb, traj_emb, rows, cols, train.dissimilar, train.delta, negatives=negatives, margin_scale=margin_scale
    )
    optimizer.zero_grad(set_to_none=True)
    loss.backward()
    optimizer.step()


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

    train_c, test_c, train, test = _splits(data, dtw, t_s, t_d, device)
    n_samples = len(train.pos_rows)
    if model.config.normalise_traj:
        model.fit_traj_normalisation(data.traj15[data.train_demos])

    # The fused kernel is ~20% faster per step on CPU than the per-parameter loop.
    optimizer = torch.optim.Adam(model.parameters(), lr=lr, fused=device.type in ("cpu", "cuda"))
    scheduler = torch.optim.lr_scheduler.StepLR(optimizer, step_size=decay_every, gamma=lr_decay)
    # What a checkpoint must agree on to be resumed (iterations may grow).
    resumable = ("batch_size", "lr", "lr_decay", "decay_every", "negatives", "t_s", "t_d", "margin_scale")
    run = {
        **{k: getattr(settings, k) for k in resumable},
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
            _step(model, train, pick, optimizer, negatives=negatives, margin_scale=margin_scale)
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
