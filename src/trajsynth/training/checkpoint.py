"""Training checkpoints: save and resume model, optimiser, scheduler, RNG state and history.

One file per run, rewritten atomically after every epoch (``trajsynth.io.atomic_path``), so a
killed run leaves either the previous or the new checkpoint, never half of one. Files hold
only tensors and plain Python values and are read with ``torch.load(..., weights_only=True)``.
Shared by the decoder and the encoder training loops.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import torch

from ..errors import CheckpointError, ConfigError, why
from ..io import save_torch

FORMAT_VERSION = 1
START_AFRESH = "delete it to start the run afresh"  # what a user does about a checkpoint that cannot be resumed


def capture_rng_state() -> dict[str, Any]:
    """The global torch RNG states (CPU, and every CUDA device when present): dropout draws from them."""
    state: dict[str, Any] = {"cpu": torch.get_rng_state()}
    if torch.cuda.is_available():  # pragma: no mutate block (CUDA only: not reachable on the CPU test machine)
        state["cuda"] = torch.cuda.get_rng_state_all()
    return state


def restore_rng_state(state: dict[str, Any]) -> None:
    torch.set_rng_state(state["cpu"])
    if "cuda" in state and torch.cuda.is_available():  # pragma: no mutate block (CUDA only, as above)
        torch.cuda.set_rng_state_all(state["cuda"])


def save_checkpoint(
    path: str | Path,
    *,
    model: torch.nn.Module,
    epoch: int,
    optimizer: torch.optim.Optimizer | None = None,
    scheduler: Any | None = None,
    history: list[dict[str, float]] | None = None,
    extra: dict[str, Any] | None = None,
) -> None:
    """Write a checkpoint after ``epoch`` completed epochs, capturing the RNG state now.

    ``extra`` holds plain values (ints, floats, strings, lists, dicts) such as the run's
    settings, so a resume can check it continues the same run.
    """
    payload = {
        "format_version": FORMAT_VERSION,
        "epoch": int(epoch),
        "model": model.state_dict(),
        "optimizer": None if optimizer is None else optimizer.state_dict(),
        "scheduler": None if scheduler is None else scheduler.state_dict(),
        "rng": capture_rng_state(),
        "history": list(history or []),
        "extra": dict(extra or {}),
    }
    save_torch(payload, path)


def load_checkpoint(
    path: str | Path,
    *,
    model: torch.nn.Module,
    optimizer: torch.optim.Optimizer | None = None,
    scheduler: Any | None = None,
    restore_rng: bool = True,
) -> dict[str, Any]:
    """Load a checkpoint into the given objects; return ``{"epoch", "history", "extra"}``.

    Tensors are mapped onto the model's device; the RNG state is restored unless told not to.
    """
    path = Path(path)
    device = next(model.parameters()).device
    try:
        payload = torch.load(path, map_location=device, weights_only=True)
    except Exception as exc:  # a corrupt or foreign file: say which one
        raise CheckpointError(f"{path}: not a readable checkpoint ({why(exc)}); {START_AFRESH}") from exc
    if not isinstance(payload, dict) or payload.get("format_version") != FORMAT_VERSION:
        raise CheckpointError(f"{path}: not a trajsynth checkpoint of format {FORMAT_VERSION}; {START_AFRESH}")
    model.load_state_dict(payload["model"])
    if optimizer is not None:
        if payload["optimizer"] is None:
            raise CheckpointError(f"{path}: checkpoint has no optimizer state to resume from; {START_AFRESH}")
        optimizer.load_state_dict(payload["optimizer"])
    if scheduler is not None:
        if payload["scheduler"] is None:
            raise CheckpointError(f"{path}: checkpoint has no scheduler state to resume from; {START_AFRESH}")
        scheduler.load_state_dict(payload["scheduler"])
    if restore_rng:
        # RNG states must be CPU ByteTensors whatever map_location did.
        rng = {k: (v.cpu() if isinstance(v, torch.Tensor) else [t.cpu() for t in v]) for k, v in payload["rng"].items()}
        restore_rng_state(rng)
    return {"epoch": payload["epoch"], "history": payload["history"], "extra": payload["extra"]}


def check_resume(path: str | Path, saved: dict[str, Any], now: dict[str, Any]) -> None:
    """A resumed run must continue the run that wrote ``path``: every setting in ``now`` (the
    caller leaves out what may change on resume, such as the number of epochs) must equal the
    one the checkpoint recorded. Raises ConfigError naming the first setting that differs."""
    for key, value in now.items():
        if key not in saved or saved[key] != value:
            raise ConfigError(
                key,
                f"{path} was written with {key}={saved.get(key)!r}, this run has {value!r}; "
                "delete the checkpoint to start afresh, or resume with its settings",
            )
