"""Getting the raw Robobarista dataset onto disk: checksummed download and safe archive extraction.

Nothing here leaves a half-finished result under its final name: a download is written to a
temporary file beside its destination and renamed only once its sha256 matches; an archive is
checked member by member, extracted into a temporary folder beside the destination and moved
into place at the end (``trajsynth.io.atomic_path``). What a killed run left beside a
destination is removed when the next one starts.

Nothing from outside a given archive or folder is read: a link that leaves it, and any fifo,
device or socket (or a link to one), is refused, as is an archive or folder past its limits
(``data.max_extract_bytes``, ``data.max_members``): from the headers before anything is
written, and again on the bytes actually written.
"""

from __future__ import annotations

import hashlib
import os
import shutil
import stat
import tarfile
import tempfile
import urllib.parse
import urllib.request
import zipfile
from pathlib import Path, PurePosixPath

from ..errors import ConfigError, DownloadError
from ..io import atomic_path, remove_stale_temporaries
from ..progress import progress_bar

CHUNK_BYTES = 1 << 20
URL_SCHEMES = ("http", "https", "file")
TIMEOUT_S = 60
MAX_BYTES_KEY = "data.max_extract_bytes"  # the params keys of the limits, named in a refusal
MAX_MEMBERS_KEY = "data.max_members"
# the scratch folders of prepare_robobarista and safe_extract: .<dest>.<kind>.<random>
SCRATCH_KINDS = ("staging", "extract", "download")


def sha256_file(path: str | Path) -> str:
    """Hex sha256 of a file, read in chunks."""
    digest = hashlib.sha256()
    with open(path, "rb") as f:
        for chunk in iter(lambda: f.read(CHUNK_BYTES), b""):
            digest.update(chunk)
    return digest.hexdigest()


def _check_digest(sha256: str) -> str:
    digest = str(sha256).strip().lower()
    if len(digest) != 64 or any(c not in "0123456789abcdef" for c in digest):
        raise ConfigError("sha256", f"not a sha256 hex digest: {sha256!r}")
    return digest


def fetch(url: str, dest: str | Path, sha256: str, progress: bool = True) -> Path:
    """Download ``url`` (http, https or file) to ``dest`` and check its sha256.

    The bytes go to a temporary name beside ``dest`` and are renamed onto it only when the
    digest matches; on a mismatch or any error the temporary is removed and ``DownloadError``
    names the url, the expected and the actual digest. A ``dest`` that already has the
    expected digest is kept without downloading.
    """
    dest = Path(dest)
    expected = _check_digest(sha256)
    scheme = urllib.parse.urlsplit(url).scheme.lower()
    if scheme not in URL_SCHEMES:
        raise DownloadError(f"{url}: unsupported URL scheme {scheme!r} (use one of {', '.join(URL_SCHEMES)})")
    if dest.is_file() and sha256_file(dest) == expected:
        return dest

    actual = "not computed"
    try:
        with atomic_path(dest) as tmp:
            digest = hashlib.sha256()
            with urllib.request.urlopen(url, timeout=TIMEOUT_S) as response, open(tmp, "wb") as out:
                total = response.headers.get("Content-Length")
                total = int(total) if total and total.isdigit() else None
                received = 0
                with progress_bar(total=total, unit="B", unit_scale=True, desc=dest.name, show=progress) as bar:
                    for chunk in iter(lambda: response.read(CHUNK_BYTES), b""):
                        digest.update(chunk)
                        out.write(chunk)
                        bar.update(len(chunk))
                        received += len(chunk)
            # http.client's chunked read() ends quietly where a connection broke off early
            if total is not None and received != total:
                raise DownloadError(f"{url}: incomplete download: got {received} of {total} bytes")
            actual = digest.hexdigest()
            if actual != expected:
                raise DownloadError(f"{url}: sha256 mismatch: expected {expected}, got {actual}")
    except DownloadError:
        raise
    except Exception as e:  # noqa: BLE001 - network, file system, or a bad URL: all one refusal
        raise DownloadError(
            f"{url}: download failed ({type(e).__name__}: {e}); expected sha256 {expected}, got {actual}"
        ) from e
    return dest


# --------------------------------------------------------------------------- limits


