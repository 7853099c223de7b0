"""Stage files: written atomically, read back with errors that say which stage to rerun.

Writes go to a temporary name beside the target, renamed when complete, so a killed process
never leaves a half-written output under the final name. Reads of another stage's output
(:func:`reading` and the readers built on it) turn a missing file into a
:class:`MissingStageOutputError` and one that does not decode (truncated, overwritten by hand)
into a :class:`DamagedStageOutputError`: one line naming the file and the stage that writes it.
"""

from __future__ import annotations

import glob
import json
import os
import pickle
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


@contextmanager
def atomic_path(target: str | Path) -> Iterator[Path]:
    """Yield a temporary path in the target's folder; rename it onto ``target`` on success.

    Works for files and folders. On an exception the temporary is removed and the
    target is left as it was.
    """
    target = Path(target)
    target.parent.mkdir(parents=True, exist_ok=True)
    _remove_stale_temporaries(target)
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
    except BaseException:
        if tmp.is_dir():
            shutil.rmtree(tmp, ignore_errors=True)
        elif tmp.exists():
            tmp.unlink()
        raise


def _remove_stale_temporaries(target: Path) -> None:
    """Remove what a killed writer of ``target`` left (its temporaries are dot-names beside it).
    One stage writes a given target at a time, so none of these is still being written."""
    for stale in target.parent.glob(f".{glob_escape(target.name)}.*.tmp"):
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
    try:
        yield path
    except DamagedStageOutputError:  # a ValueError too, from a reader nested in the block: it named its file
        raise
    except (*DECODE_ERRORS, *also) as e:
        (shown, rerun), reason = describe_output(path, stage), why(e)
        raise DamagedStageOutputError(f"{shown} is damaged ({reason}): rerun {rerun}", reason) from e


def read_json(path: str | Path, stage: str | None = None) -> Any:
    with reading(path, stage) as p:
        return json.loads(p.read_text())


def read_csv(path: str | Path, stage: str | None = None, **kw):
    import pandas as pd  # lazy, as torch in load_torch

    with reading(path, stage) as p:
        return pd.read_csv(p, **kw)


def read_parquet(path: str | Path, stage: str | None = None):
    import pandas as pd  # lazy, as torch in load_torch

    with reading(path, stage) as p:
        return pd.read_parquet(p)


def load_arrays(path: str | Path, keys: Sequence[str], stage: str | None = None) -> dict:
    """The arrays ``keys`` of an npz file, read in full; a missing one is damage too."""
    with reading(path, stage) as p, np.load(p, allow_pickle=False) as z:
        missing = [k for k in keys if k not in z.files]
        if missing:
            raise ValueError(f"no array {', '.join(missing)}")
        return {k: z[k] for k in keys}


def load_torch(path: str | Path, keys: Sequence[str] = (), stage: str | None = None) -> Any:
    """``torch.load(path, weights_only=True)``; with ``keys``, a dict holding each of them."""
    import torch  # lazy: every stage imports this module at start-up, before its config is checked

    # torch's zip reader reports a truncated file as a RuntimeError, its legacy reader a
    # file of a few bytes as a struct.error
    with reading(path, stage, also=(RuntimeError, struct.error)) as p:
        blob = torch.load(p, weights_only=True)
        missing = [k for k in keys if not isinstance(blob, dict) or k not in blob]
        if missing:
            raise ValueError(f"no entry {', '.join(missing)}")
        return blob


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
