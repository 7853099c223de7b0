"""Where and how a process computes: its threads, its seeds and its torch device.

Threads: a fixed count per process (``threads``; 0 = the cores divided by the jobs run at once),
pinned before torch, MKL or numba load, so CPU results repeat to the bit.

Device (``device``: auto | cpu | cuda): ``auto`` takes CUDA when torch sees a GPU, else the CPU.
On CUDA the determinism switches are set (cuDNN deterministic, no autotuning, deterministic
algorithms where torch has them, the cuBLAS workspace setting they need), so a rerun on the
same GPU repeats itself. The models are trained on the device and moved back to the CPU before
they are saved or evaluated: scoring, DTW-MT and the saved weights never depend on where
training ran.

SIGTERM (``kill``, ``timeout``, a scheduler's time limit) is routed to :class:`Terminated`, a
KeyboardInterrupt, wherever an MLflow run is open, so the run ends KILLED as on Ctrl-C; the few
steps that must not be split by it (a run created and remembered, a run closed) hold it back.
"""

from __future__ import annotations

import os
import random
import signal
import sys
import threading
from collections.abc import Iterator
from contextlib import contextmanager

import numpy as np

from .errors import ConfigError

DEVICES = ("auto", "cpu", "cuda")


def resolve_device(name: str, key: str = "device"):
    """``name`` -> a ``torch.device``; a request for CUDA on a machine without it fails naming ``key``."""
    import torch  # lazy: the config schema imports DEVICES at start-up, before a stage needs torch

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
    import torch  # lazy, as in resolve_device

    os.environ.setdefault("CUBLAS_WORKSPACE_CONFIG", ":4096:8")  # needed by deterministic cuBLAS
    torch.backends.cudnn.deterministic = True
    torch.backends.cudnn.benchmark = False
    torch.use_deterministic_algorithms(True, warn_only=True)


def available_cores() -> int:
    """The cores this process may run on (its CPU affinity, which taskset and cgroups narrow)."""
    return len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count() or 1


def resolve_threads(n: int, jobs: int = 1) -> tuple[int, str | None]:
    """The ``threads`` setting -> (threads per process, the OpenMP wait policy to set, or None).

    ``n > 0`` is taken as given. ``n == 0`` (auto) keeps an ``OMP_NUM_THREADS`` a launcher set
    (the joblib launcher gives each of its jobs the cores divided by the jobs), else divides the
    cores by the ``jobs`` this process runs at once. The count never depends on the machine's
    load, so a rerun computes the same floats.

    Every multi-thread process waits passively (``OMP_WAIT_POLICY=PASSIVE``, unless the user
    set one): OpenMP's default spins a waiting thread on its core, and with one other busy
    process on a 2-core machine a spinning 2-thread DME ran many times slower
    (``benchmarks/bench_threads.py`` measures it).
    """
    if n == 0:
        n = int(os.environ.get("OMP_NUM_THREADS") or 0) or max(1, available_cores() // max(1, jobs))
    wait = None if n == 1 or os.environ.get("OMP_WAIT_POLICY") else "PASSIVE"
    return n, wait


def set_threads(n: int, use_torch: bool, jobs: int = 1) -> int:
    """Pin torch and numba to the threads :func:`resolve_threads` gives; returns the count used.

    A fixed thread count makes CPU results repeatable to the bit. The environment variables
    are read when OpenMP, MKL and numba load, so this runs before the stage imports torch.
    """
    n, wait = resolve_threads(n, jobs)
    for var in ("OMP_NUM_THREADS", "MKL_NUM_THREADS", "NUMBA_NUM_THREADS"):
        os.environ[var] = str(n)  # read at import by libraries not imported yet
    if wait:
        os.environ["OMP_WAIT_POLICY"] = wait
    if use_torch:
        import torch  # lazy: a stage that never uses torch does not pay its import

        torch.set_num_threads(n)
    if "numba" in sys.modules:
        import numba  # only when already loaded: importing it here would start its threads early

        numba.set_num_threads(min(n, numba.config.NUMBA_NUM_THREADS))
    return n


def seed_everything(seed: int, use_torch: bool) -> None:
    random.seed(seed)
    np.random.seed(seed)
    if use_torch:
        import torch  # lazy, as in set_threads

        torch.manual_seed(seed)


class Terminated(KeyboardInterrupt):
    """SIGTERM (``kill``, a scheduler's time limit, ``timeout``): the run ends KILLED, as on Ctrl-C."""


_signalled = threading.Event()  # a SIGTERM reached this process (read by the sweep's exit hook)


def _terminate(signum, frame):
    _signalled.set()
    raise Terminated()


def terminated() -> bool:
    """Whether this process has been sent SIGTERM since it started."""
    return _signalled.is_set()


def _main_thread() -> bool:
    return threading.current_thread() is threading.main_thread()  # only it may set a handler


def on_sigterm():
    """Route SIGTERM to :class:`Terminated`; returns the handler it replaces (None off the main thread)."""
    return signal.signal(signal.SIGTERM, _terminate) if _main_thread() else None


def restore_sigterm(previous) -> None:
    if previous is not None:
        signal.signal(signal.SIGTERM, previous)


@contextmanager
def sigterm_held(*, replay: bool = True) -> Iterator[None]:
    """Hold SIGTERM back for the block: a run created and not yet remembered, or half closed, would be
    left RUNNING by a Terminated raised inside it. A SIGTERM that came meanwhile is raised again when
    the block ends (``replay``), or dropped where the block itself ends the run (``replay=False``).
    A Python-level handler, not a signal mask: a mask holds only the calling thread, and the kernel
    hands a process's signal to any thread that does not block it (torch's, loky's)."""
    if not _main_thread():
        yield
        return
    came: list[int] = []
    previous = signal.signal(signal.SIGTERM, lambda signum, frame: came.append(signum))
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, signal.SIG_DFL if previous is None else previous)
        if came and replay:
            signal.raise_signal(signal.SIGTERM)  # to the handler the block found: Terminated, or the default
