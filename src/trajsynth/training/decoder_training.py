"""Training loop of the trajectory decoder (thesis Section 5-4-1; Section 5-5-2 with a context).

Adam at 1e-3 with a small exponential decay after every epoch, batches of 20, 100 epochs,
gradients clipped to [-10, 10] element-wise, loss weights alpha, beta, gamma = 1, 1, 100
(Equation 3-15). Teacher forcing: the model sees the true x_t and predicts x_{t+1}.

Reproducibility and resume: epoch e (1-based) shuffles with a ``torch.Generator`` seeded from
(seed, e); dropout draws from the global torch RNG, seeded with ``seed`` when a run starts
fresh and saved in the checkpoint after every epoch. A run resumed from its checkpoint
therefore ends with exactly the parameters of an uninterrupted run (on CPU, with the same
thread count).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import torch

from ..config.schema import TrainDecoderConfig
from ..errors import TrajsynthError
from ..models.decoder import GRIPPER, ROT, TRANS, TrajectoryDecoder, split_teacher_forcing
from ..models.mdn import mixture_mode
from ..progress import progress_bar
from .checkpoint import check_resume, load_checkpoint, save_checkpoint

TERMS = ("loss", "nll_trans", "nll_rot", "nll_gripper")
LogFn = Callable[..., None]  # log_fn(metrics: dict[str, float], step=epoch)
EvalFn = Callable[[TrajectoryDecoder, int], dict[str, float] | None]


class TrainingDivergedError(TrajsynthError, RuntimeError):
    """A loss term became NaN or infinite; names the epoch, the batch, the terms and what to change.

    A project error: a stage ends with its one line, exit status 2 and its run FAILED, not a
    traceback. Its inputs passed their readers' finiteness checks, so the likely cause is a
    learning rate too high for them; ``lr_key`` is the config key that sets it."""

    def __init__(self, epoch: int, batch: int, terms: dict[str, float], lr: float | None = None, lr_key: str = ""):
        self.epoch, self.batch, self.terms, self.lr, self.lr_key = epoch, batch, terms, lr, lr_key
        listed = ", ".join(f"{k}={v}" for k, v in terms.items())
        rate = f" ({lr_key}={lr:g})" if lr is not None and lr_key else ""
        super().__init__(
            f"training diverged at epoch {epoch}, batch {batch}: non-finite {listed}; "
            f"lower the learning rate{rate}, or check the inputs for NaN/inf"
        )

    def __reduce__(self):  # raised in a worker process (a fold's job), it is pickled back to the stage
        return type(self), (self.epoch, self.batch, self.terms, self.lr, self.lr_key)


def check_finite(
    values: dict[str, float], epoch: int, batch: int, lr: float | None = None, lr_key: str = "train_decoder.lr"
) -> None:
    """Raise :class:`TrainingDivergedError` naming every non-finite entry of ``values`` (and the
    learning rate ``lr`` of the config key ``lr_key``, the thing to lower)."""
    bad = {k: v for k, v in values.items() if not math.isfinite(v)}
    if bad:
        raise TrainingDivergedError(epoch, batch, bad, lr, lr_key)


def epoch_generator(seed: int, epoch: int) -> torch.Generator:
    """The shuffling generator of one epoch, a function of (seed, epoch) only."""
    state = np.random.SeedSequence([seed, epoch]).generate_state(1, dtype=np.uint64)[0]
    return torch.Generator().manual_seed(int(state))


def _tensor(a, device: torch.device, name: str) -> torch.Tensor:
    t = torch.as_tensor(np.asarray(a, dtype=np.float32) if not isinstance(a, torch.Tensor) else a)
    if not t.is_floating_point():
        raise ValueError(f"{name} must be a float array, got dtype {t.dtype}")
    return t.to(device=device, dtype=torch.float32)


def _prepare(model: TrajectoryDecoder, inputs, context, name: str) -> tuple[torch.Tensor, torch.Tensor | None]:
    """Check and move one split's sequences (N, T, 10) and context (N, C) onto the model's device."""
    device = next(model.parameters()).device
    x = _tensor(inputs, device, f"{name}_inputs")
    if x.ndim != 3 or x.shape[-1] != model.config.input_dim or x.shape[1] < 2:
        raise ValueError(f"{name}_inputs must be (N, T >= 2, {model.config.input_dim}), got shape {tuple(x.shape)}")
    if model.config.context_dim == 0:
        if context is not None and np.size(context) > 0:
            raise ValueError(f"{name}_context given but the model has context_dim=0 (variant 'none')")
        return x, None
    if context is None:
        raise ValueError(f"{name}_context is None but the model needs (N, {model.config.context_dim})")
    c = _tensor(context, device, f"{name}_context")
    if c.shape != (x.shape[0], model.config.context_dim):
        raise ValueError(f"{name}_context must be (N={x.shape[0]}, {model.config.context_dim}), got {tuple(c.shape)}")
    return x, c


@torch.no_grad()
def evaluate_loss(
    model: TrajectoryDecoder, inputs, context=None, *, alpha: float, beta: float, gamma: float, batch_size: int = 256
) -> dict[str, float]:
    """Teacher-forced loss terms on a whole split (eval mode), averaged over sequences."""
    x_all, c_all = _prepare(model, inputs, context, "eval")
    was_training = model.training
    model.eval()
    sums = dict.fromkeys(TERMS, 0.0)
    for start in range(0, len(x_all), batch_size):
        seq = x_all[start : start + batch_size]
        ctx = None if c_all is None else c_all[start : start + batch_size]
        x, y = split_teacher_forcing(seq)
        _, terms = model(x, ctx, y, alpha=alpha, beta=beta, gamma=gamma)
        for k, v in zip(TERMS, torch.stack([terms[k] for k in TERMS]).tolist()):
            sums[k] += v * len(seq)
    model.train(was_training)
    return {k: v / len(x_all) for k, v in sums.items()}


@torch.no_grad()
def teacher_forced_predictions(model: TrajectoryDecoder, inputs, context=None, batch_size: int = 512) -> torch.Tensor:
    """Most probable next step for every step of (B, T, 10) sequences -> (B, T-1, 10), normalised.

    Row t predicts x_{t+1} from the true x_0..x_t: argmax gripper (one-hot) and, for translation
    and rotation, the mean of the most probable mixture component (the b -> infinity limit).
    Offsets stay z-normalised; de-normalising is the caller's (``ProcessedDataset.denormalise``).
    """
    x_all, c_all = _prepare(model, inputs, context, "prediction")
    was_training = model.training
    model.eval()
    chunks = []
    for start in range(0, len(x_all), batch_size):
        x, _ = split_teacher_forcing(x_all[start : start + batch_size])
        ctx = None if c_all is None else c_all[start : start + batch_size]
        params = model.parse(model(x, ctx)[0])
        out = torch.empty(*x.shape[:2], 10, device=x.device)
        out[..., GRIPPER] = torch.nn.functional.one_hot(params.gripper_logits.argmax(-1), 3).float()
        out[..., TRANS] = mixture_mode(params.trans)
        out[..., ROT] = mixture_mode(params.rot)
        chunks.append(out)
    model.train(was_training)
    return torch.cat(chunks)


# Out of the mutation run (pyproject [tool.mutmut]): the training loop; the tests that guard it train models
# (loss falls, resume equals an uninterrupted run), too slow to repeat for every mutant.
def train_decoder(
    model: TrajectoryDecoder,
    train_inputs,
    train_context,
    test_inputs,
    test_context,
    settings: TrainDecoderConfig,
    *,
    alpha: float,
    beta: float,
    gamma: float,
    seed: int,
    checkpoint_path: str | Path | None = None,
    log_fn: LogFn | None = None,
    eval_fn: EvalFn | None = None,
    progress: bool = True,
    patience: int | None = None,
    heldout: str = "test",
) -> dict[str, float]:  # pragma: no mutate block
    """Train ``model`` in place; return the last epoch's metrics (with ``patience``: the best epoch's).

    ``*_inputs`` are ``dec_inputs``-like (N, T, 10) sequences, ``*_context`` (N, C) or None for a
    ``context_dim=0`` model; ``test_inputs`` may be None (no test metrics). ``settings`` gives the
    optimiser's values (epochs, batch_size, lr, lr_decay, clip; validated by the schema) and
    alpha, beta, gamma the loss weights of Equation 3-15. After every epoch e
    (1-based) ``log_fn(metrics, step=e)`` gets ``train/loss``, ``train/nll_*`` (running means over
    the epoch's batches, per predicted step), ``<heldout>/loss``, ``<heldout>/nll_*``, ``lr`` (the
    rate used in the epoch) and whatever ``eval_fn(model, e)`` returned; then the checkpoint is
    written. If ``checkpoint_path`` exists, training resumes after its last epoch (its settings must
    match). With ``patience`` (early stopping; ``test_inputs`` are then the validation split) training
    stops once ``<heldout>/loss`` has not improved for ``patience`` epochs, the model is left with
    the weights of its best epoch, and the result carries ``best_epoch``; the best weights are
    kept in the checkpoint, so a resumed run stops where an uninterrupted one would.
    ``heldout`` names the held-out split's metrics (``val`` when it is a validation split).
    Raises :class:`TrainingDivergedError` when a loss term turns NaN/inf.
    """
    epochs = settings.epochs
    # What a checkpoint must agree on to be resumed (epochs may grow); _train_epoch reads it too.
    run = {
        "batch_size": int(settings.batch_size),
        "lr": float(settings.lr),
        "lr_decay": float(settings.lr_decay),
        "clip": float(settings.clip),
        "alpha": float(alpha),
        "beta": float(beta),
        "gamma": float(gamma),
        "seed": int(seed),
        "model_config": dataclasses.asdict(model.config),
    }
    x_train, c_train = _prepare(model, train_inputs, train_context, "train")
    has_test = test_inputs is not None and len(test_inputs) > 0
    if has_test:  # checked and moved once, before the first epoch rather than after it
        test_inputs, test_context = _prepare(model, test_inputs, test_context, "test")
    run["n_train"] = len(x_train)
    if patience is not None and not has_test:
        raise ValueError("early stopping (patience) needs validation inputs (test_inputs)")
    run["patience"] = patience

    optimizer = torch.optim.Adam(model.parameters(), lr=settings.lr)
    scheduler = torch.optim.lr_scheduler.ExponentialLR(optimizer, gamma=settings.lr_decay)
    history: list[dict[str, float]] = []
    start_epoch = 0
    best: dict[str, Any] = {"epoch": 0, "loss": math.inf, "state": None}
    if checkpoint_path is not None and Path(checkpoint_path).exists():
        state = load_checkpoint(checkpoint_path, model=model, optimizer=optimizer, scheduler=scheduler)
        check_resume(checkpoint_path, state["extra"].get("settings", {}), run)
        start_epoch, history = state["epoch"], state["history"]
        best = state["extra"].get("best", best)
    else:
        torch.manual_seed(seed)  # dropout's RNG: a fresh run is a function of its seed

    stopped = patience is not None and best["epoch"] and start_epoch - best["epoch"] >= patience
    epochs_left = range(start_epoch + 1, epochs + 1) if not stopped else range(0)
    bar = progress_bar(epochs_left, initial=start_epoch, total=epochs, desc="train_decoder", show=progress)
    for epoch in bar:
        lr_now = optimizer.param_groups[0]["lr"]
        train = _train_epoch(model, optimizer, x_train, c_train, epoch, run)
        metrics = {f"train/{k}": v for k, v in train.items()}
        scheduler.step()
        if has_test:
            test = evaluate_loss(model, test_inputs, test_context, alpha=alpha, beta=beta, gamma=gamma)
            metrics.update({f"{heldout}/{k}": v for k, v in test.items()})
        metrics["lr"] = lr_now
        if eval_fn is not None:
            metrics.update({k: float(v) for k, v in (eval_fn(model, epoch) or {}).items()})
        if log_fn is not None:
            log_fn(metrics, step=epoch)
        history.append({"epoch": epoch, **metrics})
        if patience is not None and metrics[f"{heldout}/loss"] < best["loss"]:
            best = {
                "epoch": epoch,
                "loss": metrics[f"{heldout}/loss"],
                "state": {k: v.detach().clone() for k, v in model.state_dict().items()},
            }
        if checkpoint_path is not None:
            save_checkpoint(
                checkpoint_path,
                model=model,
                epoch=epoch,
                optimizer=optimizer,
                scheduler=scheduler,
                history=history,
                extra={"settings": run, "best": best},
            )
        postfix = {"loss": f"{metrics['train/loss']:.3f}"}
        if has_test:
            postfix[heldout] = f"{metrics[f'{heldout}/loss']:.3f}"
        bar.set_postfix(postfix)
        if patience is not None and epoch - best["epoch"] >= patience:
            break  # no better validation loss for `patience` epochs
    bar.close()
    if patience is not None and best["state"] is not None:
        model.load_state_dict(best["state"])
        return {**history[best["epoch"] - 1], "best_epoch": best["epoch"], "epochs_run": len(history)}
    return dict(history[-1]) if history else {}


# Out of the mutation run (pyproject [tool.mutmut]): the epoch loop; the tests that guard it train models
# (loss falls, resume equals an uninterrupted run), too slow to repeat for every mutant.
def _train_epoch(
    model, optimizer, x_train, c_train, epoch: int, run: dict
) -> dict[str, float]:  # pragma: no mutate block
    """One pass over the shuffled training set; returns the epoch's mean loss terms."""
    model.train()
    perm = torch.randperm(len(x_train), generator=epoch_generator(run["seed"], epoch)).to(x_train.device)
    sums = dict.fromkeys(TERMS, 0.0)
    bs = run["batch_size"]
    for batch, start in enumerate(range(0, len(x_train), bs), start=1):
        idx = perm[start : start + bs]
        x, y = split_teacher_forcing(x_train[idx])  # (b, T-1, 10) each
        ctx = None if c_train is None else c_train[idx]
        _, terms = model(x, ctx, y, alpha=run["alpha"], beta=run["beta"], gamma=run["gamma"])
        values = dict(zip(TERMS, torch.stack([terms[k] for k in TERMS]).tolist()))  # one device sync
        check_finite(values, epoch, batch, lr=optimizer.param_groups[0]["lr"])
        optimizer.zero_grad(set_to_none=True)
        terms["loss"].backward()
        torch.nn.utils.clip_grad_value_(model.parameters(), run["clip"])
        optimizer.step()
        for k, v in values.items():
            sums[k] += v * len(idx)
    return {k: v / len(x_train) for k, v in sums.items()}
