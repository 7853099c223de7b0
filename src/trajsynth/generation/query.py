"""A request to the model: one point cloud and one instruction, as the encoder's two inputs.

A model trained on raw Robobarista data (or the synthetic generator) takes a point-cloud CSV in
the raw layout (x, y, z, then optional colour columns) and the instruction as text, and turns
them into occupancy grids and a bag-of-words exactly as ``preprocess`` does. A model trained on
the DME export takes the export's own formats: a 1000-value grid row and a 250-slot
bag-of-words row (the export's words are unknown, so no text can be turned into its slots).
"""

from __future__ import annotations

import re
import warnings
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..data.features import bag_of_words, occupancy_grids, tokenize
from ..data.raw_reader import read_point_cloud
from ..errors import DataFormatError, TrajsynthError

# The most points one point cloud may have, for the CLI and the served model alike: a segmented
# object part has thousands (the synthetic data 400). Turning a cloud into grids is cheap, but
# the scoring server parses a request and checks it against the signature before predict runs,
# building a pandas Series per point, and that time (which no deadline of predict's sees) grows
# with the points: the cap keeps an accepted cloud's parsing a small part of the server's timeout.
MAX_POINTS = 50_000


class InputError(TrajsynthError, ValueError):
    """A request the model cannot answer: names the file, field or word that is wrong."""


class UnknownWordsWarning(UserWarning):
    """Some words of an instruction are not in the model's vocabulary (they are ignored)."""


@dataclass
class Query:
    pc_grid: np.ndarray  # (G,) float32, the encoder's point-cloud input
    bow: np.ndarray  # (V,) float32, the encoder's language input
    points: np.ndarray | None = None  # (k, 3) the cloud itself, for figures (None for an export grid)
    instruction: str = ""


def instruction_bow(text: str, vocabulary: list[str]) -> np.ndarray:
    """Text -> bag-of-words over the model's vocabulary. No known word at all is an error;
    some unknown words give an :class:`UnknownWordsWarning` naming them."""
    if not vocabulary:
        raise InputError(
            "instruction: this model was trained on the DME export, whose words are unknown;"
            " give the instruction as a bag-of-words row (generate.bow)"
        )
    words = tokenize(text)
    known = set(vocabulary)
    unknown = [w for w in words if w not in known]
    if not words or len(unknown) == len(words):
        raise InputError(f"instruction {text!r}: no word is in the model's vocabulary of {len(vocabulary)} words")
    if unknown:
        warnings.warn(
            f"instruction: words not in the model's vocabulary, ignored: {', '.join(sorted(set(unknown)))}",
            UnknownWordsWarning,
            stacklevel=2,
        )
    return bag_of_words([text], vocabulary)[0]


def check_points(count: int, where: str = "point_cloud") -> None:
    """Refuse a point cloud of more than :data:`MAX_POINTS` points, naming the limit."""
    if count > MAX_POINTS:
        raise InputError(f"{where}: {count} points, over the limit of {MAX_POINTS} points per point cloud")


def cloud_grid(points: np.ndarray, grid: dict | None, where: str = "point_cloud") -> np.ndarray:
    """(k, >=3) points -> the model's occupancy grids; checks what the raw reader cannot know."""
    if grid is None:
        raise InputError(
            f"{where}: this model was trained on the DME export and takes the export's grid rows"
            " (generate.grid), not a point cloud"
        )
    points = np.asarray(points, dtype=np.float64)
    if points.ndim != 2 or points.shape[0] == 0 or points.shape[1] < 3:
        raise InputError(f"{where}: need at least one point of x, y, z, got shape {points.shape}")
    check_points(len(points), where)
    if not np.isfinite(points[:, :3]).all():
        raise InputError(f"{where}: coordinates must be finite numbers (found NaN or inf)")
    return occupancy_grids(points, grid["cells"], grid["voxel_sizes"])


def export_row(values, size: int, where: str) -> np.ndarray:
    """An export-format row (a grid of ``size`` values or a bag-of-words) checked for shape and values."""
    row = np.asarray(values, dtype=np.float64)
    if row.ndim != 1 or row.shape[0] != size:
        raise InputError(f"{where}: need {size} values, got shape {row.shape}")
    if not np.isfinite(row).all():
        raise InputError(f"{where}: values must be finite numbers (found NaN or inf)")
    if not (row > 0).any():
        raise InputError(f"{where}: all {size} values are zero (an empty grid or bag-of-words)")
    return row.astype(np.float32)


def read_row_file(path: str | Path, row: int, size: int, key: str) -> np.ndarray:
    """Row ``row`` of a .npy (one row, or a table like the export's ``pc_data_248.npy``) or a
    text file of numbers (comma or white space separated)."""
    path = Path(path)
    try:
        if path.suffix == ".npy":
            table = np.load(path, allow_pickle=False)
        else:
            table = np.loadtxt(path, delimiter="," if "," in path.read_text()[:4096] else None, ndmin=2)
    except (OSError, ValueError) as e:
        raise InputError(f"{path}: cannot be read as numbers for {key} ({type(e).__name__}: {e})") from None
    table = np.atleast_2d(table)
    if table.ndim != 2 or not 0 <= row < len(table):
        raise InputError(f"{path}: has {len(table)} row(s) of shape {table.shape[1:]}; {key}_row={row} is not one")
    return export_row(table[row], size, f"{path} row {row}")


CLOUD_LAYOUT = "the file must hold numbers only: x,y,z (then optional colour columns) per line, comma-separated"


def layout_hint(line: str) -> str:
    """What a point-cloud line that did not parse looks like it is, for the refusal's message."""

    def number(field: str) -> bool:
        try:
            float(field)  # nan and inf are numbers here: the reader names them as non-finite
            return True
        except ValueError:
            return False

    fields = line.split(",")
    if any(re.search("[A-Za-z]", f) and not number(f) for f in fields):
        return f"line {line.strip()[:40]!r} looks like a header; {CLOUD_LAYOUT}"
    if "," not in line and len(line.split()) >= 3:
        return f"values separated by spaces or tabs; {CLOUD_LAYOUT}"
    return ""


def read_cloud(path: str | Path) -> np.ndarray:
    """(k, 3) points of a raw point-cloud CSV; an unreadable, empty or non-finite file is an
    :class:`InputError` naming the file (and the line, from the raw reader). A header line or
    another separator than the comma is named as such."""
    try:
        return read_point_cloud(path)[:, :3]
    except DataFormatError as e:
        hint = ""
        if e.line is not None:
            lines = Path(path).read_text(errors="replace").split("\n")
            hint = layout_hint(lines[e.line - 1]) if e.line <= len(lines) else ""
        raise InputError(f"{e} ({hint})" if hint else str(e)) from None
    except (OSError, ValueError) as e:
        raise InputError(str(e) if isinstance(e, ValueError) else f"{path}: {e.strerror or e}") from None


def point_cloud_query(path: str | Path, instruction: str, grid: dict | None, vocabulary: list[str]) -> Query:
    """A raw point-cloud CSV and an instruction -> :class:`Query`."""
    points = read_cloud(path)
    return Query(cloud_grid(points, grid, str(path)), instruction_bow(instruction, vocabulary), points, instruction)
