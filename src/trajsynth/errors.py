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
