"""Reader of the raw Robobarista layout (spec/robobarista.md, "On-disk layout").

```
<root>/folds.json                           {"obj001": 1, ...}  object -> fold (optional)
<root>/objNNN/manual_*.yaml                 {"steps": [[<part_id>, "<instruction>"], ...]}
<root>/objNNN/pointcloud_objNNN_<part_id>   CSV, no header: x,y,z then optional colour columns
<root>/objNNN/user_input/*.yaml             {"entries": {<key>: {"part", "uuid", "step"?, "user"?, "family"?}}}
<root>/objNNN/user_input/<uuid>             one demonstration, one item a line
```

The public loader ``eval``s every waypoint line, a code-execution hole. Here every number is
matched by a strict ASCII regex before ``float()``; anything else is refused with the file and
line. Every problem in any of these files becomes a ``DataFormatError`` (a ``ValueError``),
whatever bytes the files hold.

What is fatal and what is skipped:

- a malformed *demonstration* (bad line, too few waypoints, bad quaternion, missing file, a part
  or step with no manual step) is skipped with a ``SkippedDemoWarning`` and recorded in
  ``RawDataset.skipped``; ``strict=True`` raises the first one instead;
- a malformed manual, user_input yaml, folds.json or point-cloud CSV is always fatal: a pair
  without its instruction or cloud cannot be used, and silently dropping an object would
  change the dataset without anyone noticing. A manual step whose part has no point-cloud file
  is fatal for the same reason.
"""

from __future__ import annotations

import codecs
import io
import json
import math
import os
import re
import stat
import warnings
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from ..errors import DataFormatError
from .records import GRIPPER_STATES, N_FEATURES, Demonstration, Pair, PartCloud, RawDataset

QUAT_NORM_TOLERANCE = 1e-2  # quaternions within this of unit norm are normalised, others refused
MIN_WAYPOINTS = 2
MAX_FILE_BYTES_KEY = "data.max_file_bytes"  # the params key of read_raw_dataset's max_file_bytes
READ_CHUNK_BYTES = 1 << 20  # a point cloud is checked and parsed this much at a time
CLOUD_CHUNK_ROWS = 1 << 16  # rows the strict point-cloud parser collects before packing them

# ASCII digits only: float() alone would also take "1_0", " 1" or Arabic-Indic digits.
# nan/inf are matched so that they can be refused as non-finite with a clear reason.
_NUMBER = re.compile(
    r"[+-]?(?:(?:\d+(?:\.\d*)?|\.\d+)(?:[eE][+-]?\d+)?|nan|inf(?:inity)?)",
    re.ASCII | re.IGNORECASE,
)
_QUOTES = ("'", '"')
# Demonstration and point-cloud files are ASCII: printable characters, tabs and line ends (LF or
# CRLF). str.strip and str.split alone would also pass a no-break space, an em space, a file
# separator (0x1c-0x1f), NEL (0x85) or a vertical tab around a number.
_OUTSIDE_ASCII = re.compile(r"[^\x20-\x7e\t\r\n]|\r(?!\n)")
_OUTSIDE_ASCII_BYTES = re.compile(rb"[^\x20-\x7e\t\r\n]|\r(?!\n)")  # the same, on undecoded bytes
_BLANKS = " \t"  # the only characters a number or a token may be padded with


class SkippedDemoWarning(UserWarning):
    """A malformed demonstration was skipped (non-strict reading)."""


# --------------------------------------------------------------------------- text and numbers


def _open_regular(path: Path, max_bytes: int | None):
    """``path`` opened for binary reading once it is a regular file of at most ``max_bytes``.

    Opened without blocking and checked on the open file: a fifo would block ``open`` forever and
    a device (``/dev/zero``) never ends, and a name swapped after a check would slip past it.
    """
    try:
        fd = os.open(path, os.O_RDONLY | getattr(os, "O_NONBLOCK", 0))
    except OSError as e:
        raise DataFormatError(path, f"cannot read: {e.strerror or e}") from None
    info = os.fstat(fd)
    if not stat.S_ISREG(info.st_mode):
        os.close(fd)
        raise DataFormatError(path, "not a regular file (a fifo, device or socket)")
    if max_bytes is not None and info.st_size > max_bytes:
        os.close(fd)
        raise DataFormatError(path, _too_large(info.st_size, max_bytes))
    return os.fdopen(fd, "rb")