class _Budget:
    """What an archive or a folder may still hold: entries and bytes, refused past either limit
    (None: no limit). ``add`` counts what the headers (or ``lstat``) say, ``write`` the bytes written."""

    def __init__(self, source: str, max_bytes: int | None, max_members: int | None):
        self.source, self.max_bytes, self.max_members = source, max_bytes, max_members
        self.members = self.claimed = self.written = 0

    def add(self, name: str, size: int) -> None:
        """One more entry (file, folder, link) of ``size`` bytes, before anything is written."""
        self.members += 1
        self.claimed += size
        if self.max_members is not None and self.members > self.max_members:
            reason = f"more than {self.max_members} entries ({MAX_MEMBERS_KEY})"
            raise DownloadError(f"{self.source}: {reason}, refused at {name!r}")
        if self.max_bytes is not None and self.claimed > self.max_bytes:
            reason = (
                f"{self.claimed} bytes of files up to {name!r}, over the limit of {self.max_bytes} ({MAX_BYTES_KEY})"
            )
            raise DownloadError(f"{self.source}: {reason}")

    def write(self, name: str, size: int) -> None:
        """``size`` more bytes about to be written: a header can understate a member's size."""
        self.written += size
        if self.max_bytes is not None and self.written > self.max_bytes:
            reason = (
                f"over {self.max_bytes} bytes written by {name!r} ({MAX_BYTES_KEY}); its headers claimed {self.claimed}"
            )
            raise DownloadError(f"{self.source}: {reason}")


def _copy_counted(src, out, name: str, budget: _Budget) -> None:
    """Copy file object ``src`` to ``out`` in chunks, each counted against ``budget`` before it is written."""
    for chunk in iter(lambda: src.read(CHUNK_BYTES), b""):
        budget.write(name, len(chunk))
        out.write(chunk)


def _remove_stale(dest: Path) -> None:
    """Remove what a killed extraction, download or copy into ``dest`` left beside it: the
    scratch folders ``.<dest>.<kind>.*`` and ``atomic_path``'s ``.<dest>.*.tmp``. One download
    stage writes a destination at a time (DVC locks the repository while a stage runs)."""
    remove_stale_temporaries(dest, SCRATCH_KINDS)


# --------------------------------------------------------------------------- archives


def _is_absolute(path: str) -> bool:
    """POSIX absolute, or a Windows drive (``C:`` / ``C:/...``)."""
    drive = len(path) >= 2 and path[0].isascii() and path[0].isalpha() and path[1] == ":"
    return path.startswith("/") or (drive and (len(path) == 2 or path[2] == "/"))


def _check_name(name: str) -> PurePosixPath:
    """A member name as a relative path inside the archive; refuse anything that could leave it."""
    normal = name.replace("\\", "/")
    if not normal or _is_absolute(normal):
        raise DownloadError(f"unsafe archive member {name!r}: absolute path")
    parts = PurePosixPath(normal).parts
    if ".." in parts:
        raise DownloadError(f"unsafe archive member {name!r}: '..' in its path")
    if "\0" in normal:
        raise DownloadError(f"unsafe archive member {name!r}: NUL in its path")
    return PurePosixPath(normal)


def _check_link(name: str, target: str, relative_to_member: bool) -> None:
    """Refuse a link whose target resolves outside the extraction folder.

    A symlink target is relative to the link's own folder, a tar hardlink target to the
    archive root. Checked on the text; the extracted tree is checked again on disk.
    """
    normal = target.replace("\\", "/")
    if not normal or _is_absolute(normal):
        raise DownloadError(f"unsafe archive member {name!r}: link to an empty or absolute path {target!r}")
    base = list(PurePosixPath(name.replace("\\", "/")).parent.parts) if relative_to_member else []
    for part in PurePosixPath(normal).parts:
        if part == "..":
            if not base:
                raise DownloadError(f"unsafe archive member {name!r}: link {target!r} leaves the archive")
            base.pop()
        elif part != ".":
            base.append(part)


def _check_tar_member(member: tarfile.TarInfo) -> None:
    _check_name(member.name)
    if member.issym():
        _check_link(member.name, member.linkname, relative_to_member=True)
    elif member.islnk():
        _check_link(member.name, member.linkname, relative_to_member=False)
    elif not (member.isfile() or member.isdir()):
        raise DownloadError(f"unsafe archive member {member.name!r}: device, fifo or special file")


def _zip_mode(info: zipfile.ZipInfo) -> int:
    return (info.external_attr >> 16) & 0xFFFF if info.create_system == 3 else 0  # 3: Unix


