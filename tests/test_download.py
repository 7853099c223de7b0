"""Checksummed download, safe archive extraction and preparing the raw layout, all offline."""

from __future__ import annotations

import hashlib
import io
import os
import stat
import tarfile
import zipfile
from pathlib import Path

import pytest

from trajsynth.data.download import fetch, prepare_robobarista, safe_extract, sha256_file
from trajsynth.data.raw_reader import read_raw_dataset
from trajsynth.errors import ConfigError, DownloadError

# --------------------------------------------------------------------------- fetch


def test_sha256_file(tmp_path):
    data = os.urandom(3 * (1 << 20) + 17)  # spans several read chunks
    (tmp_path / "f").write_bytes(data)
    assert sha256_file(tmp_path / "f") == hashlib.sha256(data).hexdigest()


@pytest.fixture
def served(tmp_path):
    """A source file, its file:// URL and sha256, and an empty download folder."""
    src = tmp_path / "src" / "data.bin"
    src.parent.mkdir()
    data = os.urandom(100_000)
    src.write_bytes(data)
    out = tmp_path / "out"
    out.mkdir()
    return src.as_uri(), hashlib.sha256(data).hexdigest(), data, out


def test_fetch_with_right_sha256(served):
    url, digest, data, out = served
    dest = fetch(url, out / "data.bin", digest, progress=False)
    assert dest.read_bytes() == data
    assert sorted(p.name for p in out.iterdir()) == ["data.bin"]  # no temp file left


def test_fetch_with_wrong_sha256_leaves_nothing(served):
    url, digest, _, out = served
    wrong = "0" * 64
    with pytest.raises(DownloadError) as info:
        fetch(url, out / "data.bin", wrong, progress=False)
    message = str(info.value)
    assert url in message and wrong in message and digest in message
    assert list(out.iterdir()) == []


def test_fetch_keeps_an_existing_wrong_dest_untouched_on_failure(served):
    url, _, _, out = served
    (out / "data.bin").write_bytes(b"old")
    with pytest.raises(DownloadError):
        fetch(url, out / "data.bin", "1" * 64, progress=False)
    assert (out / "data.bin").read_bytes() == b"old"
    assert sorted(p.name for p in out.iterdir()) == ["data.bin"]


def test_fetch_missing_source_and_bad_scheme(served, tmp_path):
    url, digest, _, out = served
    missing = (tmp_path / "nope.bin").as_uri()
    with pytest.raises(DownloadError, match="nope.bin"):
        fetch(missing, out / "x", digest, progress=False)
    with pytest.raises(DownloadError, match="scheme"):
        fetch("ftp://example.invalid/x", out / "x", digest, progress=False)
    assert list(out.iterdir()) == []


def test_fetch_skips_a_dest_that_already_matches(served):
    url, digest, data, out = served
    (out / "data.bin").write_bytes(data)
    Path(url.removeprefix("file://")).unlink()  # the source is gone: no download may happen
    assert fetch(url, out / "data.bin", digest, progress=False).read_bytes() == data


# --------------------------------------------------------------------------- archives


def _tar(path: Path, members: list[tuple], mode: str = "w:gz") -> Path:
    """members: (name, kind, payload) with kind file/dir/sym/lnk/chr/fifo."""
    with tarfile.open(path, mode) as tf:
        for name, kind, payload in members:
            info = tarfile.TarInfo(name)
            if kind == "file":
                info.size = len(payload)
                tf.addfile(info, io.BytesIO(payload))
                continue
            info.type = {
                "dir": tarfile.DIRTYPE,
                "sym": tarfile.SYMTYPE,
                "lnk": tarfile.LNKTYPE,
                "chr": tarfile.CHRTYPE,
                "fifo": tarfile.FIFOTYPE,
            }[kind]
            if kind == "dir":
                info.mode = 0o755
            if kind in ("sym", "lnk"):
                info.linkname = payload
            tf.addfile(info)
    return path


def _zip(path: Path, members: list[tuple]) -> Path:
    with zipfile.ZipFile(path, "w") as zf:
        for name, kind, payload in members:
            if kind == "file":
                zf.writestr(name, payload)
            else:  # a unix symlink entry
                info = zipfile.ZipInfo(name)
                info.create_system = 3
                info.external_attr = (stat.S_IFLNK | 0o777) << 16
                zf.writestr(info, payload)
    return path


GOOD = [
    ("data", "dir", None),
    ("data/a.txt", "file", b"alpha"),
    ("data/sub/b.txt", "file", b"beta"),
    ("data/link_a", "sym", "a.txt"),
    ("data/hard_a", "lnk", "data/a.txt"),
]