def _too_large(size: int, max_bytes: int) -> str:
    return f"{size} bytes, over the limit of {max_bytes} bytes for one raw file ({MAX_FILE_BYTES_KEY})"


def _read_text(path: Path, max_bytes: int | None = None) -> str:
    """The file decoded as UTF-8 (a leading BOM dropped); undecodable bytes name their line.

    ``max_bytes``: a larger file is refused before it is read (None: no limit).
    """
    try:
        with _open_regular(path, max_bytes) as f:
            # at most one byte past the limit: a file that grew after the size check is refused too
            data = f.read() if max_bytes is None else f.read(max_bytes + 1)
    except OSError as e:
        raise DataFormatError(path, f"cannot read: {e.strerror or e}") from None
    if max_bytes is not None and len(data) > max_bytes:
        raise DataFormatError(path, _too_large(len(data), max_bytes))
    if data.startswith(codecs.BOM_UTF8):
        data = data[len(codecs.BOM_UTF8) :]
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as e:
        line = data[: e.start].count(b"\n") + 1
        raise DataFormatError(path, f"not UTF-8 text (byte 0x{data[e.start]:02x})", line) from None


def _read_ascii(path: Path, max_bytes: int | None = None) -> str:
    """:func:`_read_text` of a file whose format is ASCII; another character names its line."""
    text = _read_text(path, max_bytes)
    bad = _OUTSIDE_ASCII.search(text)
    if bad is not None:
        line = text[: bad.start()].count("\n") + 1
        char = bad.group()
        what = "a carriage return not followed by a line feed" if char == "\r" else f"character U+{ord(char):04X}"
        raise DataFormatError(path, f"{what} outside the format (ASCII numbers, tabs, LF or CRLF line ends)", line)
    return text


def _check_ascii_file(path: Path, max_bytes: int | None) -> None:
    """:func:`_read_ascii`'s check, streamed: a large file is never held whole in memory.

    A file that fails it is read again by :func:`_read_ascii` (at most ``max_bytes``) for the
    very same message and line as every other reader gives.
    """
    try:
        with _open_regular(path, max_bytes) as f:
            carry = f.read(len(codecs.BOM_UTF8)).removeprefix(codecs.BOM_UTF8)
            total = len(carry)
            while True:
                chunk = f.read(READ_CHUNK_BYTES)
                total += len(chunk)
                if max_bytes is not None and total > max_bytes:  # grew after the size check
                    raise DataFormatError(path, _too_large(total, max_bytes))
                buffer, carry = carry + chunk, b""
                if chunk and buffer.endswith(b"\r"):  # its line feed may open the next chunk
                    buffer, carry = buffer[:-1], b"\r"
                if _OUTSIDE_ASCII_BYTES.search(buffer):
                    _read_ascii(path, max_bytes)
                    raise DataFormatError(path, "not ASCII text")  # _read_ascii raises first
                if not chunk:
                    return
    except OSError as e:
        raise DataFormatError(path, f"cannot read: {e.strerror or e}") from None


def _short(text: str, limit: int = 60) -> str:
    return repr(text if len(text) <= limit else text[:limit] + "...")


def _parse_numbers(items: list[str], path: Path, line: int) -> list[float]:
    """Strictly parse number strings; refuse non-numbers and non-finite values."""
    values = []
    for item in items:
        item = item.strip(_BLANKS)
        if not _NUMBER.fullmatch(item):
            raise DataFormatError(path, f"not a number: {_short(item)}", line)
        value = float(item)
        if not math.isfinite(value):
            raise DataFormatError(path, f"non-finite number: {_short(item)}", line)
        values.append(value)
    return values


# --------------------------------------------------------------------------- demonstrations


def _parse_gripper(text: str, path: Path, line: int) -> str | None:
    """The gripper status of an action line (quotes allowed), or None if it is not one.

    ``open``, ``close`` and ``hold`` may each be followed by numeric options (e.g.
    ``hold 0.3 0.1``); the options are checked and then dropped, the record has no place
    for them.
    """
    if len(text) >= 2 and text[0] in _QUOTES and text[-1] == text[0]:
        text = text[1:-1].strip(_BLANKS)
    tokens = [token for token in re.split(r"[ \t]+", text) if token]
    if not tokens or tokens[0] not in GRIPPER_STATES:
        return None
    _parse_numbers(tokens[1:], path, line)
    return tokens[0]


