"""The three data sources behind one interface: acquire raw data, then process it.

- ``synthetic``: a seeded Robobarista-like dataset, written in the raw layout;
- ``robobarista``: the raw dataset, downloaded (sha256 checked, extracted safely) or copied;
- ``dme_npy``: the real export of a public DME reproduction, checksums verified.
"""

from __future__ import annotations

import time
from dataclasses import asdict
from pathlib import Path

from typing import TYPE_CHECKING

from ..config.schema import DataConfig, PreprocessConfig
from ..errors import ConfigError

if TYPE_CHECKING:  # heavy imports stay out of a stage's start-up, so config errors come fast
    from .preprocess import PreprocessSettings
    from .processed import ProcessedDataset


def check_source(data: DataConfig) -> None:
    """Refuse, before any work, a data path that is not there."""
    if data.source == "robobarista" and data.path and not Path(data.path).exists():
        raise ConfigError("data.path", f"{data.path} does not exist; allowed: a raw-layout folder or an archive")
    if data.source == "dme_npy" and not Path(data.path).is_dir():
        raise ConfigError("data.path", f"{data.path} is not a folder; allowed: the folder of the DME export")


def acquire(data: DataConfig, seed: int, dest: str | Path) -> dict:
    """Write the raw data of ``data.source`` to ``dest`` (atomically); returns a summary."""
    check_source(data)
    start = time.perf_counter()
    dest = Path(dest)
    if data.source == "synthetic":
        from .raw_writer import write_raw_dataset
        from .synthetic import generate_synthetic

        raw = generate_synthetic(**asdict(data.synthetic), seed=seed)
        write_raw_dataset(raw, dest)
        summary = {"n_pairs": len(raw.pairs), "n_demos": len(raw.demos), "n_objects": len(raw.clouds)}
    elif data.source == "robobarista":
        from .download import prepare_robobarista

        prepare_robobarista(url=data.url, sha256=data.sha256, path=data.path, dest_dir=dest)
        summary = {}
    else:
        from .dme_npy import import_dme_npy

        checksums = {"sha256": dict(data.file_sha256)} if data.file_sha256 else {}
        import_dme_npy(data.path, dest, **checksums)
        summary = {}
    summary["seconds"] = time.perf_counter() - start
    return summary


def settings(p: PreprocessConfig, data: DataConfig, seed: int) -> "PreprocessSettings":
    from .preprocess import PreprocessSettings

    return PreprocessSettings(grid_cells=p.grid_cells, voxel_sizes=tuple(p.voxel_sizes),
                              interp_step_m=p.interp_step_m, interp_step_deg=p.interp_step_deg,
                              encoder_waypoints=p.encoder_waypoints, decoder_waypoints=p.decoder_waypoints,
                              test_fraction=data.test_fraction, seed=seed)


def process(data: DataConfig, raw_dir: str | Path, s: "PreprocessSettings") -> "ProcessedDataset":
    """Read what :func:`acquire` wrote and build the processed dataset."""
    from .preprocess import preprocess_dme, preprocess_raw

    if data.source == "dme_npy":
        from .dme_npy import load_dme_npy

        return preprocess_dme(load_dme_npy(raw_dir), s)
    from .raw_reader import read_raw_dataset

    return preprocess_raw(read_raw_dataset(raw_dir, strict=data.strict), s, data.source)
