"""Raw dataset (or the DME export) -> :class:`ProcessedDataset` plus a data card.

Thesis Sections 4-1 and 5-2: point-cloud grids, bag-of-words, trajectories resampled to 15
(encoder) and 25 (decoder) waypoints, decoder inputs as z-normalised offsets (statistics of
the training split only), splits by object so that no object is in both splits.
"""

from __future__ import annotations

from collections import Counter
from dataclasses import dataclass

import numpy as np
import pandas as pd

from ..progress import progress_bar
from .features import bag_of_words, build_vocabulary, occupancy_grids
from .offsets import to_offsets
from .processed import ProcessedDataset
from .records import GRIPPER, POSE, RawDataset
from .resample import resample
from .splits import split_groups


@dataclass
class PreprocessSettings:
    # The preprocess section of the params file, with data.test_fraction and the seed
    # (trajsynth.data.sources.settings builds it); no default here, so each value has one home.
    grid_cells: int
    voxel_sizes: tuple[float, ...]
    interp_step_m: float
    interp_step_deg: float
    encoder_waypoints: int
    decoder_waypoints: int
    test_fraction: float
    seed: int


def normalisation_stats(offsets: np.ndarray, train_idx: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Mean and std of the 7 offset features over the training demos' steps 1..T-1.

    Step 0 (zero translation, identity rotation) is a convention, not data, so it is left
    out. A feature that never varies gets std 1, which keeps it finite instead of dividing by 0.
    """
    steps = offsets[train_idx, 1:, POSE].reshape(-1, 7)
    mean, std = steps.mean(axis=0), steps.std(axis=0)
    return mean, np.where(std > 1e-8, std, 1.0)


def normalised_offsets(traj25: np.ndarray, mean: np.ndarray, std: np.ndarray) -> np.ndarray:
    """(D, T, 10) absolute trajectories -> the decoder's inputs: offsets, the 7 pose features
    normalised with ``mean`` and ``std`` (float32)."""
    inputs = to_offsets(traj25)  # (D, T, 10)
    inputs[..., POSE] = (inputs[..., POSE] - mean) / std
    return inputs.astype(np.float32)


def decoder_inputs(traj25: np.ndarray, train_idx: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    offsets = to_offsets(traj25)  # (D, T, 10)
    mean, std = normalisation_stats(offsets, train_idx)
    inputs = offsets.copy()
    inputs[..., POSE] = (offsets[..., POSE] - mean) / std
    return inputs.astype(np.float32), mean, std


def _resample_all(waypoint_lists, s: PreprocessSettings) -> tuple[np.ndarray, np.ndarray]:
    t15, t25 = [], []
    for wp in progress_bar(waypoint_lists, desc="resample", unit="demo", mininterval=1.0, show=None):
        t15.append(resample(wp, s.encoder_waypoints, s.interp_step_m, s.interp_step_deg))
        t25.append(resample(wp, s.decoder_waypoints, s.interp_step_m, s.interp_step_deg))
    return np.stack(t15), np.stack(t25)


def _finish(pairs: pd.DataFrame, demos: pd.DataFrame, pc_grid, bow, traj15, traj25, meta) -> ProcessedDataset:
    train_idx = np.flatnonzero(demos["split"].to_numpy() == "train")
    if len(train_idx) == 0:
        raise ValueError("preprocess: the training split is empty (too few objects or pairs?)")
    inputs, mean, std = decoder_inputs(traj25, train_idx)
    meta = {**meta, "norm_features": ["dtx", "dty", "dtz", "dqx", "dqy", "dqz", "dqw"]}
    return ProcessedDataset(
        pairs=pairs,
        demos=demos,
        pc_grid=pc_grid,
        bow=bow,
        traj15=traj15,
        traj25=traj25,
        dec_inputs=inputs,
        norm_mean=mean,
        norm_std=std,
        meta=meta,
    )


def preprocess_raw(raw: RawDataset, s: PreprocessSettings, source: str) -> ProcessedDataset:
    """Process a dataset in the raw Robobarista layout (synthetic or real)."""
    clouds = {(c.object_id, c.part_id): c.points for c in raw.clouds}
    pair_key = {(p.object_id, p.step): i for i, p in enumerate(raw.pairs)}
    pairs = pd.DataFrame(
        {
            "object_id": [p.object_id for p in raw.pairs],
            "part_id": [p.part_id for p in raw.pairs],
            "step": [p.step for p in raw.pairs],
            "instruction": [p.instruction for p in raw.pairs],
            "family": [p.family or "" for p in raw.pairs],
        }
    )
    pairs["split"] = split_groups(pairs["object_id"], s.test_fraction, s.seed, raw.folds)
    vocab = build_vocabulary(pairs["instruction"])
    bow = bag_of_words(list(pairs["instruction"]), vocab)
    empty = np.zeros((0, 3))
    pc_grid = np.stack(
        [occupancy_grids(clouds.get((p.object_id, p.part_id), empty), s.grid_cells, s.voxel_sizes) for p in raw.pairs]
    )
    pair_of_demo = [pair_key[(d.object_id, d.step)] for d in raw.demos]
    demos = pd.DataFrame(
        {
            "uuid": [d.uuid for d in raw.demos],
            "pair_id": pair_of_demo,
            "object_id": [d.object_id for d in raw.demos],
            "user": [d.user or "" for d in raw.demos],
            "family": [d.family or pairs["family"].iat[j] for d, j in zip(raw.demos, pair_of_demo)],
            "split": pairs["split"].to_numpy()[pair_of_demo] if len(pair_of_demo) else [],
            "n_raw": [len(d.waypoints) for d in raw.demos],
        }
    )
    traj15, traj25 = _resample_all([d.waypoints for d in raw.demos], s)
    meta = {
        "source": source,
        "vocabulary": vocab,
        "seed": s.seed,
        "skipped": raw.skipped,
        "pc_grid": f"{len(s.voxel_sizes)} occupancy grids of {s.grid_cells}^3 voxels, sizes {list(s.voxel_sizes)} m",
        "split_by": "fold of folds.json" if raw.folds else "object (GroupShuffleSplit)",
    }
    return _finish(pairs, demos, pc_grid, bow, traj15, traj25, meta)


def preprocess_dme(export, s: PreprocessSettings) -> ProcessedDataset:
    """Process the DME export: its 15-waypoint trajectories are resampled like raw ones, its grids and
    bags-of-words are its own (sizes taken from the data); objects are unknown, so the split
    groups by pair."""
    n_pairs = len(export.pair_pc)
    pairs = pd.DataFrame(
        {
            "object_id": [f"pair{j:03d}" for j in range(n_pairs)],  # no object ids were exported
            "part_id": "",
            "step": 0,
            "instruction": "",
            "family": "",
        }
    )
    pairs["split"] = split_groups(pairs["object_id"], s.test_fraction, s.seed)
    demo_pair = np.asarray(export.demo_pair)
    demos = pd.DataFrame(
        {
            "uuid": [f"row{i:04d}" for i in range(len(demo_pair))],
            "pair_id": demo_pair,
            "object_id": pairs["object_id"].to_numpy()[demo_pair],
            "user": "",
            "family": "",
            "split": pairs["split"].to_numpy()[demo_pair],
            "n_raw": -1,
        }
    )
    # The export's 15 waypoints repeat the first one where the sequence was short: resampled
    # along the arc length, those copies carry no length, so both resolutions are unpadded.
    traj15, traj25 = _resample_all(np.asarray(export.traj, dtype=float), s)
    meta = {
        "source": "dme_npy",
        "vocabulary": [],
        "seed": s.seed,
        "skipped": [],
        "pc_grid": "the export's own grid (10^3 blocks of a smeared 100^3 count grid)",
        "split_by": "pair (GroupShuffleSplit; the export has no object ids)",
    }
    return _finish(
        pairs,
        demos,
        np.asarray(export.pair_pc, np.float32),
        np.asarray(export.pair_lang, np.float32),
        traj15,
        traj25,
        meta,
    )


def data_card(ds: ProcessedDataset) -> dict:
    """Counts per split and family, the raw waypoint-count histogram, the skipped files, and the
    processed data's fingerprint (:meth:`ProcessedDataset.fingerprint`)."""
    d, p = ds.demos, ds.pairs
    grip = ds.traj25[..., GRIPPER].reshape(-1, 3).mean(axis=0)
    card = {
        "source": ds.meta.get("source"),
        "n_pairs": len(p),
        "n_demos": len(d),
        "n_objects": int(p["object_id"].nunique()),
        "n_users": int(d.loc[d["user"] != "", "user"].nunique()),
        "vocabulary_size": len(ds.meta.get("vocabulary", [])) or int(ds.bow.shape[1]),
        "pc_grid_size": int(ds.pc_grid.shape[1]),
        "n_skipped": len(ds.meta.get("skipped", [])),
        "skipped": ds.meta.get("skipped", []),
        "gripper_share_25": {"open": grip[0], "close": grip[1], "hold": grip[2]},
        "split": {
            s: {
                "pairs": int((p["split"] == s).sum()),
                "demos": int((d["split"] == s).sum()),
                "objects": int(p.loc[p["split"] == s, "object_id"].nunique()),
            }
            for s in ("train", "test")
        },
        "pairs_without_demos": int(len(set(range(len(p))) - set(d["pair_id"]))),
        "fingerprint": ds.fingerprint(),  # what a rerun elsewhere is checked against (docs/testing.md)
    }
    if (d["family"] != "").any():
        card["family"] = {
            f: {s: int(((d["family"] == f) & (d["split"] == s)).sum()) for s in ("train", "test")}
            for f in sorted(set(d["family"]) - {""})
        }
    if (d["n_raw"] > 0).any():
        card["raw_waypoints_histogram"] = {int(k): int(v) for k, v in sorted(Counter(d["n_raw"]).items())}
    return card