def _check_zip_member(zf: zipfile.ZipFile, info: zipfile.ZipInfo) -> None:
    _check_name(info.filename)
    mode = _zip_mode(info)
    if stat.S_ISLNK(mode):
        target = zf.read(info).decode("utf-8", errors="replace")
        _check_link(info.filename, target, relative_to_member=True)
    elif stat.S_IFMT(mode) not in (0, stat.S_IFREG, stat.S_IFDIR):  # 0: no type recorded, a file
        raise DownloadError(f"unsafe archive member {info.filename!r}: device, fifo or special file")


def _inside(root: str, path: str | Path) -> bool:
    """Whether ``path``, with every symlink on disk followed, lies in the real folder ``root``."""
    real = os.path.realpath(path)
    return real == root or real.startswith(root + os.sep)


def _extract_zip(zf: zipfile.ZipFile, folder: Path, budget: _Budget) -> None:
    """zipfile knows nothing of symlinks on disk: check each write's real path before making it.

    (A symlink ``s -> .`` then ``t -> s/..`` passes a check on the text but points outside.)
    Each file's bytes are counted as they are written: its header's size may lie.
    """
    root = os.path.realpath(folder)
    for info in zf.infolist():
        target = folder / info.filename.replace("\\", "/")
        if not _inside(root, target):
            raise DownloadError(f"unsafe archive member {info.filename!r}: path leaves the archive by a link")
        target.parent.mkdir(parents=True, exist_ok=True)
        if stat.S_ISLNK(_zip_mode(info)):
            os.symlink(zf.read(info).decode("utf-8", errors="replace"), target)
            if not _inside(root, target):
                raise DownloadError(f"unsafe archive member {info.filename!r}: link leaves the archive")
        elif info.is_dir():
            target.mkdir(exist_ok=True)
        else:
            with zf.open(info) as src, open(target, "wb") as out:
                _copy_counted(src, out, info.filename, budget)


def _check_tree_inside(folder: Path) -> None:
    """After extraction: every symlink on disk must still resolve inside ``folder``."""
    root = os.path.realpath(folder)
    for dirpath, dirnames, filenames in os.walk(folder):
        for name in dirnames + filenames:
            path = Path(dirpath) / name
            if path.is_symlink() and not _inside(root, path):
                member = str(path.relative_to(folder))
                raise DownloadError(f"unsafe archive member {member!r}: link leaves the archive")


def _extract_into(archive: Path, folder: Path, budget: _Budget) -> None:
    """Check every member of a tar or zip archive and the limits, then extract it into ``folder``."""
    try:
        if tarfile.is_tarfile(archive):
            with tarfile.open(archive, "r:*") as tf:
                members = []
                for member in tf:  # header by header: a refusal stops before the rest is read
                    _check_tar_member(member)
                    budget.add(member.name, member.size if member.isfile() else 0)
                    members.append(member)
                # a tar member's size is the bytes its data takes in the archive: extraction
                # writes exactly that much, so the headers' sum is the bytes written
                tf.extractall(folder, members=members, filter="data")
        elif zipfile.is_zipfile(archive):
            with zipfile.ZipFile(archive) as zf:
                for info in zf.infolist():
                    _check_zip_member(zf, info)
                    budget.add(info.filename, info.file_size)
                _extract_zip(zf, folder, budget)
        else:
            raise DownloadError(f"{archive}: not a tar or zip archive")
    except DownloadError:
        raise
    except (tarfile.TarError, zipfile.BadZipFile, OSError, EOFError, ValueError, UnicodeDecodeError) as e:
        # tarfile's own "data" filter refusals land here too (tarfile.FilterError is a TarError)
        raise DownloadError(f"{archive}: cannot extract: {type(e).__name__}: {e}") from e
    _check_tree_inside(folder)


def _single_top_folder(folder: Path) -> Path:
    """The one real folder inside ``folder`` if it holds nothing else, else ``folder``."""
    children = list(folder.iterdir())
    if len(children) == 1 and children[0].is_dir() and not children[0].is_symlink():
        return children[0]
    return folder


