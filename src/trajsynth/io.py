"""Stage files: written atomically, read back with errors that say which stage to rerun.

Writes go to a temporary name beside the target, renamed when complete, so a killed process
never leaves a half-written output under the final name. Reads of another stage's output
(:func:`reading` and the readers built on it) turn a missing file into a
:class:`MissingStageOutputError` and one that does not decode (truncated, overwritten by hand)
into a :class:`DamagedStageOutputError`: one line naming the file and the stage that writes it.

What a stage writes under its reports folder (metrics, tables, figures) is checked against the
sha256 its run record lists (:func:`recorded_digests`, :func:`check_recorded`): text carries no
checksum of its own, so a digit changed in ``headline.csv`` would otherwise read as a number.
"""

from __future__ import annotations

import functools
import glob
import hashlib
import json
import os
import pickle
import re
import shutil
import struct
import tempfile
import zipfile
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from .errors import DamagedStageOutputError, MissingStageOutputError, why
from .paths import PIPELINES

# Every target :func:`atomic_path` put in place in this process, in order: a stage's run record
# lists the sha256 of those it wrote under its reports folder (:func:`recorded_digests`).
WRITTEN: list[Path] = []


@contextmanager
def atomic_path(target: str | Path) -> Iterator[Path]:
    """Yield a temporary path in the target's folder; rename it onto ``target`` on success.

    Works for files and folders. On an exception the temporary is removed and the
    target is left as it was.
    """
    target = Path(target)
    target.parent.mkdir(parents=True, exist_ok=True)
    remove_stale_temporaries(target)
    fd, tmp_name = tempfile.mkstemp(prefix=f".{target.name}.", suffix=".tmp", dir=target.parent)
    os.close(fd)
    tmp = Path(tmp_name)
    tmp.unlink()  # callers create a file or a folder under this name
    try:
        yield tmp
        if target.is_dir() and not target.is_symlink():
            # os.replace cannot replace a non-empty folder: move the old one aside first.
            old = target.with_name(f".{target.name}.old")
            shutil.rmtree(old, ignore_errors=True)
            os.replace(target, old)
            os.replace(tmp, target)
            shutil.rmtree(old, ignore_errors=True)
        else:
            os.replace(tmp, target)
        WRITTEN.append(target.absolute())
    except BaseException:
        if tmp.is_dir():
            shutil.rmtree(tmp, ignore_errors=True)
        elif tmp.exists():
            tmp.unlink()
        raise


def remove_stale_temporaries(target: Path, scratch: Sequence[str] = ()) -> None:
    """Remove what a killed writer of ``target`` left (its temporaries are dot-names beside it:
    ``.<name>.*.tmp``, and ``.<name>.<kind>.*`` for each kind in ``scratch``). One stage writes a
    given target at a time, so none of these is still being written."""
    name = glob_escape(target.name)
    patterns = [f".{name}.*.tmp", *(f".{name}.{kind}.*" for kind in scratch)]
    for stale in {p for pattern in patterns for p in target.parent.glob(pattern)}:
        if stale.is_dir() and not stale.is_symlink():
            shutil.rmtree(stale, ignore_errors=True)
        else:
            stale.unlink(missing_ok=True)


def glob_escape(name: str) -> str:
    return glob.escape(name)


def write_json(target: str | Path, obj: Any) -> None:
    """Write ``obj`` as indented JSON, atomically."""
    with atomic_path(target) as tmp:
        tmp.write_text(json.dumps(obj, indent=2, sort_keys=True, default=_json_default) + "\n")


# The key of a JSON object's own checksum (:func:`sealed`): a digit changed in a file that a later
# stage reads its numbers from (normalisation statistics, a vocabulary) is refused, not used.
SEAL_KEY = "sha256"


def json_digest(obj: Any) -> str:
    """sha256 of ``obj`` as canonical JSON (sorted keys, no spaces): the same before writing and
    after reading back, whatever the file's indentation."""
    text = json.dumps(obj, sort_keys=True, separators=(",", ":"), default=_json_default)
    return hashlib.sha256(text.encode()).hexdigest()


def sealed(obj: dict) -> dict:
    """``obj`` with its :func:`json_digest` under :data:`SEAL_KEY`, to write as JSON."""
    return {**obj, SEAL_KEY: json_digest(obj)}


