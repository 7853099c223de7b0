"""Stage dtw_matrix: the DTW-MT distance between every two demonstrations, the loss that
train_encoder's hinge is augmented with and the measure export_contexts and crossval find each
pair's expert by. It is a stage of its own (not a file train_encoder keeps between runs) so
that DVC recomputes it only when the demonstrations change and restores it from its run-cache.

The file holds a hash of the demonstrations it was computed from, so a reader given other
demonstrations refuses it instead of using distances between other trajectories.
"""

from __future__ import annotations

import hashlib
import time
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from ..config.schema import Config
from ..data.processed import ProcessedDataset, save_npz
from ..errors import DamagedStageOutputError
from ..io import atomic_path, describe_output, load_arrays
from ..metrics import dtw_mt_matrix

if TYPE_CHECKING:
    from ..stage import StageRunContext

DTW_FILE = "dtw_mt.npz"


def demonstrations_key(traj15: np.ndarray) -> str:
    return hashlib.sha256(np.ascontiguousarray(traj15, dtype=np.float64).tobytes()).hexdigest()


def run_dtw_matrix(c: Config, run: StageRunContext) -> dict:
    """The (D, D) DTW-MT matrix of the processed 15-waypoint demonstrations, written to
    ``<paths.dtw>/dtw_mt.npz``; its size and the seconds it took, recorded in the stage's run."""
    start = time.perf_counter()
    traj15 = ProcessedDataset.load(c.paths.processed).traj15
    dtw = dtw_mt_matrix(list(traj15))
    with atomic_path(Path(c.paths.dtw) / DTW_FILE) as tmp:
        save_npz(tmp, {"dtw": dtw, "key": np.array(demonstrations_key(traj15))})
    summary = {"n_demos": len(dtw), "seconds": time.perf_counter() - start}
    run.log_metrics(summary)
    return summary


def load_dtw_matrix(path: Path, traj15: np.ndarray) -> np.ndarray:
    """The matrix at ``path``, checked to be of the demonstrations ``traj15``. Missing, damaged or
    stale, it stops the stage with one line naming the file and the stage to rerun."""
    arrays = load_arrays(path, ["dtw", "key"], stage="dtw_matrix")
    if str(arrays["key"].item()) != demonstrations_key(traj15):
        shown, rerun = describe_output(Path(path), "dtw_matrix")
        raise DamagedStageOutputError(
            f"{shown} is of other demonstrations than the processed data's: run {rerun}", reason="stale"
        )
    return arrays["dtw"]