def safe_extract(
    archive: str | Path,
    dest_dir: str | Path,
    strip_top_level: bool = False,
    *,
    max_bytes: int | None = None,
    max_members: int | None = None,
) -> Path:
    """Extract a tar (plain, gz, bz2, xz) or zip archive into ``dest_dir``, refusing unsafe members.

    Refused (``DownloadError`` naming the member): absolute paths, ``..`` components, symlinks
    or hardlinks whose target leaves ``dest_dir``, device files and fifos; and an archive of
    more than ``max_members`` members or ``max_bytes`` bytes of files (None: no limit), by its
    headers and again by the bytes written (naming the archive, the limit and its key). All
    members are checked before anything is written; the archive is extracted into a temporary
    folder beside ``dest_dir`` that replaces ``dest_dir`` only at the end, so a refused archive
    leaves ``dest_dir`` absent or as it was (and what a killed extraction left is removed
    first). ``strip_top_level`` drops a single top-level folder (``dataset/obj001/...`` ->
    ``obj001/...``).
    """
    archive, dest_dir = Path(archive), Path(dest_dir)
    if not archive.is_file():
        raise DownloadError(f"{archive}: archive not found")
    dest_dir.parent.mkdir(parents=True, exist_ok=True)
    _remove_stale(dest_dir)
    staging = Path(tempfile.mkdtemp(prefix=f".{dest_dir.name}.extract.", dir=dest_dir.parent))
    try:
        _extract_into(archive, staging, _Budget(str(archive), max_bytes, max_members))
        top = _single_top_folder(staging) if strip_top_level else staging
        with atomic_path(dest_dir) as tmp:
            os.replace(top, tmp)
    finally:
        shutil.rmtree(staging, ignore_errors=True)
    return dest_dir


# --------------------------------------------------------------------------- folders


def _raise(error: OSError) -> None:
    raise error


def check_plain_file(path: str | Path, folder: str | Path) -> os.stat_result:
    """The ``stat`` of what ``path`` (an entry of ``folder``) is; ``DownloadError`` naming it
    unless it is a regular file or folder that, every link followed, stays inside ``folder``.
    Checked without opening it: opening a fifo blocks, and a device (``/dev/zero``) never ends."""
    if not _inside(os.path.realpath(folder), path):
        link = f"a link to {os.readlink(path)!r}" if os.path.islink(path) else "reached by a link"
        raise DownloadError(f"{path}: refused: {link}, outside {folder}")
    try:
        info = os.stat(path)
    except OSError as e:
        raise DownloadError(f"{path}: refused: {e.strerror or e} (a broken link?)") from None
    if not (stat.S_ISREG(info.st_mode) or stat.S_ISDIR(info.st_mode)):
        raise DownloadError(f"{path}: refused: a fifo, device or socket, not a regular file")
    return info


def copy_folder(
    source: str | Path, dest: str | Path, *, max_bytes: int | None = None, max_members: int | None = None
) -> Path:
    """Copy the folder ``source`` to ``dest`` (which must not exist), reading nothing outside it.

    Refused (``DownloadError`` naming the entry), before anything is copied: a link that leaves
    ``source``, a fifo, device or socket (or a link to one), a broken link, and more than
    ``max_members`` entries or ``max_bytes`` bytes of files (None: no limit; the bytes are
    counted again as they are written, a file may grow). A link to a file inside is copied as
    that file's bytes; a link to a folder inside stays a relative link to the same place in
    ``dest`` (copying what it points to could loop forever).
    """
    source, dest = Path(source), Path(dest)
    try:
        return _copy_folder(source, dest, _Budget(str(source), max_bytes, max_members))
    except OSError as e:  # an unreadable folder or file: one refusal, not a traceback
        raise DownloadError(f"{source}: cannot copy: {type(e).__name__}: {e}") from e


def _copy_folder(source: Path, dest: Path, budget: _Budget) -> Path:
    root = os.path.realpath(source)
    entries = []  # (relative path, what to make, the real path it comes from)
    for dirpath, dirnames, filenames in os.walk(source, onerror=_raise):  # links are not walked into
        for name in sorted(dirnames) + sorted(filenames):
            path = os.path.join(dirpath, name)
            info = check_plain_file(path, source)
            rel = os.path.relpath(path, source)
            if stat.S_ISDIR(info.st_mode):
                entries.append((rel, "link" if os.path.islink(path) else "folder", os.path.realpath(path)))
                budget.add(rel, 0)
            else:
                entries.append((rel, "file", os.path.realpath(path)))
                budget.add(rel, info.st_size)
    dest.mkdir()
    for rel, kind, real in entries:
        target = dest / rel
        if kind == "folder":
            target.mkdir()
        elif kind == "link":
            os.symlink(os.path.relpath(real, os.path.join(root, os.path.dirname(rel))), target)
        else:
            _copy_regular(real, target, rel, budget)
    return dest


