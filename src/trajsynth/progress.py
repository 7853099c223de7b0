"""Progress bars that suit where they are shown: refreshed live on a terminal, and at most every
:data:`LOG_INTERVAL_S` seconds elsewhere (`dvc repro > log`, CI, a pipe), where every refresh
stays in the log as a line of its own."""

from __future__ import annotations

import sys
from collections.abc import Iterable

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