def _parse_waypoint(text: str, path: Path, line: int) -> list[float]:
    """``[x, y, z, qx, qy, qz, qw]`` -> 7 floats, the quaternion normalised."""
    if not text.endswith("]"):
        raise DataFormatError(path, f"waypoint without closing ']': {_short(text)}", line)
    values = _parse_numbers(text[1:-1].split(","), path, line)
    if len(values) != 7:
        raise DataFormatError(path, f"waypoint has {len(values)} numbers, expected 7", line)
    quat = values[3:]
    norm = math.hypot(*quat)  # hypot scales internally: no overflow for large components
    if norm == 0.0:
        raise DataFormatError(path, "zero quaternion", line)
    if not math.isfinite(norm) or abs(norm - 1.0) > QUAT_NORM_TOLERANCE:
        raise DataFormatError(path, f"quaternion norm {norm:.6g} is not within {QUAT_NORM_TOLERANCE} of 1", line)
    return values[:3] + [q / norm for q in quat]


def parse_demonstration(path: str | Path, max_bytes: int | None = None) -> np.ndarray:
    """Parse one demonstration file into an (n, 10) float64 trajectory.

    Rows are ``[open, close, hold, tx, ty, tz, qx, qy, qz, qw]``: each waypoint takes the
    one-hot status of the latest gripper action before it. Blank lines and CRLF endings are
    ignored. Raises ``DataFormatError(path, reason, line)`` for an unknown line, a wrong
    number count, a non-finite number, a waypoint before any gripper action, a quaternion
    further than 1e-2 from unit norm, or fewer than 2 waypoints (``line`` None: the file as a
    whole), and a file over ``max_bytes`` (None: no limit) before reading it.
    """
    path = Path(path)
    rows: list[list[float]] = []
    status: str | None = None
    for line_no, raw in enumerate(_read_ascii(path, max_bytes).split("\n"), start=1):
        text = raw.strip(_BLANKS + "\r")
        if not text:
            continue
        if text.startswith("["):
            pose = _parse_waypoint(text, path, line_no)
            if status is None:
                raise DataFormatError(path, "waypoint before any gripper action", line_no)
            one_hot = [1.0 if s == status else 0.0 for s in GRIPPER_STATES]
            rows.append(one_hot + pose)
            continue
        gripper = _parse_gripper(text, path, line_no)
        if gripper is None:
            raise DataFormatError(path, f"unknown line {_short(text)}", line_no)
        status = gripper
    if len(rows) < MIN_WAYPOINTS:
        raise DataFormatError(path, f"{len(rows)} waypoint(s), need at least {MIN_WAYPOINTS}")
    return np.asarray(rows, dtype=np.float64).reshape(-1, N_FEATURES)


# --------------------------------------------------------------------------- yaml / json


class _LineLoader(yaml.SafeLoader):
    """A SafeLoader that remembers the line where each mapping and sequence starts.

    ``lines`` maps ``id(obj)`` -> 1-based line, so error messages can point at an entry.
    """

    def __init__(self, stream: str):
        super().__init__(stream)
        self.lines: dict[int, int] = {}


def _with_line(construct):
    def constructor(loader: _LineLoader, node: yaml.Node):
        parts = construct(loader, node)
        data = next(parts)
        loader.lines[id(data)] = node.start_mark.line + 1
        yield data
        yield from parts  # fill the container (PyYAML's two-step construction)

    return constructor


_LineLoader.add_constructor("tag:yaml.org,2002:map", _with_line(yaml.SafeLoader.construct_yaml_map))
_LineLoader.add_constructor("tag:yaml.org,2002:seq", _with_line(yaml.SafeLoader.construct_yaml_seq))


def _load_yaml(path: Path, max_bytes: int | None) -> tuple[Any, dict[int, int]]:
    """``yaml.safe_load`` of a file -> (data, line of each container); errors name the line."""
    text = _read_text(path, max_bytes)
    loader = None
    try:
        loader = _LineLoader(text)  # the reader already refuses non-printable characters here
        return loader.get_single_data(), loader.lines
    except yaml.MarkedYAMLError as e:
        mark = e.problem_mark or e.context_mark
        reason = f"invalid YAML: {e.problem or type(e).__name__}"
        if e.context and e.context_mark is not None and e.context_mark is not mark:
            reason += f" ({e.context} from line {e.context_mark.line + 1})"
        raise DataFormatError(path, reason, mark.line + 1 if mark else None) from None
    except yaml.reader.ReaderError as e:
        line = text[: e.position].count("\n") + 1
        char = f"#x{e.character:04x}" if isinstance(e.character, int) else repr(e.character)
        raise DataFormatError(path, f"invalid YAML: unacceptable character {char}", line) from None
    except Exception as e:  # noqa: BLE001 - e.g. a bad timestamp (ValueError), deep nesting (RecursionError)
        raise DataFormatError(path, f"invalid YAML: {type(e).__name__}: {e}") from None
    finally:
        if loader is not None:
            loader.dispose()


