"""Checksummed download, safe archive extraction and preparing the raw layout, all offline."""

from __future__ import annotations

import hashlib
import io
import os
import shutil
import stat
import tarfile
import threading
import zipfile
from pathlib import Path

import pytest

from tests.helpers.project import compose_config
from trajsynth.config import validate
from trajsynth.data import download
from trajsynth.data.download import fetch, prepare_robobarista, safe_extract, sha256_file
from trajsynth.data.raw_reader import read_raw_dataset
from trajsynth.data.sources import acquire, process, settings
from trajsynth.errors import ConfigError, DataFormatError, DownloadError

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


# --------------------------------------------------------------------------- hostile folders

SECRET = b"-----BEGIN OPENSSH PRIVATE KEY-----\nnot a real key\n"


def _raw_folder(root: Path) -> Path:
    for name, text in RAW_FILES.items():
        (root / name).parent.mkdir(parents=True, exist_ok=True)
        (root / name).write_text(text)
    return root


def _no_secret_copied(tmp_path: Path, secret: Path) -> None:
    """No file under ``tmp_path`` but ``secret`` itself holds its bytes (a link is not a copy)."""
    copies = [p for p in tmp_path.rglob("*") if p != secret and not p.is_symlink() and p.is_file()]
    assert not [p for p in copies if SECRET in p.read_bytes()]


def _prepare_in_thread(src: Path, dest: Path) -> BaseException | None:
    """prepare_robobarista on ``src`` in a thread: a blocked read fails the test instead of hanging it."""
    outcome: list = []

    def run() -> None:
        try:
            prepare_robobarista(path=src, dest_dir=dest)
            outcome.append(None)
        except DownloadError as e:
            outcome.append(e)

    worker = threading.Thread(target=run, daemon=True)
    worker.start()
    worker.join(timeout=10)
    assert not worker.is_alive(), "preparing the folder blocked (read a fifo or a device)"
    return outcome[0]


@pytest.mark.parametrize("target", ["absolute", "relative", "folder"])
def test_a_folder_link_that_leaves_it_is_refused_and_nothing_copied(tmp_path, target):
    secret = tmp_path / "home" / "id_rsa"
    secret.parent.mkdir()
    secret.write_bytes(SECRET)
    src = _raw_folder(tmp_path / "copy")
    link = src / "obj001" / "user_input" / "demo2"
    link.symlink_to({"absolute": secret, "relative": Path("../../../home/id_rsa"), "folder": secret.parent}[target])
    with pytest.raises(DownloadError) as info:
        prepare_robobarista(path=src, dest_dir=tmp_path / "raw")
    assert str(link) in str(info.value) and "outside" in str(info.value) and "\n" not in str(info.value)
    assert {p.name for p in tmp_path.iterdir()} == {"home", "copy"}  # no raw/, no temporary beside it
    _no_secret_copied(tmp_path, secret)


@pytest.mark.parametrize("where", ["inside", "linked from outside"])
def test_a_fifo_in_a_folder_is_refused_without_blocking(tmp_path, where):
    src = _raw_folder(tmp_path / "copy")
    fifo = src / "obj001" / "pipe" if where == "inside" else tmp_path / "pipe"
    os.mkfifo(fifo)
    named = fifo
    if where != "inside":
        named = src / "obj001" / "user_input" / "demo2"
        named.symlink_to(fifo)
    error = _prepare_in_thread(src, tmp_path / "raw")
    assert isinstance(error, DownloadError) and str(named) in str(error)
    assert {p.name for p in tmp_path.iterdir()} == {"copy", "pipe"} - {"pipe" if where == "inside" else ""}


def test_a_link_to_a_fifo_inside_is_refused_as_a_fifo(tmp_path):
    os.mkfifo(tmp_path / "pipe")
    (tmp_path / "link").symlink_to("pipe")
    with pytest.raises(DownloadError, match="fifo, device or socket"):
        download.check_plain_file(tmp_path / "link", tmp_path)


def test_a_link_to_dev_zero_is_refused(tmp_path):
    src = _raw_folder(tmp_path / "copy")
    (src / "obj001" / "pointcloud_obj001_part2").symlink_to("/dev/zero")
    error = _prepare_in_thread(src, tmp_path / "raw")
    assert isinstance(error, DownloadError) and "/dev/zero" in str(error)
    assert {p.name for p in tmp_path.iterdir()} == {"copy"}


