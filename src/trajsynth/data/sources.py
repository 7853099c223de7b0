"""The three data sources behind one interface: acquire raw data, then process it.

- ``synthetic``: a seeded Robobarista-like dataset, written in the raw layout;
- ``robobarista``: the raw dataset, downloaded (sha256 checked, extracted safely) or copied;
- ``dme_npy``: the real export of a public DME reproduction, checksums verified: the local
  copy at ``data.path`` where that folder exists, else downloaded from its public repository
  at a pinned commit.
"""

from __future__ import annotations

import logging
import re
import time
import urllib.parse
from dataclasses import asdict
from pathlib import Path
from typing import TYPE_CHECKING

from ..config.schema import DataConfig, PreprocessConfig
from ..errors import ConfigError, DownloadError
from ..io import MANIFEST, check_manifest, write_manifest

if TYPE_CHECKING:  # heavy imports stay out of a stage's start-up, so config errors come fast
    from .preprocess import PreprocessSettings
    from .processed import ProcessedDataset
    from .records import RawDataset

log = logging.getLogger(__name__)
DME_REPO = re.compile(r"[A-Za-z0-9_.-]+/[A-Za-z0-9_.-]+")
HEX40 = re.compile(r"[0-9a-fA-F]{40}")
HEX64 = re.compile(r"[0-9a-fA-F]{64}")


def check_source(data: DataConfig) -> None:
    """Refuse, before any work, a data path that is not there, or dme_npy download settings
    that cannot work (checked without a network call)."""
    if data.source == "robobarista" and data.path and not Path(data.path).exists():
        raise ConfigError("data.path", f"{data.path} does not exist; allowed: a raw-layout folder or an archive")
    if data.source == "dme_npy":
        if data.path and Path(data.path).exists() and not Path(data.path).is_dir():
            raise ConfigError(
                "data.path",
                f"{data.path} is not a folder; allowed: the folder of the DME export, or null to download it",
            )
        if dme_downloads(data):
            _check_dme_download(data)


def dme_downloads(data: DataConfig) -> bool:
    """Whether ``data=dme_npy`` downloads: no local copy configured, or its folder is not there."""
    return data.source == "dme_npy" and not (data.path and Path(data.path).exists())


def _check_dme_download(data: DataConfig) -> None:
    """The download settings, checked without any network call."""
    from .dme_npy import DME_FILES  # numpy: only when a download is due

    if not (data.dme_repo and DME_REPO.fullmatch(data.dme_repo)):
        raise ConfigError("data.dme_repo", f"got {data.dme_repo!r}; allowed: a GitHub repository, owner/name")
    if not (data.dme_commit and HEX40.fullmatch(data.dme_commit)):
        raise ConfigError("data.dme_commit", f"got {data.dme_commit!r}; allowed: a full commit hash, 40 hex digits")
    scheme = urllib.parse.urlsplit(data.dme_base_url or "").scheme.lower()
    if scheme not in ("http", "https", "file"):
        raise ConfigError("data.dme_base_url", f"got {data.dme_base_url!r}; allowed: an http(s) or file URL")
    for name in DME_FILES.values():
        digest = (data.file_sha256 or {}).get(name)
        if not (digest and HEX64.fullmatch(str(digest))):
            raise ConfigError(
                f"data.file_sha256.{name}",
                f"got {digest!r}; allowed: the file's sha256, 64 hex digits (a download is always checked)",
            )


