"""Where torch computes: the ``device`` setting (auto | cpu | cuda) of training and generation.

``auto`` takes CUDA when torch sees a GPU, else the CPU. On CUDA the determinism switches are
set (cuDNN deterministic, no autotuning, deterministic algorithms where torch has them, the
cuBLAS workspace setting they need), so a rerun on the same GPU repeats itself. The models are
trained on the device and moved back to the CPU before they are saved or evaluated: scoring,
DTW-MT and the saved weights never depend on where training ran.
"""

from __future__ import annotations

import os

DEVICES = ("auto", "cpu", "cuda")


def resolve_device(name: str, key: str = "device"):
    """``name`` -> a ``torch.device``; a request for CUDA on a machine without it fails naming ``key``."""
    import torch

    from .errors import ConfigError

    if name not in DEVICES:
        raise ConfigError(key, f"must be one of {' | '.join(DEVICES)}, got {name!r}")
    if name == "auto":
        name = "cuda" if torch.cuda.is_available() else "cpu"
    if name == "cuda":
        if not torch.cuda.is_available():
            raise ConfigError(key, "is cuda, but torch sees no CUDA device here (use auto or cpu)")
        deterministic_cuda()
    return torch.device(name)


def deterministic_cuda() -> None:
    import torch

    os.environ.setdefault("CUBLAS_WORKSPACE_CONFIG", ":4096:8")  # needed by deterministic cuBLAS
    torch.backends.cudnn.deterministic = True
    torch.backends.cudnn.benchmark = False
    torch.use_deterministic_algorithms(True, warn_only=True)
