"""The Hydra job this process runs, read once: a single run or one job of a multirun, its
command-line overrides and its folders. Outside Hydra (a library call, a test) there is none."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from hydra.core.hydra_config import HydraConfig
from hydra.types import RunMode


@dataclass(frozen=True)
class HydraJob:
    multirun: bool  # one job of a sweep (``-m``)
    overrides: tuple[str, ...]  # the command line's task overrides (``experiment=real_data``, ``dropout=0.2``)
    override_dirname: str  # the overrides as one name (``dropout=0.2``): a sweep job's run name
    output_dir: Path  # the job's own folder
    sweep_dir: Path | None  # a multirun's folder (its parent run id lives there); None for a single run


def hydra_job() -> HydraJob | None:
    if not HydraConfig.initialized():
        return None
    hc = HydraConfig.get()
    multirun = hc.mode == RunMode.MULTIRUN
    return HydraJob(
        multirun=multirun,
        overrides=tuple(hc.overrides.task),
        override_dirname=hc.job.override_dirname or "",
        output_dir=Path(hc.runtime.output_dir),
        sweep_dir=Path(hc.sweep.dir) if multirun else None,
    )


def sweep_job() -> HydraJob | None:
    """This process's Hydra job where it is one job of a sweep (``-m``), else None."""
    job = hydra_job()
    return job if job is not None and job.multirun else None
