"""The real Robobarista export of a public DME reproduction (shared/data/robobarista-dme/README.md).

Four ``.npy`` files: 1225 demonstrations at 15 waypoints with the bag-of-words of their
instruction, and 248 point-cloud/language pairs (bag-of-words, 10^3 point-cloud grid). No
pair index was exported; ``load_dme_npy`` recovers it by the README's walk: both files are
sorted by (point-cloud file, instruction), so trajectory row i belongs to the first pair
j >= the previous row's pair whose language row equals row i's.

Where no local copy is at hand, ``download_dme_npy`` fetches the four files from the public
repository they come from, at a pinned commit (conf/data/dme_npy.yaml), each sha256-checked.
"""

from __future__ import annotations

import logging
import os
import shutil
import stat
import tempfile
import urllib.parse
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import DataFormatError, DownloadError
from ..io import atomic_path
from .download import check_plain_file, fetch, sha256_file
from .records import GRIPPER, N_FEATURES, QUATERNION

log = logging.getLogger(__name__)

DME_FILES = {
    "traj": "traj_data_1225.npy",
    "traj_lang": "l_data_1225.npy",
    "pair_lang": "l_data_248.npy",
    "pair_pc": "pc_data_248.npy",
}
# keyed by file name, as in conf/data/dme_npy.yaml (file_sha256)
DME_SHA256 = {
    "traj_data_1225.npy": "091b9554f21fe7a0a8b5b01dcd0554ab8c35be041c382c77736b99987c592b0d",
    "l_data_1225.npy": "1a4b80ee9b4ef5295b0e76d6a3562a125577a2968ab2e89e9707f2f2fe50a199",
    "l_data_248.npy": "15507b9c1d40424414c8bb36bd2630f0f01f41383ef908143f8c908df6b572ad",
    "pc_data_248.npy": "893845a7610dc41fa5782189d5fa7bafc87d6b5d4379f712d5a43d3dcb67e5eb",
}
N_WAYPOINTS = 15
QUAT_NORM_TOLERANCE = 1e-2  # as the raw reader: normalise within, refuse beyond


@dataclass
class DmeExport:
    """The export in memory, every array float64 except ``demo_pair``."""

    traj: np.ndarray  # (D, 15, 10) [open, close, hold, tx, ty, tz, qx, qy, qz, qw], unit quaternions
    demo_lang: np.ndarray  # (D, V) bag-of-words of each demonstration's instruction
    pair_lang: np.ndarray  # (P, V) bag-of-words of each pair
    pair_pc: np.ndarray  # (P, G) raveled point-cloud grid of each pair
    demo_pair: np.ndarray  # (D,) int64 pair index of each demonstration, non-decreasing

    @property
    def demos_per_pair(self) -> np.ndarray:
        """(P,) number of demonstrations assigned to each pair (0 for some)."""
        return np.bincount(self.demo_pair, minlength=len(self.pair_lang))

    @property
    def pairs_without_demos(self) -> np.ndarray:
        """Indices of the pair rows that got no demonstration (kept, not dropped)."""
        return np.flatnonzero(self.demos_per_pair == 0)


def import_dme_npy(src_dir: str | Path, dest_dir: str | Path, sha256: dict[str, str] | None = DME_SHA256) -> Path:
    """Copy the four export files from ``src_dir`` into ``dest_dir`` after checking them.

    Each file's sha256 must equal ``sha256[file name]`` (``None``: no checksum check) and the
    files must load (``load_dme_npy``); ``DownloadError`` names a missing or mismatching file,
    a link that leaves ``src_dir`` and a fifo, device or socket (or a link to one).
    ``dest_dir`` is written as a whole, atomically.
    """
    src_dir, dest_dir = Path(src_dir), Path(dest_dir)
    for name in DME_FILES.values():
        path = src_dir / name
        if not os.path.lexists(path):
            raise DownloadError(f"{path}: missing file of the DME export")
        # nothing from outside the folder, and no fifo or device, is read (or copied into data/)
        if not stat.S_ISREG(check_plain_file(path, src_dir).st_mode):
            raise DownloadError(f"{path}: a folder, not a file of the DME export")
        if sha256 is not None:
            if name not in sha256:
                raise DownloadError(f"{path}: no expected sha256 given for {name}")
            actual = sha256_file(path)
            if actual != str(sha256[name]).lower():
                raise DownloadError(f"{path}: sha256 mismatch: expected {sha256[name]}, got {actual}")
    with atomic_path(dest_dir) as tmp:
        tmp.mkdir()
        for name in DME_FILES.values():
            shutil.copyfile(src_dir / name, tmp / name)
        load_dme_npy(tmp)  # refuse a copy that will not load later
    return dest_dir