def unsealed(obj: Any) -> dict:
    """``obj`` (read from a JSON file :func:`sealed` wrote) without its seal; ValueError where the
    rest no longer has that digest. A file without a seal (written before it) is taken as it is,
    unless a digest sits under another key: the seal's own name damaged."""
    if not isinstance(obj, dict):
        raise ValueError(f"a {type(obj).__name__}, not an object")
    body = {k: v for k, v in obj.items() if k != SEAL_KEY}
    if SEAL_KEY not in obj:
        renamed = [k for k, v in obj.items() if isinstance(v, str) and re.fullmatch("[0-9a-f]{64}", v)]
        if renamed:
            raise ValueError(f"a digest under key {renamed[0]!r}, none under {SEAL_KEY!r}")
        return body
    if obj[SEAL_KEY] != json_digest(body):
        raise ValueError(f"content does not match its {SEAL_KEY} (changed since it was written)")
    return body


# A folder output's own checksums (:func:`write_manifest`): the sha256 of every file in it, written
# last by the stage that writes the folder. Text files and .npy arrays carry no checksum of their
# own, so a digit changed in a demonstration file or a fold's scores.csv still reads as a number.
MANIFEST = "manifest.json"


def file_digests(folder: str | Path) -> dict[str, str]:
    """``relative/path`` -> sha256 of every file under ``folder`` but its manifest (links not followed)."""
    folder = Path(folder)
    out = {}
    for dirpath, dirnames, filenames in os.walk(folder):
        dirnames.sort()
        for name in sorted(filenames):
            path = Path(dirpath) / name
            rel = path.relative_to(folder).as_posix()
            if rel != MANIFEST:
                out[rel] = sha256_file(path) if not path.is_symlink() else "link"
    return out


def write_manifest(folder: str | Path) -> None:
    """Record :func:`file_digests` of ``folder`` in its :data:`MANIFEST` (sealed), atomically."""
    write_json(Path(folder) / MANIFEST, sealed({"files": file_digests(folder)}))


def check_manifest(folder: str | Path, stage: str | None) -> None:
    """Refuse, in one line naming the file and the stage to rerun, a file of ``folder`` that is
    not what its writer recorded in the manifest: changed, added or removed since. A folder with
    no manifest (written before there was one, or a user's own) is taken as it is."""
    folder = Path(folder)
    if not (folder / MANIFEST).exists():
        return
    recorded = read_json(folder / MANIFEST, stage, keys=("files",), seal=True)["files"]
    found = file_digests(folder)
    for rel in sorted(set(recorded) | set(found)):
        if recorded.get(rel) == found.get(rel):
            continue
        what = (
            "missing"
            if rel not in found
            else "not written by its stage"
            if rel not in recorded
            else "changed since its stage wrote it"
        )
        (shown, rerun) = describe_output(folder / rel, stage)
        reason = f"{what}: its sha256 is not the one {MANIFEST} records"
        raise DamagedStageOutputError(f"{shown} is damaged ({reason}): rerun {rerun}", reason)


# A stage's run record (``<reports>/runs/<stage>.json``, tracking/provenance.py) lists, under
# RECORD_OUTPUTS, the sha256 of every file the run put in place under its reports folder.
RUNS_FOLDER = "runs"
RECORD_OUTPUTS = "outputs"


