"""The project's own error types: every refusal of bad input is one of these."""

from __future__ import annotations

from pathlib import Path


class TrajsynthError(Exception):
    """Base class: a problem the user can fix, reported in one line."""


class DataFormatError(TrajsynthError, ValueError):
    """A raw data file that cannot be parsed; names the file and, where known, the line."""

    def __init__(self, path: str | Path, reason: str, line: int | None = None):
        self.path = str(path)
        self.line = line
        self.reason = reason
        where = f"{self.path}:{line}" if line is not None else self.path
        super().__init__(f"{where}: {reason}")


class ConfigError(TrajsynthError, ValueError):
    """A configuration value that is out of range or inconsistent; names the key."""

    def __init__(self, key: str, reason: str):
        self.key = key
        self.reason = reason
        super().__init__(f"config error: {key}: {reason}")


class DownloadError(TrajsynthError):
    """A download or archive that is refused (checksum mismatch, unsafe member)."""


class TrackingError(TrajsynthError):
    """The MLflow tracking store cannot be reached or used."""


class MissingStageOutputError(TrajsynthError, FileNotFoundError):
    """An input another stage writes is missing or incomplete; names it and the stage to run."""


class DamagedStageOutputError(TrajsynthError, ValueError):
    """An input another stage writes exists but does not decode (truncated, overwritten by hand);
    names it, why it does not decode (``reason``) and the stage to rerun."""

    def __init__(self, message: str, reason: str):
        self.reason = reason
        super().__init__(message)


class CheckpointError(TrajsynthError, RuntimeError):
    """A training checkpoint that cannot be resumed from (damaged, foreign, incomplete); names it."""


def why(e: BaseException, limit: int = 160) -> str:
    """An exception in one short line: its type and the first sentence of its message (torch's
    and MLflow's messages run over many lines of advice)."""
    first = next((line.strip() for line in str(e).splitlines() if line.strip()), "").split(". ")[0]
    return f"{type(e).__name__}: {first[:limit]}" if first else type(e).__name__