def test_links_inside_a_folder_are_kept_inside(tmp_path):
    src = _raw_folder(tmp_path / "copy")
    (src / "obj001" / "user_input" / "demo1_again").symlink_to(src / "obj001" / "user_input" / "demo1")  # absolute
    (src / "obj002").symlink_to("obj001")  # a folder: a relative link, to the copy's own obj001
    dest = prepare_robobarista(path=src, dest_dir=tmp_path / "raw")
    again = dest / "obj001" / "user_input" / "demo1_again"
    assert not again.is_symlink() and again.read_text() == RAW_FILES["obj001/user_input/demo1"]  # a copy
    assert (dest / "obj002").is_symlink() and os.path.realpath(dest / "obj002") == str((dest / "obj001").resolve())
    shutil.rmtree(src)  # nothing in the copy points back at the source
    assert (dest / "obj002" / "manual_1.yaml").read_text() == RAW_FILES["obj001/manual_1.yaml"]


def test_a_folder_over_its_limits_is_refused_before_copying(tmp_path):
    src = _raw_folder(tmp_path / "copy")
    n_entries = sum(1 for _ in src.rglob("*"))  # 5 files and 2 folders
    n_bytes = sum(len(text) for text in RAW_FILES.values())
    prepare_robobarista(path=src, dest_dir=tmp_path / "raw", max_bytes=n_bytes, max_members=n_entries)  # at both
    for limits, key in [
        ({"max_members": n_entries - 1}, "data.max_members"),
        ({"max_bytes": n_bytes - 1}, "data.max_extract_bytes"),
    ]:
        with pytest.raises(DownloadError) as info:
            prepare_robobarista(path=src, dest_dir=tmp_path / "raw2", **limits)
        assert str(src) in str(info.value) and key in str(info.value) and str(*limits.values()) in str(info.value)
        assert not (tmp_path / "raw2").exists()


# --------------------------------------------------------------------------- bombs

BOMB_BYTES = 20 << 20  # zeros: compressed to about 20 kB
LIMIT = 1 << 20


def _zip_bomb(path: Path) -> Path:
    with zipfile.ZipFile(path, "w", compression=zipfile.ZIP_DEFLATED) as zf:
        zf.writestr("dataset/obj001/manual_1.yaml", RAW_FILES["obj001/manual_1.yaml"])
        zf.writestr("dataset/obj001/pointcloud_obj001_part1", bytes(BOMB_BYTES))
    return path


@pytest.mark.parametrize("kind", ["zip", "tar.gz"])
def test_an_archive_bomb_is_refused_from_its_headers(tmp_path, kind):
    if kind == "zip":
        archive = _zip_bomb(tmp_path / "bomb.zip")
    else:
        members = [("dataset/obj001/pointcloud_obj001_part1", "file", bytes(BOMB_BYTES))]
        archive = _tar(tmp_path / "bomb.tar.gz", _raw_members("dataset/") + members)
    assert archive.stat().st_size < LIMIT // 10  # small on disk, 20 MiB inside
    with pytest.raises(DownloadError) as info:
        prepare_robobarista(path=archive, dest_dir=tmp_path / "raw", max_bytes=LIMIT)
    message = str(info.value)
    assert str(archive) in message and "data.max_extract_bytes" in message and str(LIMIT) in message
    if kind == "zip":
        with zipfile.ZipFile(archive) as zf:
            claimed = sum(i.file_size for i in zf.infolist())
    else:
        with tarfile.open(archive) as tf:
            claimed = sum(m.size for m in tf.getmembers())
    assert f"{claimed} bytes of files" in message  # what its headers claim, the bomb last
    assert {p.name for p in tmp_path.iterdir()} == {archive.name}


def _lie_about_size(archive: Path, member: str, claimed: int) -> None:
    """Rewrite the central directory's uncompressed size of ``member`` to ``claimed``."""
    data = bytearray(archive.read_bytes())
    with zipfile.ZipFile(archive) as zf:
        info = zf.getinfo(member)
    entry = data.index(b"PK\x01\x02")  # the first central directory entry
    while True:  # the central directory entry whose name is ``member``
        name_len = int.from_bytes(data[entry + 28 : entry + 30], "little")
        if bytes(data[entry + 46 : entry + 46 + name_len]) == member.encode():
            break
        entry = data.index(b"PK\x01\x02", entry + 4)
    assert int.from_bytes(data[entry + 24 : entry + 28], "little") == info.file_size
    data[entry + 24 : entry + 28] = claimed.to_bytes(4, "little")
    archive.write_bytes(bytes(data))