def acquire(data: DataConfig, seed: int, dest: str | Path, progress: bool = True) -> dict:
    """Write the raw data of ``data.source`` to ``dest`` (atomically); returns a summary."""
    check_source(data)
    start = time.perf_counter()
    dest = Path(dest)
    if data.source == "synthetic":
        # lazy: each source loads only its own readers (see TYPE_CHECKING above)
        from .raw_writer import write_raw_dataset
        from .synthetic import generate_synthetic

        raw = generate_synthetic(**asdict(data.synthetic), seed=seed)
        write_raw_dataset(raw, dest)
        summary = {"n_pairs": len(raw.pairs), "n_demos": len(raw.demos), "n_objects": len(raw.clouds)}
    elif data.source == "robobarista":
        # lazy: each source loads only its own readers (see TYPE_CHECKING above)
        from .download import prepare_robobarista

        prepare_robobarista(
            url=data.url,
            sha256=data.sha256,
            path=data.path,
            dest_dir=dest,
            max_bytes=data.max_extract_bytes,
            max_members=data.max_members,
        )
        summary = {}
    elif dme_downloads(data):
        # lazy: each source loads only its own readers (see TYPE_CHECKING above)
        from .dme_npy import dme_urls, download_dme_npy

        urls = dme_urls(data.dme_base_url, data.dme_repo, data.dme_commit, data.dme_dir)
        where = f"{data.dme_repo} at {data.dme_commit[:12]}"
        why = f"data.path {data.path} does not exist" if data.path else "data.path is null"
        log.warning("%s: downloading the DME export from %s", why, where)
        try:
            download_dme_npy(dest, urls, dict(data.file_sha256), progress=progress)
        except DownloadError as e:
            raise DownloadError(f"{e} ({why}: the export is fetched from {where})") from e
        summary = {"downloaded": 1}
    else:
        # lazy: each source loads only its own readers (see TYPE_CHECKING above)
        from .dme_npy import import_dme_npy

        checksums = {"sha256": dict(data.file_sha256)} if data.file_sha256 else {}
        import_dme_npy(data.path, dest, **checksums)
        summary = {"downloaded": 0}
    if data.path is not None and Path(data.path).resolve() == dest.resolve():
        (dest / MANIFEST).unlink(missing_ok=True)  # the user's own folder: nothing this stage can vouch for
    else:
        write_manifest(dest)  # preprocess refuses a raw file changed since (text and .npy have no checksum)
    summary["seconds"] = time.perf_counter() - start
    return summary


def settings(p: PreprocessConfig, data: DataConfig, seed: int) -> PreprocessSettings:
    # lazy: each source loads only its own readers (see TYPE_CHECKING above)
    from .preprocess import PreprocessSettings

    return PreprocessSettings(
        grid_cells=p.grid_cells,
        voxel_sizes=tuple(p.voxel_sizes),
        interp_step_m=p.interp_step_m,
        interp_step_deg=p.interp_step_deg,
        encoder_waypoints=p.encoder_waypoints,
        decoder_waypoints=p.decoder_waypoints,
        test_fraction=data.test_fraction,
        seed=seed,
    )


def process(data: DataConfig, raw_dir: str | Path, s: PreprocessSettings) -> ProcessedDataset:
    """Read what :func:`acquire` wrote (checked against its manifest) and build the processed dataset."""
    # lazy: each source loads only its own readers (see TYPE_CHECKING above)
    from .preprocess import preprocess_dme, preprocess_raw

    if data.source == "dme_npy":
        # lazy: each source loads only its own readers (see TYPE_CHECKING above)
        from .dme_npy import load_dme_npy

        check_manifest(raw_dir, "download")  # .npy arrays have no checksum of their own
        return preprocess_dme(load_dme_npy(raw_dir), s)
    return preprocess_raw(read_raw(raw_dir, strict=data.strict, max_file_bytes=data.max_file_bytes), s, data.source)


def read_raw(raw_dir: str | Path, *, strict: bool, max_file_bytes: int | None) -> RawDataset:
    """The raw dataset in ``raw_dir`` (the Robobarista layout), its files checked against the
    manifest the download stage wrote."""
    # lazy: each source loads only its own readers (see TYPE_CHECKING above)
    from .raw_reader import read_raw_dataset

    check_manifest(raw_dir, "download")
    return read_raw_dataset(raw_dir, strict=strict, max_file_bytes=max_file_bytes)
