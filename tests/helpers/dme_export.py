"""A fabricated DME export: the four ``.npy`` files of ../shared/data/robobarista-dme, small.

The real export (its README) is four float64 C-order ``.npy`` files whose names are fixed
(``DME_FILES``: ``traj_data_1225.npy`` and the rest keep their names whatever the row counts):

    traj_data_1225.npy  (D, 150)  15 waypoints x [open, close, hold, tx, ty, tz, qx, qy, qz, qw]
    l_data_1225.npy     (D, V)    bag-of-words of each demonstration's instruction
    l_data_248.npy      (P, V)    bag-of-words of each point-cloud/language pair
    pc_data_248.npy     (P, G)    raveled point-cloud grid of each pair

Rows of both language files are in pair order; a demonstration belongs to the first pair at or
after the previous row's pair with the same words (a pair that repeats its neighbour's
instruction therefore gets nothing of its own). ``fabricate_export`` writes such a folder with
a known assignment, so that a test can check what the loader and the stages make of it.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation

from trajsynth.data.dme_npy import DME_FILES, N_WAYPOINTS
from trajsynth.data.download import sha256_file


def random_trajectories(n: int, rng: np.random.Generator) -> np.ndarray:
    """(n, 15, 10): random one-hot grippers, positions within 0.4 m, random unit quaternions."""
    traj = np.zeros((n, 15, 10))
    traj[np.arange(n)[:, None], np.arange(15)[None], rng.integers(0, 3, (n, 15))] = 1.0
    traj[..., 3:6] = rng.uniform(-0.4, 0.4, (n, 15, 3))
    q = rng.normal(size=(n, 15, 4))
    traj[..., 6:] = q / np.linalg.norm(q, axis=-1, keepdims=True)
    return traj


def export_like_trajectories(n: int, rng: np.random.Generator, n_waypoints: int = N_WAYPOINTS) -> np.ndarray:
    """(n, 15, 10) trajectories shaped like the export's: a run of gripper statuses (open, close,
    hold in some order), a smooth path that ends near the part (positions within 0.46 m), unit
    quaternions turning a few degrees per waypoint; some rows padded at the start by repeating
    their first waypoint, as the export pads its short sequences."""
    traj = np.zeros((n, n_waypoints, 10))
    for k in range(n):
        cuts = np.sort(rng.choice(np.arange(1, n_waypoints), 2, replace=False))
        status = np.repeat(rng.permutation(3), np.diff([0, *cuts, n_waypoints]))
        traj[k, np.arange(n_waypoints), status] = 1.0
        end = rng.uniform(-0.05, 0.05, 3)
        start = rng.uniform(-0.3, 0.3, 3)
        line = np.linspace(start, end, n_waypoints) + rng.normal(scale=0.01, size=(n_waypoints, 3))
        traj[k, :, 3:6] = np.clip(line, -0.46, 0.38)
        steps = Rotation.from_rotvec(rng.normal(scale=np.radians(4.0), size=(n_waypoints, 3)))
        rot = Rotation.random(rng=rng)
        quats = []
        for step in steps:
            rot = step * rot
            quats.append(rot.as_quat())
        traj[k, :, 6:] = np.asarray(quats)
        pad = int(rng.integers(0, 5)) if k % 3 == 0 else 0  # every third row padded by 0-4 copies
        traj[k, :pad] = traj[k, pad]
    q = traj[..., 6:]
    traj[..., 6:] = q / np.linalg.norm(q, axis=-1, keepdims=True)
    return traj


def save_export(folder: Path, traj, demo_lang, pair_lang, pair_pc, flat: bool = True) -> Path:
    """Write the four files into ``folder`` under the export's names; ``traj`` (D, 15, 10) is
    saved raveled to (D, 150) like the real file unless ``flat=False``."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    traj = np.asarray(traj)
    arrays = {
        "traj": traj.reshape(len(traj), -1) if flat else traj,
        "traj_lang": demo_lang,
        "pair_lang": pair_lang,
        "pair_pc": pair_pc,
    }
    for key, array in arrays.items():
        np.save(folder / DME_FILES[key], np.asarray(array))
    return folder


def export_checksums(folder: Path) -> dict[str, str]:
    """sha256 of each export file in ``folder``, keyed by file name (as ``data.file_sha256``)."""
    return {name: sha256_file(Path(folder) / name) for name in DME_FILES.values()}


def sha256_override(checksums: dict[str, str]) -> str:
    """The Hydra override that sets ``data.file_sha256`` to ``checksums`` (all four files)."""
    return "data.file_sha256={" + ",".join(f"{name}:{digest}" for name, digest in checksums.items()) + "}"


@dataclass
class FabricatedExport:
    folder: Path
    traj: np.ndarray  # (D, 15, 10)
    demo_lang: np.ndarray  # (D, V)
    pair_lang: np.ndarray  # (P, V)
    pair_pc: np.ndarray  # (P, G)
    demo_pair: np.ndarray  # (D,) the pair the README's walk must assign to each row
    checksums: dict[str, str]

    @property
    def demos_per_pair(self) -> np.ndarray:
        return np.bincount(self.demo_pair, minlength=len(self.pair_lang))


def fabricate_export(
    folder: Path,
    demos_per_pair,
    repeats_previous=(),
    vocabulary: int = 12,
    grid: int = 64,
    seed: int = 0,
) -> FabricatedExport:
    """Write an export of ``len(demos_per_pair)`` pairs with ``demos_per_pair[j]`` demonstrations
    written for pair j (0: none); pairs in ``repeats_previous`` get their neighbour's
    instruction, so the walk hands their demonstrations to the pair before (the expected
    ``demo_pair`` says so). Bags-of-words have 5-18 words over ``vocabulary`` slots, grids
    ``grid`` values in 0..2 with a few non-zero cells, like the real files but smaller."""
    rng = np.random.default_rng(seed)
    counts = np.asarray(demos_per_pair, dtype=int)
    n_pairs = len(counts)
    pair_lang = np.zeros((n_pairs, vocabulary))
    seen: set[bytes] = set()
    for j in range(n_pairs):
        if j in repeats_previous:
            pair_lang[j] = pair_lang[j - 1]
            continue
        while True:  # a new instruction, unlike every earlier one
            words = rng.choice(vocabulary, int(rng.integers(5, 19)))
            row = np.bincount(words, minlength=vocabulary).astype(float)
            if row.tobytes() not in seen:
                break
        seen.add(row.tobytes())
        pair_lang[j] = row
    owner = np.arange(n_pairs)
    for j in range(1, n_pairs):  # the first pair of a run of equal instructions takes them all
        if j in repeats_previous:
            owner[j] = owner[j - 1]
    written_for = np.repeat(np.arange(n_pairs), counts)
    demo_lang = pair_lang[written_for]
    pair_pc = np.zeros((n_pairs, grid))
    for j in range(n_pairs):
        cells = rng.choice(grid, int(rng.integers(2, max(3, grid // 4))), replace=False)
        pair_pc[j, cells] = rng.uniform(0.05, 2.07, len(cells))
    traj = export_like_trajectories(len(written_for), rng)
    save_export(folder, traj, demo_lang, pair_lang, pair_pc)
    return FabricatedExport(
        folder=Path(folder),
        traj=traj,
        demo_lang=demo_lang,
        pair_lang=pair_lang,
        pair_pc=pair_pc,
        demo_pair=owner[written_for],
        checksums=export_checksums(folder),
    )