def _identifier(value: Any) -> str | None:
    """A part id or uuid written as a YAML string or integer, as a string; None otherwise."""
    if isinstance(value, bool):
        return None
    if isinstance(value, str) and value:
        return value
    if isinstance(value, int):
        return str(value)
    return None


def read_folds(path: str | Path, max_bytes: int | None = None) -> dict[str, int]:
    """``folds.json``: {object_id: fold (int)}; a file over ``max_bytes`` is refused unread."""
    path = Path(path)
    text = _read_text(path, max_bytes)
    try:
        data = json.loads(text)
    except json.JSONDecodeError as e:
        raise DataFormatError(path, f"invalid JSON: {e.msg}", e.lineno) from None
    except Exception as e:  # noqa: BLE001 - RecursionError on deep nesting
        raise DataFormatError(path, f"invalid JSON: {type(e).__name__}") from None
    if not isinstance(data, dict):
        raise DataFormatError(path, "expected an object {object_id: fold}")
    for key, fold in data.items():
        if isinstance(fold, bool) or not isinstance(fold, int):
            raise DataFormatError(path, f"fold of {_short(key)} is not an integer: {_short(repr(fold))}")
    return dict(data)


def read_manual(path: str | Path, max_bytes: int | None = None) -> list[tuple[str, str, int | None]]:
    """A ``manual_*.yaml``: its steps as (part_id, instruction, line); over ``max_bytes``: refused unread."""
    path = Path(path)
    data, lines = _load_yaml(path, max_bytes)
    if not isinstance(data, dict) or not isinstance(data.get("steps"), list):
        raise DataFormatError(path, "expected a mapping with a 'steps' list", lines.get(id(data)))
    steps = []
    for index, step in enumerate(data["steps"]):
        line = lines.get(id(step), lines.get(id(data["steps"])))
        if not isinstance(step, list) or len(step) != 2:
            raise DataFormatError(path, f"step {index} is not [part_id, instruction]", line)
        part_id, instruction = _identifier(step[0]), step[1]
        if part_id is None or not isinstance(instruction, str):
            raise DataFormatError(path, f"step {index}: part_id must be a string and instruction text", line)
        steps.append((part_id, instruction, line))
    if not steps:
        raise DataFormatError(path, "manual has no steps", lines.get(id(data)))
    return steps


def read_user_input(path: str | Path, max_bytes: int | None = None) -> list[dict]:
    """A user_input yaml: its entries as dicts with part, uuid, step, user, family, line.

    The structure is checked (fatal); whether the part, step and file exist is the caller's
    business (a skipped demonstration). A file over ``max_bytes`` is refused unread.
    """
    path = Path(path)
    data, lines = _load_yaml(path, max_bytes)
    if not isinstance(data, dict) or not isinstance(data.get("entries"), dict):
        raise DataFormatError(path, "expected a mapping with an 'entries' mapping", lines.get(id(data)))
    entries = []
    for key, entry in data["entries"].items():
        line = lines.get(id(entry), lines.get(id(data["entries"])))
        name = _short(str(key))
        if not isinstance(entry, dict):
            raise DataFormatError(path, f"entry {name} is not a mapping", line)
        part_id, uuid = _identifier(entry.get("part")), _identifier(entry.get("uuid"))
        if part_id is None:
            raise DataFormatError(path, f"entry {name}: 'part' missing or not a string", line)
        if uuid is None or "/" in uuid or "\\" in uuid or uuid in (".", "..") or "\0" in uuid:
            raise DataFormatError(path, f"entry {name}: 'uuid' missing or not a plain file name", line)
        step = entry.get("step")
        if step is not None and (isinstance(step, bool) or not isinstance(step, int)):
            raise DataFormatError(path, f"entry {name}: 'step' is not an integer", line)
        family = entry.get("family")
        if family is not None and not isinstance(family, str):
            raise DataFormatError(path, f"entry {name}: 'family' is not a string", line)
        user = entry.get("user")
        if isinstance(user, (dict, list)):
            raise DataFormatError(path, f"entry {name}: 'user' is not a scalar", line)
        entries.append(
            {
                "part": part_id,
                "uuid": uuid,
                "step": step,
                "user": None if user is None else str(user),
                "family": family,
                "line": line,
            }
        )
    return entries