def sha256_file(path: Path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for chunk in iter(lambda: fh.read(1 << 20), b""):
            h.update(chunk)
    return h.hexdigest()


def recorded_digests(reports: str | Path, since: int = 0) -> dict[str, str]:
    """``relative/path`` -> sha256 of every file under ``reports`` that :func:`atomic_path` put in
    place (a folder: each file in it) since :data:`WRITTEN` held ``since`` entries; run records
    (sealed themselves) and files that are gone again are left out."""
    reports = Path(reports).absolute()
    out = {}
    for target in WRITTEN[since:]:
        if not target.is_relative_to(reports) or not target.exists():
            continue
        files = [target] if target.is_file() else sorted(p for p in target.rglob("*") if p.is_file())
        for f in files:
            rel = f.relative_to(reports).as_posix()
            if not rel.startswith(f"{RUNS_FOLDER}/") and not f.is_symlink():
                out[rel] = sha256_file(f)
    return out


def check_recorded(path: str | Path) -> None:
    """Refuse, in one line naming the file and the stage to rerun, a file that a run record in the
    nearest ``runs`` folder above it lists with another sha256 (changed since its stage wrote it).
    A file no record lists (a user's own, or written before records listed files) is taken as it is."""
    path = Path(path).absolute()
    base = next((b for b in path.parents if (b / RUNS_FOLDER).is_dir()), None)
    if base is None or path.parent == base / RUNS_FOLDER or not path.is_file():
        return
    rel = path.relative_to(base).as_posix()
    for record in sorted((base / RUNS_FOLDER).glob("*.json")):
        outputs = _recorded_outputs(str(record), record.read_bytes())
        if rel in outputs:
            if outputs[rel] != sha256_file(path):
                shown, rerun = describe_output(path, record.stem)
                reason = f"changed since its stage wrote it: its sha256 is not the one {record.name} records"
                raise DamagedStageOutputError(f"{shown} is damaged ({reason}): rerun {rerun}", reason)
            return


@functools.lru_cache(maxsize=256)
def _recorded_outputs(record: str, content: bytes) -> dict[str, str]:
    """The outputs the run record at ``record`` lists, its seal verified once per content (a
    stage that reads many files checks each against the same few records)."""
    outputs = read_json(record, Path(record).stem, seal=True).get(RECORD_OUTPUTS)
    return dict(outputs) if isinstance(outputs, dict) else {}


def write_text(target: str | Path, text: str) -> None:
    with atomic_path(target) as tmp:
        tmp.write_text(text)


def _json_default(o: Any) -> Any:
    if isinstance(o, np.generic):
        return o.item()
    if isinstance(o, np.ndarray):
        return o.tolist()
    if isinstance(o, Path):
        return str(o)
    raise TypeError(f"not JSON serialisable: {type(o).__name__}")


# --------------------------------------------------------------------------- reading back

# What a damaged file raises while it is decoded: numpy's npz reader (BadZipFile, EOFError,
# ValueError), pickle, json and pandas/pyarrow (ValueError subclasses), a missing entry (KeyError).
DECODE_ERRORS = (zipfile.BadZipFile, EOFError, ValueError, KeyError, pickle.UnpicklingError)
# zipfile's own, on a damaged directory or header: a short read of a field (struct.error), an offset
# or size past the file (OSError, OverflowError), a method it does not know (NotImplementedError).
ZIP_ERRORS = (struct.error, OSError, OverflowError, NotImplementedError)
# The column list a parquet file was written with (:func:`write_parquet`), kept in the frame's
# ``attrs``: pandas stores those in the file and a hand-made copy (read, drop a column, write)
# carries them over, so a column dropped or added since no longer matches them.
COLUMNS_ATTR = "trajsynth_columns"
# What building a model from a loaded file raises when the file holds another model's config
# (TypeError: an unknown or missing field) or weights (RuntimeError: load_state_dict's mismatch).
MODEL_MISMATCH = (TypeError, RuntimeError, AttributeError)


@contextmanager
def reading(path: str | Path, stage: str | None, also: tuple[type[Exception], ...] = ()) -> Iterator[Path]:
    """Around the code that decodes ``path``, an output of ``stage``: a missing file, or a
    :data:`DECODE_ERRORS` (or ``also``) error raised in the block, becomes a one-line project error
    naming the file and the stage to rerun: the stage whose ``outs`` in the project's dvc.yaml files
    hold the file (the real pipeline's, or `package` for a bundle), else ``stage``."""
    path = Path(path)
    if not path.exists():
        shown, rerun = describe_output(path, stage)
        raise MissingStageOutputError(f"{shown} is missing: run {rerun}")
    check_recorded(path)
    try:
        yield path
    except DamagedStageOutputError:  # a ValueError too, from a reader nested in the block: it named its file
        raise
    except (*DECODE_ERRORS, *also) as e:
        (shown, rerun), reason = describe_output(path, stage), why(e)
        raise DamagedStageOutputError(f"{shown} is damaged ({reason}): rerun {rerun}", reason) from e


def read_json(path: str | Path, stage: str | None = None, keys: Sequence[str] = (), seal: bool = False) -> Any:
    """The JSON value of ``path``; with ``keys``, an object holding each of them (a missing one is
    damage); with ``seal``, an object :func:`sealed` wrote, its seal checked and removed."""
    with reading(path, stage) as p:
        value = json.loads(p.read_text())
        if seal:
            value = unsealed(value)
        missing = [k for k in keys if not isinstance(value, dict) or k not in value]
        if missing:
            raise ValueError(f"no key {', '.join(missing)}")
        return value


def read_bytes(path: str | Path, stage: str | None = None) -> bytes:
    """The bytes of ``path`` (a figure, a text), checked against its run record (:func:`check_recorded`)."""
    with reading(path, stage) as p:
        return p.read_bytes()


def read_csv(path: str | Path, stage: str | None = None, **kw):
    import pandas as pd  # lazy, as torch in load_torch

    with reading(path, stage) as p:
        return pd.read_csv(p, **kw)


def write_parquet(table, path: str | Path, **kw) -> None:
    """``table`` (a DataFrame) as parquet at ``path`` (a temporary of :func:`atomic_path`), with a
    CRC-32 of every page, which :func:`read_parquet` verifies (parquet's own is off by default),
    and its column list in :data:`COLUMNS_ATTR`; ``kw`` go to ``DataFrame.to_parquet``."""
    table = table.copy(deep=False)
    table.attrs = {**table.attrs, COLUMNS_ATTR: [str(c) for c in table.columns]}
    table.to_parquet(path, index=False, write_page_checksum=True, **kw)


def read_parquet(path: str | Path, stage: str | None = None, columns: Sequence[str] = ()):
    """The table of ``path``, its page checksums verified (where it has them) and its columns those
    it was written with (:data:`COLUMNS_ATTR`, where it has them) and at least ``columns``."""
    import pandas as pd  # lazy, as torch in load_torch
    import pyarrow as pa  # lazy: with pandas

    # pyarrow's errors are not all ValueErrors: ArrowIOError is an OSError, others only ArrowException
    with reading(path, stage, also=(pa.ArrowException, OSError)) as p:
        table = pd.read_parquet(p, page_checksum_verification=True)
        written = table.attrs.pop(COLUMNS_ATTR, None)
        if written is not None and list(written) != [str(c) for c in table.columns]:
            gone, added = sorted(set(written) - set(table.columns)), sorted(set(table.columns) - set(written))
            raise ValueError(f"columns differ from those written (missing {gone or 'none'}, added {added or 'none'})")
        missing = [c for c in columns if c not in table.columns]
        if missing:
            raise ValueError(f"no column {', '.join(missing)}")
        return table


def load_arrays(path: str | Path, keys: Sequence[str], stage: str | None = None) -> dict:
    """The arrays ``keys`` of an npz file, read in full; a missing one is damage too, and so is a
    NaN or infinity in a float array (no stage writes one: they stand for damage or a diverged
    model). numpy checks each entry's CRC-32 as it reads it to its end."""
    with reading(path, stage, also=ZIP_ERRORS) as p, np.load(p, allow_pickle=False) as z:
        missing = [k for k in keys if k not in z.files]
        if missing:
            raise ValueError(f"no array {', '.join(missing)}")
        arrays = {k: z[k] for k in keys}
        check_finite_arrays(arrays)
        return arrays


def check_finite_arrays(arrays: dict[str, np.ndarray]) -> None:
    """ValueError naming the first float array of ``arrays`` that holds a NaN or an infinity."""
    for k, a in arrays.items():
        if a.dtype.kind in "fc" and not np.isfinite(a).all():
            raise ValueError(f"array {k} holds NaN or inf")


def check_zip(path: Path) -> None:
    """Read every entry of the zip ``torch.save`` writes to its end, which makes zipfile verify its
    CRC-32: torch's reader skips that check, so flipped bytes inside a tensor would load as other
    weights. torch stores its entries uncompressed; a compressed one, or entries larger than the
    file, is not its file (and would make this read decompress more than the file holds)."""
    with zipfile.ZipFile(path) as zf:
        entries = zf.infolist()
        packed = [i.filename for i in entries if i.compress_type != zipfile.ZIP_STORED]
        if packed:
            raise ValueError(f"entry {packed[0]} is compressed, which torch.save never does")
        if sum(i.file_size for i in entries) > path.stat().st_size:
            raise ValueError("its entries are larger than the file")
        bad = zf.testzip()
    if bad is not None:
        raise zipfile.BadZipFile(f"bad CRC-32 of entry {bad}")


def save_torch(obj: Any, target: str | Path) -> None:
    """``torch.save(obj)`` to ``target``, atomically. Saved through an open file, so the zip's inner
    folder is torch's fixed ``archive`` rather than the file's name (here :func:`atomic_path`'s random
    temporary): the same weights give the same bytes, and a rerun leaves a model's DVC hash as it was."""
    import torch  # lazy: every stage imports this module at start-up, before its config is checked

    with atomic_path(target) as tmp, open(tmp, "wb") as f:
        torch.save(obj, f)


def load_torch(path: str | Path, keys: Sequence[str] = (), stage: str | None = None) -> Any:
    """``torch.load(path, weights_only=True)`` after :func:`check_zip`; with ``keys``, a dict
    holding each of them."""
    import torch  # lazy: every stage imports this module at start-up, before its config is checked

    # torch's zip reader reports a damaged file as a RuntimeError, its legacy reader a file of a
    # few bytes as a struct.error
    with reading(path, stage, also=(RuntimeError, *ZIP_ERRORS)) as p:
        check_zip(p)
        blob = torch.load(p, weights_only=True)
        missing = [k for k in keys if not isinstance(blob, dict) or k not in blob]
        if missing:
            raise ValueError(f"no entry {', '.join(missing)}")
        bad = next((name for name, t in _tensors(blob) if t.is_floating_point() and not _finite(t)), None)
        if bad is not None:  # no stage saves one: a diverged model is refused before it is written
            raise ValueError(f"tensor {bad} holds NaN or inf")
        return blob


def _finite(t) -> bool:
    """Whether a float tensor holds no NaN or inf. numpy's check, where the dtype allows: torch's
    starts its thread pool for each tensor, many times slower on a busy machine."""
    try:
        values = t.detach().cpu().numpy()
    except TypeError:  # a dtype numpy lacks (bfloat16)
        return bool(t.isfinite().all())
    return bool(np.isfinite(values).all())


def _tensors(blob: Any, prefix: str = "") -> Iterator[tuple[str, Any]]:
    """(dotted name, tensor) of every tensor in a loaded torch file's nested dicts and lists."""
    if isinstance(blob, dict):
        for k, v in blob.items():
            yield from _tensors(v, f"{prefix}{k}.")
    elif isinstance(blob, (list, tuple)):
        for i, v in enumerate(blob):
            yield from _tensors(v, f"{prefix}{i}.")
    elif hasattr(blob, "is_floating_point"):
        yield prefix.rstrip("."), blob


def writer_of(path: str | Path) -> tuple[Path, str, str] | None:
    """(project root, pipeline file, stage) of the DVC stage whose ``outs`` hold ``path``; the
    project is the nearest folder above ``path`` with a dvc.yaml."""
    path = Path(path).resolve()
    root = next((d for d in path.parents if (d / "dvc.yaml").is_file()), None)
    if root is None:
        return None
    for pipeline in PIPELINES:
        f = root / pipeline
        if not f.is_file():
            continue
        for stage, entry in ((yaml.safe_load(f.read_text()) or {}).get("stages") or {}).items():
            base = (f.parent / entry.get("wdir", ".")).resolve()
            for out in (*entry.get("outs", []), *entry.get("metrics", []), *entry.get("plots", [])):
                target = base / (next(iter(out)) if isinstance(out, dict) else str(out))
                if path == target or target in path.parents:
                    return root, pipeline, stage
    return None


def describe_output(path: Path, stage: str | None) -> tuple[str, str]:
    """(``path`` as `dvc repro` shows it: relative to its project, the stage to rerun)."""
    found = writer_of(path)
    if found is None:
        return str(path), (f"the {stage} stage (dvc repro {stage})" if stage else "the stage that writes it")
    root, pipeline, stage = found
    target = stage if pipeline == PIPELINES[0] else f"{pipeline}:{stage}"
    return str(path.resolve().relative_to(root)), f"the {stage} stage (dvc repro {target})"