def test_a_zip_whose_header_understates_a_size_is_refused(tmp_path):
    archive = _zip_bomb(tmp_path / "liar.zip")
    _lie_about_size(archive, "dataset/obj001/pointcloud_obj001_part1", 100)
    with zipfile.ZipFile(archive) as zf:
        assert sum(i.file_size for i in zf.infolist()) < LIMIT  # the headers pass the limit
    with pytest.raises(DownloadError) as info:
        prepare_robobarista(path=archive, dest_dir=tmp_path / "raw", max_bytes=LIMIT)
    assert str(archive) in str(info.value)
    assert {p.name for p in tmp_path.iterdir()} == {archive.name}


def test_bytes_written_past_the_limit_are_refused_whatever_the_header_said():
    budget = download._Budget("a.zip", max_bytes=1000, max_members=None)
    budget.add("big", 100)  # what the header claims
    out = io.BytesIO()
    with pytest.raises(DownloadError) as info:
        download._copy_counted(io.BytesIO(bytes(5000)), out, "big", budget)
    assert "data.max_extract_bytes" in str(info.value) and "claimed 100" in str(info.value)
    assert len(out.getvalue()) <= 1000  # refused before the chunk past the limit is written


@pytest.mark.parametrize("kind", ["zip", "tar.gz"])
def test_an_archive_of_too_many_members_is_refused(tmp_path, kind):
    members = _raw_members() + [(f"obj001/user_input/extra{i}", "file", b"x") for i in range(30)]
    archive = (_zip if kind == "zip" else _tar)(tmp_path / f"many.{kind}", members)
    prepare_robobarista(path=archive, dest_dir=tmp_path / "raw", max_members=len(members))  # at the limit
    with pytest.raises(DownloadError) as info:
        prepare_robobarista(path=archive, dest_dir=tmp_path / "raw2", max_members=10)
    assert str(archive) in str(info.value) and "more than 10 entries (data.max_members)" in str(info.value)
    assert not (tmp_path / "raw2").exists()


def test_what_a_killed_run_left_beside_the_destination_is_removed(tmp_path):
    stale = [".raw.staging.abc123", ".raw.extract.x_9", ".raw.download.q", ".raw.k2j3.tmp"]
    kept = [".raw2.staging.abc", "raw.staging.notadot", ".other.extract.z", ".raw.old"]
    for name in stale + kept:
        (tmp_path / name / "raw").mkdir(parents=True)
        (tmp_path / name / "raw" / "big").write_bytes(b"left by a killed run")
    (tmp_path / ".raw.file.tmp").write_bytes(b"a temporary file")
    archive = _tar(tmp_path / "robobarista.tar.gz", _raw_members())
    _check_raw(prepare_robobarista(path=archive, dest_dir=tmp_path / "raw"))
    assert {p.name for p in tmp_path.iterdir()} == {"raw", archive.name, *kept}


def test_the_limits_come_from_the_config(tmp_path):
    """The stage's config keys reach the library: download's folder copy and preprocess's reader."""
    src = _raw_folder(tmp_path / "copy")
    overrides = [f"paths.root={tmp_path}", "data=robobarista", f"data.path={src}"]
    data = validate(compose_config("download", [*overrides, "data.max_members=3"])).data
    with pytest.raises(DownloadError, match=r"more than 3 entries \(data.max_members\)"):
        acquire(data, 0, tmp_path / "raw", progress=False)
    data = validate(compose_config("download", [*overrides, "data.max_extract_bytes=10"])).data
    with pytest.raises(DownloadError, match=r"over the limit of 10 \(data.max_extract_bytes\)"):
        acquire(data, 0, tmp_path / "raw", progress=False)
    c = validate(compose_config("preprocess", [*overrides, "data.max_file_bytes=10"]))
    with pytest.raises(DataFormatError, match=r"over the limit of 10 bytes .*\(data.max_file_bytes\)"):
        process(c.data, src, settings(c.preprocess, c.data, c.seed))