def _copy_regular(real: str, target: Path, rel: str, budget: _Budget) -> None:
    """Copy one checked file, opened so that a fifo or link swapped in since the check is refused."""
    fd = os.open(real, os.O_RDONLY | getattr(os, "O_NOFOLLOW", 0) | getattr(os, "O_NONBLOCK", 0))
    with os.fdopen(fd, "rb") as src:
        if not stat.S_ISREG(os.fstat(fd).st_mode):
            raise DownloadError(f"{real}: refused: not a regular file (changed since it was checked)")
        with open(target, "xb") as out:
            _copy_counted(src, out, rel, budget)


# --------------------------------------------------------------------------- the raw dataset


def looks_like_raw_layout(folder: str | Path) -> bool:
    """At least one ``obj*/`` folder holding a ``manual_*.yaml``."""
    folder = Path(folder)
    if not folder.is_dir():
        return False
    return any(
        obj.is_dir() and obj.name.startswith("obj") and any(obj.glob("manual_*.yaml")) for obj in folder.iterdir()
    )


def _require_raw_layout(folder: Path, source: str) -> None:
    if not looks_like_raw_layout(folder):
        reason = "not the raw Robobarista layout (no obj*/ folder with a manual_*.yaml)"
        raise DownloadError(f"{source}: {reason}")


def prepare_robobarista(
    url: str | None = None,
    sha256: str | None = None,
    path: str | Path | None = None,
    *,
    dest_dir: str | Path,
    progress: bool = True,
    max_bytes: int | None = None,
    max_members: int | None = None,
) -> Path:
    """Put the raw Robobarista dataset under ``dest_dir`` (the raw layout, spec/robobarista.md).

    Either ``path``, a copy already on disk (a folder in the raw layout, or an archive), or
    ``url`` (with its ``sha256``), downloaded then safely extracted. A single top-level folder
    in an archive is stripped. The result is checked to look like the raw layout (an ``obj*/``
    folder with a manual yaml) before it replaces ``dest_dir``; otherwise ``DownloadError``.
    A folder is copied as :func:`copy_folder` does, an archive extracted as :func:`safe_extract`
    does, both within ``max_bytes`` and ``max_members`` (``data.max_extract_bytes``,
    ``data.max_members``; None: no limit). What a killed run left beside ``dest_dir`` is
    removed first.
    """
    dest_dir = Path(dest_dir)
    if (url is None) == (path is None):
        raise ConfigError("data.url / data.path", "give exactly one of url (with sha256) or path")
    if dest_dir.parent.is_dir():
        _remove_stale(dest_dir)

    if path is not None:
        source = Path(path)
        if source.is_dir():
            _require_raw_layout(source, str(source))
            if source.resolve() == dest_dir.resolve():
                return dest_dir
            with atomic_path(dest_dir) as tmp:
                copy_folder(source, tmp, max_bytes=max_bytes, max_members=max_members)
            return dest_dir
        if not source.is_file():
            raise DownloadError(f"{source}: no such file or folder")
        return _extract_raw(source, dest_dir, str(source), max_bytes, max_members)

    if sha256 is None:
        raise ConfigError("data.sha256", "a download url needs its sha256")
    dest_dir.parent.mkdir(parents=True, exist_ok=True)
    scratch = Path(tempfile.mkdtemp(prefix=f".{dest_dir.name}.download.", dir=dest_dir.parent))
    try:
        archive = fetch(url, scratch / "archive", sha256, progress=progress)
        return _extract_raw(archive, dest_dir, url, max_bytes, max_members)
    finally:
        shutil.rmtree(scratch, ignore_errors=True)


def _extract_raw(archive: Path, dest_dir: Path, source: str, max_bytes: int | None, max_members: int | None) -> Path:
    """Extract, strip one top folder, and check the layout before it replaces ``dest_dir``."""
    dest_dir.parent.mkdir(parents=True, exist_ok=True)
    scratch = Path(tempfile.mkdtemp(prefix=f".{dest_dir.name}.staging.", dir=dest_dir.parent))
    try:
        staging = safe_extract(archive, scratch / "raw", max_bytes=max_bytes, max_members=max_members)
        # strip one top folder (dataset/obj001/...), but not the obj folder of a one-object set
        root = staging if looks_like_raw_layout(staging) else _single_top_folder(staging)
        _require_raw_layout(root, source)
        with atomic_path(dest_dir) as tmp:
            os.replace(root, tmp)
    finally:
        shutil.rmtree(scratch, ignore_errors=True)
    return dest_dir