def dme_urls(base_url: str, repo: str, commit: str, folder: str = "") -> dict[str, str]:
    """The URL of each export file: ``<base_url>/<repo>/<commit>/<folder>/<file>``.

    With ``https://raw.githubusercontent.com`` (plain git files) or
    ``https://media.githubusercontent.com/media`` (Git LFS) this is GitHub's raw file address.
    """
    parts = [p.strip("/") for p in (repo, commit, folder) if p and p.strip("/")]
    prefix = "/".join([base_url.rstrip("/"), *(urllib.parse.quote(p) for p in parts)])
    return {name: f"{prefix}/{urllib.parse.quote(name)}" for name in DME_FILES.values()}


def download_dme_npy(
    dest_dir: str | Path,
    urls: dict[str, str],
    sha256: dict[str, str],
    progress: bool = True,
) -> Path:
    """Download the four export files from ``urls`` (keyed by file name), then import them.

    Each file goes to a temporary name in a scratch folder beside ``dest_dir``, is renamed
    there once its sha256 equals ``sha256[file name]`` (``download.fetch``), and the four are
    then imported into ``dest_dir`` by :func:`import_dme_npy` (checked again, loaded, written
    atomically). A failed request or a checksum mismatch is a ``DownloadError`` naming the
    file and its URL; the scratch folder is removed whatever happens and ``dest_dir`` is
    left as it was.
    """
    dest_dir = Path(dest_dir)
    missing = [name for name in DME_FILES.values() if name not in urls or name not in sha256]
    if missing:
        raise DownloadError(f"{dest_dir}: no URL or no expected sha256 for {', '.join(missing)}")
    dest_dir.parent.mkdir(parents=True, exist_ok=True)
    prefix = f".{dest_dir.name}.dme-download."
    for stale in dest_dir.parent.glob(f"{prefix}*"):  # what a killed download left
        shutil.rmtree(stale, ignore_errors=True)
    scratch = Path(tempfile.mkdtemp(prefix=prefix, dir=dest_dir.parent))
    try:
        for name in DME_FILES.values():
            try:
                fetch(urls[name], scratch / name, sha256[name], progress=progress)
            except DownloadError as e:
                raise DownloadError(f"DME export file {name}: {e}") from e
        import_dme_npy(scratch, dest_dir, sha256=sha256)
    finally:
        shutil.rmtree(scratch, ignore_errors=True)
    return dest_dir


def _load_array(path: Path, ndim: tuple[int, ...]) -> np.ndarray:
    """A finite real array from a .npy file; anything else is a DataFormatError naming the file."""
    if not path.is_file():
        raise DataFormatError(path, "missing file of the DME export")
    try:
        # mmap: a header that claims a huge shape fails on the file size instead of allocating
        loaded = np.load(path, mmap_mode="r", allow_pickle=False)
    except Exception as e:  # noqa: BLE001 - np.load raises many types on bad bytes
        raise DataFormatError(path, f"not a readable .npy array ({type(e).__name__}: {e})") from None
    if not isinstance(loaded, np.ndarray):  # an .npz archive
        if hasattr(loaded, "close"):
            loaded.close()
        raise DataFormatError(path, "not a single .npy array")
    dtype = loaded.dtype
    if dtype.kind != "f" or dtype.itemsize != 8 or dtype.fields is not None or dtype.subdtype is not None:
        # the export's README: every file float64 (either byte order is float64)
        raise DataFormatError(path, f"dtype {loaded.dtype} is not float64, the export's dtype")
    if loaded.ndim not in ndim:
        expected = " or ".join(map(str, ndim))
        raise DataFormatError(path, f"shape {loaded.shape} has {loaded.ndim} dimensions, expected {expected}")
    if loaded.size == 0:
        raise DataFormatError(path, f"empty array, shape {loaded.shape}")
    array = np.array(loaded, dtype=np.float64)  # a copy: the memory map is let go
    del loaded
    bad = ~np.isfinite(array).reshape(len(array), -1).all(axis=1)
    if bad.any():
        raise DataFormatError(path, f"non-finite values in row {int(np.flatnonzero(bad)[0])}")
    return array