# --------------------------------------------------------------------------- point clouds


def read_point_cloud(path: str | Path, max_bytes: int | None = None) -> np.ndarray:
    """A point-cloud CSV -> (k, c) float64 array, c >= 3 (x, y, z, then colour columns).

    Blank lines are ignored; every line must have the same number of finite numbers. A file
    over ``max_bytes`` (None: no limit) is refused before it is read. The file is streamed, never
    held whole as text: memory is about the array's own size (a few times the file's bytes at most).
    """
    path = Path(path)
    _check_ascii_file(path, max_bytes)
    try:  # fast path: numpy's C parser; any doubt falls back to the line-by-line check below
        with _open_cloud(path, max_bytes) as f, warnings.catch_warnings():
            warnings.simplefilter("ignore")  # "input contained no data"
            points = np.loadtxt(f, delimiter=",", comments=None, ndmin=2, dtype=np.float64)
        if points.shape[0] > 0 and points.shape[1] >= 3 and np.isfinite(points).all():
            return points
        del points
    except Exception:  # noqa: BLE001, S110 - the strict parser below names the file and line
        pass
    return _parse_cloud_lines(path, max_bytes)


def _open_cloud(path: Path, max_bytes: int | None) -> io.TextIOWrapper:
    """The checked ASCII file as text, a leading BOM dropped, line ends left as they are."""
    return io.TextIOWrapper(_open_regular(path, max_bytes), encoding="utf-8-sig", newline="")


def _parse_cloud_lines(path: Path, max_bytes: int | None) -> np.ndarray:
    """The strict parser: line by line, rows packed into float64 blocks as they come (a list of
    Python floats costs several times the array)."""
    blocks: list[np.ndarray] = []
    rows: list[list[float]] = []
    width = None
    with _open_cloud(path, max_bytes) as f:
        for line_no, raw in enumerate(f, start=1):
            raw = raw.removesuffix("\n").removesuffix("\r")  # an LF or CRLF line end
            if not raw.strip(_BLANKS):
                continue
            values = _parse_numbers(raw.split(","), path, line_no)
            if len(values) < 3:
                raise DataFormatError(path, f"{len(values)} column(s), need at least x,y,z", line_no)
            if width is not None and len(values) != width:
                raise DataFormatError(path, f"{len(values)} columns, earlier lines have {width}", line_no)
            width = len(values)
            rows.append(values)
            if len(rows) == CLOUD_CHUNK_ROWS:
                blocks.append(np.asarray(rows, dtype=np.float64))
                rows = []
    if rows:
        blocks.append(np.asarray(rows, dtype=np.float64))
    if not blocks:
        raise DataFormatError(path, "no points")
    return np.concatenate(blocks) if len(blocks) > 1 else blocks[0]


# --------------------------------------------------------------------------- the dataset


def _is_file(path: Path) -> bool:
    try:
        return path.is_file()
    except (OSError, ValueError):  # e.g. a name too long for the file system
        return False


def _sorted_files(folder: Path, prefix: str = "", suffix: str = "") -> list[Path]:
    try:
        children = list(folder.iterdir())
    except OSError as e:
        raise DataFormatError(folder, f"cannot list: {e.strerror or e}") from None
    return sorted(
        (p for p in children if p.name.startswith(prefix) and p.name.endswith(suffix) and _is_file(p)),
        key=lambda p: p.name,
    )