@pytest.mark.parametrize(
    "mode, suffix", [("w", ".tar"), ("w:gz", ".tar.gz"), ("w:bz2", ".tar.bz2"), ("w:xz", ".tar.xz")]
)
def test_good_tar_extracts(tmp_path, mode, suffix):
    archive = _tar(tmp_path / f"good{suffix}", GOOD, mode)
    dest = safe_extract(archive, tmp_path / "dest")
    assert (dest / "data" / "a.txt").read_bytes() == b"alpha"
    assert (dest / "data" / "sub" / "b.txt").read_bytes() == b"beta"
    assert (dest / "data" / "link_a").is_symlink() and (dest / "data" / "link_a").read_bytes() == b"alpha"
    assert (dest / "data" / "hard_a").read_bytes() == b"alpha"
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted([archive.name, "dest"])  # no temp left


def test_good_zip_extracts_and_strip_top_level(tmp_path):
    archive = _zip(
        tmp_path / "good.zip",
        [("top/a.txt", "file", b"alpha"), ("top/s/b.txt", "file", b"beta"), ("top/link", "sym", "a.txt")],
    )
    dest = safe_extract(archive, tmp_path / "dest", strip_top_level=True)
    assert (dest / "a.txt").read_bytes() == b"alpha" and (dest / "s" / "b.txt").read_bytes() == b"beta"
    assert (dest / "link").is_symlink() and (dest / "link").read_bytes() == b"alpha"


def test_extract_replaces_an_existing_dest_only_when_complete(tmp_path):
    (tmp_path / "dest").mkdir()
    (tmp_path / "dest" / "old.txt").write_text("old")
    safe_extract(_tar(tmp_path / "good.tar.gz", GOOD), tmp_path / "dest")
    assert not (tmp_path / "dest" / "old.txt").exists() and (tmp_path / "dest" / "data" / "a.txt").exists()


TAR_REFUSALS = [
    ("absolute path", [("ok.txt", "file", b"x"), ("/tmp/evil.txt", "file", b"x")], "/tmp/evil.txt"),
    ("dot-dot", [("ok.txt", "file", b"x"), ("../evil.txt", "file", b"x")], "../evil.txt"),
    ("inner dot-dot", [("a/../../evil.txt", "file", b"x")], "a/../../evil.txt"),
    ("symlink outside", [("ok.txt", "file", b"x"), ("d/link", "sym", "../../outside")], "d/link"),
    ("absolute symlink", [("link", "sym", "/etc/passwd")], "link"),
    ("hardlink outside", [("ok.txt", "file", b"x"), ("hard", "lnk", "../outside.txt")], "hard"),
    ("absolute hardlink", [("hard", "lnk", "/etc/passwd")], "hard"),
    ("symlink chain", [("s", "sym", "."), ("t", "sym", "s/.."), ("t/evil.txt", "file", b"x")], "t"),
    ("device file", [("dev", "chr", None)], "dev"),
    ("fifo", [("pipe", "fifo", None)], "pipe"),
]
ZIP_REFUSALS = [
    ("absolute path", [("ok.txt", "file", b"x"), ("/tmp/evil.txt", "file", b"x")], "/tmp/evil.txt"),
    ("dot-dot", [("ok.txt", "file", b"x"), ("../evil.txt", "file", b"x")], "../evil.txt"),
    ("backslash dot-dot", [("a\\..\\..\\evil.txt", "file", b"x")], "a\\..\\..\\evil.txt"),
    ("symlink outside", [("link", "sym", "../outside")], "link"),
    ("symlink chain", [("s", "sym", "."), ("t", "sym", "s/.."), ("t/evil.txt", "file", b"x")], "t"),
]


def _assert_refused_and_clean(tmp_path, archive, member, existing: bool):
    dest = tmp_path / "dest"
    if existing:
        dest.mkdir()
        (dest / "keep.txt").write_text("keep")
    with pytest.raises(DownloadError) as info:
        safe_extract(archive, dest)
    assert repr(member) in str(info.value)  # the member is named, quoted
    expected = {archive.name, "dest"} if existing else {archive.name}
    assert {p.name for p in tmp_path.iterdir()} == expected  # no temp folder left beside dest
    if existing:
        assert [p.name for p in dest.iterdir()] == ["keep.txt"] and (dest / "keep.txt").read_text() == "keep"
    assert not (tmp_path.parent / "evil.txt").exists() and not (tmp_path.parent / "outside").exists()


@pytest.mark.parametrize("existing", [False, True])
@pytest.mark.parametrize("members, member", [r[1:] for r in TAR_REFUSALS], ids=[r[0] for r in TAR_REFUSALS])
def test_tar_refusals_leave_nothing_behind(tmp_path, members, member, existing):
    _assert_refused_and_clean(tmp_path, _tar(tmp_path / "bad.tar.gz", members), member, existing)