def _check_trajectories(traj: np.ndarray, path: Path) -> np.ndarray:
    """Gripper one-hot and unit quaternions (normalised within 1e-2); returns the normalised copy."""
    gripper = traj[..., GRIPPER]  # (D, T, 3)
    one_hot = np.isin(gripper, (0.0, 1.0)).all(axis=-1) & (gripper.sum(axis=-1) == 1.0)  # (D, T)
    if not one_hot.all():
        row, t = np.argwhere(~one_hot)[0]
        reason = f"row {row}, waypoint {t}: gripper {gripper[row, t].tolist()} is not one-hot"
        raise DataFormatError(path, reason)
    norm = np.linalg.norm(traj[..., QUATERNION], axis=-1)  # (D, T)
    bad = ~(np.abs(norm - 1.0) <= QUAT_NORM_TOLERANCE)
    if bad.any():
        row, t = np.argwhere(bad)[0]
        reason = f"row {row}, waypoint {t}: quaternion norm {norm[row, t]:.6g} is not within {QUAT_NORM_TOLERANCE} of 1"
        raise DataFormatError(path, reason)
    traj = traj.copy()
    traj[..., QUATERNION] /= norm[..., None]
    return traj


def assign_pairs(demo_lang: np.ndarray, pair_lang: np.ndarray) -> np.ndarray:
    """(D,) pair index of each demonstration by the README's walk, -1 where none is found.

    Row i goes to the first pair j >= the previous row's pair with ``pair_lang[j] == demo_lang[i]``;
    a pair whose instruction equals its neighbour's therefore takes both pairs' demonstrations.
    """
    demo_pair = np.full(len(demo_lang), -1, dtype=np.int64)
    j = 0
    for i, words in enumerate(demo_lang):
        while j < len(pair_lang) and not np.array_equal(pair_lang[j], words):
            j += 1
        if j == len(pair_lang):
            break
        demo_pair[i] = j
    return demo_pair


def _check_same(path: Path, what: str, n: int, other: Path, n_other: int) -> None:
    if n != n_other:
        raise DataFormatError(path, f"{n} {what}, but {other.name} has {n_other}")


def load_dme_npy(folder: str | Path) -> DmeExport:
    """Load and check the four export files of ``folder`` (names in ``DME_FILES``).

    Checks: real finite arrays; ``traj`` (D, 150) or (D, 15, 10) with a one-hot gripper and
    unit quaternions (within 1e-2, normalised); ``demo_lang`` (D, V), ``pair_lang`` (P, V),
    ``pair_pc`` (P, G); every demonstration finds its pair by the walk. Any problem is a
    ``DataFormatError`` naming the file and row.
    """
    folder = Path(folder)
    paths = {key: folder / name for key, name in DME_FILES.items()}
    traj = _load_array(paths["traj"], (2, 3))
    demo_lang = _load_array(paths["traj_lang"], (2,))
    pair_lang = _load_array(paths["pair_lang"], (2,))
    pair_pc = _load_array(paths["pair_pc"], (2,))

    T, F = N_WAYPOINTS, N_FEATURES
    if traj.shape[1:] not in ((T * F,), (T, F)):
        raise DataFormatError(paths["traj"], f"shape {traj.shape}, expected (D, {T * F}) or (D, {T}, {F})")
    traj = _check_trajectories(traj.reshape(len(traj), T, F), paths["traj"])  # (D, T, F)
    _check_same(paths["traj_lang"], "rows", len(demo_lang), paths["traj"], len(traj))
    _check_same(paths["pair_lang"], "columns", pair_lang.shape[1], paths["traj_lang"], demo_lang.shape[1])
    _check_same(paths["pair_pc"], "rows", len(pair_pc), paths["pair_lang"], len(pair_lang))

    demo_pair = assign_pairs(demo_lang, pair_lang)
    if (demo_pair < 0).any():
        row = int(np.flatnonzero(demo_pair < 0)[0])
        after = int(demo_pair[row - 1]) if row > 0 else 0
        reason = f"row {row}: no pair at or after pair {after} has this instruction"
        raise DataFormatError(paths["traj_lang"], reason)

    export = DmeExport(traj=traj, demo_lang=demo_lang, pair_lang=pair_lang, pair_pc=pair_pc, demo_pair=demo_pair)
    n_empty = len(export.pairs_without_demos)
    log.info(
        "DME export %s: %d demonstrations assigned to %d of %d pairs (%d pairs without any)",
        folder,
        len(traj),
        len(pair_lang) - n_empty,
        len(pair_lang),
        n_empty,
    )
    return export