def _read_object(obj_dir: Path, strict: bool, skipped: list[dict], max_bytes: int | None):
    """One objNNN/ folder -> (clouds, pairs, demos)."""
    object_id = obj_dir.name

    manuals = _sorted_files(obj_dir, "manual_", ".yaml")
    if not manuals:
        raise DataFormatError(obj_dir, "no manual_*.yaml")
    steps = []  # (part_id, instruction, file, line); several manuals continue the step count
    for manual in manuals:
        steps += [(part, text, manual, line) for part, text, line in read_manual(manual, max_bytes)]

    prefix = f"pointcloud_{object_id}_"
    clouds = [
        PartCloud(object_id, p.name[len(prefix) :], read_point_cloud(p, max_bytes))
        for p in _sorted_files(obj_dir, prefix)
        if len(p.name) > len(prefix)
    ]
    cloud_parts = {c.part_id for c in clouds}
    for index, (part, _, manual, line) in enumerate(steps):
        if part not in cloud_parts:
            raise DataFormatError(manual, f"step {index}: no point-cloud file {prefix}{part}", line)

    pairs = [Pair(object_id, part, index, text) for index, (part, text, _, _) in enumerate(steps)]

    demos = []
    user_dir = obj_dir / "user_input"
    for yaml_file in _sorted_files(user_dir, suffix=".yaml") if user_dir.is_dir() else []:
        for entry in read_user_input(yaml_file, max_bytes):
            try:
                demos.append(_read_demo(entry, yaml_file, object_id, steps, max_bytes))
            except DataFormatError as e:
                if strict:
                    raise
                skipped.append({"file": e.path, "line": e.line, "reason": e.reason})
                warnings.warn(f"skipping demonstration: {e}", SkippedDemoWarning, stacklevel=2)
    return clouds, pairs, demos


def _read_demo(entry: dict, yaml_file: Path, object_id: str, steps: list, max_bytes: int | None) -> Demonstration:
    """One user_input entry -> Demonstration, matched to its manual step."""
    part, step, line = entry["part"], entry["step"], entry["line"]
    if step is None:
        step = next((i for i, s in enumerate(steps) if s[0] == part), None)
        if step is None:
            raise DataFormatError(yaml_file, f"part {_short(part)} has no manual step in {object_id}", line)
    elif not 0 <= step < len(steps):
        raise DataFormatError(yaml_file, f"step {step} is not in the manual ({len(steps)} steps)", line)
    elif steps[step][0] != part:
        reason = f"step {step} is part {_short(steps[step][0])}, not {_short(part)}"
        raise DataFormatError(yaml_file, reason, line)
    demo_file = yaml_file.parent / entry["uuid"]
    if not _is_file(demo_file):
        raise DataFormatError(yaml_file, f"demonstration file {demo_file.name!r} is missing", line)
    return Demonstration(
        uuid=entry["uuid"],
        object_id=object_id,
        part_id=part,
        step=step,
        waypoints=parse_demonstration(demo_file, max_bytes),
        user=entry["user"],
        family=entry["family"],
        source_file=str(demo_file),
    )


def read_raw_dataset(root: str | Path, *, strict: bool, max_file_bytes: int | None = None) -> RawDataset:
    """Read a whole raw dataset folder (layout in the module docstring).

    Objects are read in sorted folder order; pairs are the manual steps in order (``step`` =
    index in the object's manual, several manual files read in name order continue the
    count); a demonstration goes to its entry's ``step`` if given, else to the first step
    with its part. ``Pair.family`` is its demonstrations' ``family`` where they name exactly
    one, else None. Malformed demonstrations are skipped and listed in ``skipped`` (or, with
    ``strict``, the first raises); everything else malformed raises ``DataFormatError``.
    ``max_file_bytes`` (``data.max_file_bytes``; None: no limit): a larger file is refused,
    by its size, before it is read (a demonstration's is skipped like any malformed one).
    """
    root = Path(root)
    if not root.is_dir():
        raise DataFormatError(root, "not a folder")
    folds = read_folds(root / "folds.json", max_file_bytes) if _is_file(root / "folds.json") else None

    clouds, pairs, demos, skipped = [], [], [], []
    object_dirs = sorted(p for p in root.iterdir() if p.name.startswith("obj") and p.is_dir())
    for obj_dir in object_dirs:
        c, p, d = _read_object(obj_dir, strict, skipped, max_file_bytes)
        clouds += c
        pairs += p
        demos += d

    families: dict[tuple[str, int], set[str]] = {}
    for demo in demos:
        if demo.family is not None:
            families.setdefault((demo.object_id, demo.step), set()).add(demo.family)
    for pair in pairs:
        named = families.get((pair.object_id, pair.step), set())
        pair.family = next(iter(named)) if len(named) == 1 else None
    return RawDataset(clouds=clouds, pairs=pairs, demos=demos, folds=folds, skipped=skipped)