@pytest.mark.parametrize("existing", [False, True])
@pytest.mark.parametrize("members, member", [r[1:] for r in ZIP_REFUSALS], ids=[r[0] for r in ZIP_REFUSALS])
def test_zip_refusals_leave_nothing_behind(tmp_path, members, member, existing):
    _assert_refused_and_clean(tmp_path, _zip(tmp_path / "bad.zip", members), member, existing)


def test_not_an_archive(tmp_path):
    (tmp_path / "x.tar.gz").write_bytes(b"not an archive at all")
    with pytest.raises(DownloadError, match="not a tar or zip"):
        safe_extract(tmp_path / "x.tar.gz", tmp_path / "dest")
    assert not (tmp_path / "dest").exists()


# --------------------------------------------------------------------------- prepare_robobarista

RAW_FILES = {
    "folds.json": '{"obj001": 1}',
    "obj001/manual_1.yaml": "steps:\n- [part1, pull the lever]\n",
    "obj001/pointcloud_obj001_part1": "0,0,0\n1,1,1\n",
    "obj001/user_input/a.yaml": "entries:\n  e1: {part: part1, uuid: demo1}\n",
    "obj001/user_input/demo1": "open\n[0,0,0,0,0,0,1]\n[0.1,0,0,0,0,0,1]\n",
}


def _raw_members(prefix: str = "") -> list[tuple]:
    return [(prefix + name, "file", text.encode()) for name, text in RAW_FILES.items()]


def _check_raw(dest: Path):
    ds = read_raw_dataset(dest, strict=False)
    assert [(p.object_id, p.instruction) for p in ds.pairs] == [("obj001", "pull the lever")]
    assert len(ds.demos) == 1 and ds.folds == {"obj001": 1}


def test_prepare_from_local_folder(tmp_path):
    src = tmp_path / "copy"
    for name, text in RAW_FILES.items():
        (src / name).parent.mkdir(parents=True, exist_ok=True)
        (src / name).write_text(text)
    _check_raw(prepare_robobarista(path=src, dest_dir=tmp_path / "raw"))
    assert (src / "folds.json").exists()  # the copy is left as it was


@pytest.mark.parametrize("prefix", ["", "dataset/"])
def test_prepare_from_local_archive(tmp_path, prefix):
    archive = _tar(tmp_path / "robobarista.tar.gz", _raw_members(prefix))
    _check_raw(prepare_robobarista(path=archive, dest_dir=tmp_path / "raw"))
    assert {p.name for p in tmp_path.iterdir()} == {"robobarista.tar.gz", "raw"}


def test_prepare_keeps_a_single_object_folder(tmp_path):
    members = [(n, "file", t.encode()) for n, t in RAW_FILES.items() if n.startswith("obj001/")]
    archive = _zip(tmp_path / "one.zip", members)
    dest = prepare_robobarista(path=archive, dest_dir=tmp_path / "raw")
    assert (dest / "obj001" / "manual_1.yaml").exists()  # not stripped away


def test_prepare_from_url(tmp_path):
    archive = _zip(tmp_path / "robobarista.zip", _raw_members("robobarista/"))
    dest = prepare_robobarista(
        url=archive.as_uri(), sha256=sha256_file(archive), dest_dir=tmp_path / "raw", progress=False
    )
    _check_raw(dest)
    assert {p.name for p in tmp_path.iterdir()} == {"robobarista.zip", "raw"}  # download removed
    with pytest.raises(DownloadError, match="mismatch"):
        prepare_robobarista(url=archive.as_uri(), sha256="f" * 64, dest_dir=tmp_path / "raw2", progress=False)
    assert not (tmp_path / "raw2").exists()


def test_prepare_refuses_what_is_not_the_raw_layout(tmp_path):
    archive = _tar(tmp_path / "other.tar.gz", [("stuff/readme.txt", "file", b"hi")])
    with pytest.raises(DownloadError, match="raw Robobarista layout"):
        prepare_robobarista(path=archive, dest_dir=tmp_path / "raw")
    (tmp_path / "empty").mkdir()
    with pytest.raises(DownloadError, match="raw Robobarista layout"):
        prepare_robobarista(path=tmp_path / "empty", dest_dir=tmp_path / "raw")
    assert {p.name for p in tmp_path.iterdir()} == {"other.tar.gz", "empty"}


def test_prepare_argument_errors(tmp_path):
    with pytest.raises(ConfigError):
        prepare_robobarista(dest_dir=tmp_path / "raw")
    with pytest.raises(ConfigError):
        prepare_robobarista(url="file:///x", path=tmp_path, dest_dir=tmp_path / "raw")
    with pytest.raises(ConfigError, match="sha256"):
        prepare_robobarista(url="file:///x", dest_dir=tmp_path / "raw")
