"""Progress bars that suit where they are shown: refreshed live on a terminal, and at most every
:data:`LOG_INTERVAL_S` seconds elsewhere (`dvc repro > log`, CI, a pipe), where every refresh
stays in the log as a line of its own."""

from __future__ import annotations

import sys
import time
from collections.abc import Iterable, Iterator
from contextlib import contextmanager

from tqdm.auto import tqdm

LOG_INTERVAL_S = 5.0


def progress_bar(iterable: Iterable | None = None, *, show: bool | None = True, **options) -> tqdm:
    """A tqdm bar over ``iterable`` (or updated by hand); ``options`` are tqdm's.

    ``show``: True always, False never, None only on a terminal (tqdm's ``disable=None``).
    """
    stream = options.get("file") or sys.stderr
    if not (hasattr(stream, "isatty") and stream.isatty()):
        options["mininterval"] = max(options.get("mininterval", 0.1), LOG_INTERVAL_S)
    return tqdm(iterable, disable=None if show is None else not show, **options)


class Stopwatch:
    """Wall-clock seconds per named phase of a long job, summed over repeats: where its time goes,
    for a log line and the job's MLflow metrics (``time/<phase>_s``)."""

    def __init__(self) -> None:
        self.seconds: dict[str, float] = {}

    @contextmanager
    def phase(self, name: str) -> Iterator[None]:
        start = time.perf_counter()
        try:
            yield
        finally:
            self.seconds[name] = self.seconds.get(name, 0.0) + time.perf_counter() - start

    def metrics(self) -> dict[str, float]:
        return {f"time/{name}_s": round(s, 2) for name, s in self.seconds.items()}

    def summary(self) -> str:
        """'encoder 86 s, decoders 433 s, ...' in the order the phases first ran."""
        return ", ".join(f"{name} {s:.0f} s" for name, s in self.seconds.items())
