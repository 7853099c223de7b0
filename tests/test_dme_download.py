"""data=dme_npy without a local copy: the four export files downloaded from a local HTTP server
(127.0.0.1, a thread stopped by the test) laid out like GitHub's raw file host, each
sha256-checked; nothing here reaches the internet."""

from __future__ import annotations

import dataclasses
import http.server
import threading
import urllib.request
from pathlib import Path

import numpy as np
import pytest

from trajsynth.config import validate
from trajsynth.data.dme_npy import DME_FILES, DME_SHA256, dme_urls, download_dme_npy, load_dme_npy
from trajsynth.data.download import sha256_file
from trajsynth.data.sources import acquire, check_source, dme_downloads
from trajsynth.errors import ConfigError, DownloadError
from trajsynth.io import MANIFEST
from trajsynth.paths import DME_EXPORT_DIR

from .helpers.project import compose_config
from .test_dme_npy import EXPECTED_PAIR, write_export

REPO, COMMIT, FOLDER = "someone/Some_Repo", "0123456789abcdef0123456789abcdef01234567", "Processed_data"


class _Handler(http.server.SimpleHTTPRequestHandler):
    """Serves the server's folder; records every request path; ``/short/*`` breaks off mid-body."""

    def do_GET(self):  # noqa: N802 - the http.server name
        self.server.requests.append(self.path)
        if self.path.startswith("/short/"):
            self.send_response(200)
            self.send_header("Content-Length", "100000")
            self.end_headers()
            self.wfile.write(b"\x93NUMPY" + b"0" * 100)  # then the connection closes
            self.close_connection = True
            return
        super().do_GET()

    def log_message(self, *args):  # keep the test output quiet
        pass


@pytest.fixture
def server(tmp_path):
    """(base URL, folder it serves, list of request paths) of a server on 127.0.0.1."""
    root = tmp_path / "www"
    root.mkdir()
    httpd = http.server.ThreadingHTTPServer(("127.0.0.1", 0), lambda *a, **kw: _Handler(*a, directory=str(root), **kw))
    httpd.requests = []
    thread = threading.Thread(target=httpd.serve_forever, daemon=True)
    thread.start()
    try:
        yield f"http://127.0.0.1:{httpd.server_address[1]}", root, httpd.requests
    finally:
        httpd.shutdown()
        httpd.server_close()
        thread.join(timeout=10)


@pytest.fixture
def published(tmp_path, server):
    """A fabricated export, served at <base>/<repo>/<commit>/<folder>/, and its checksums."""
    base, root, requests = server
    src, _ = write_export(tmp_path / "src")
    served = root / REPO / COMMIT / FOLDER
    served.mkdir(parents=True)
    for name in DME_FILES.values():
        (served / name).write_bytes((src / name).read_bytes())
    checksums = {name: sha256_file(src / name) for name in DME_FILES.values()}
    return base, src, served, checksums, requests


def _data(base, checksums, path=None):
    """The project's dme_npy config (conf/data/dme_npy.yaml), pointed at the local server."""
    c = validate(compose_config("download", ["data=dme_npy"]))
    return dataclasses.replace(
        c.data,
        path=path,
        file_sha256=dict(checksums),
        dme_repo=REPO,
        dme_commit=COMMIT,
        dme_dir=FOLDER,
        dme_base_url=base,
    )


# what the download stage writes: the four arrays and the manifest of their sha256s preprocess checks
WRITTEN = sorted([*DME_FILES.values(), MANIFEST])


def _listing(folder: Path) -> list[str]:
    return sorted(p.name for p in folder.iterdir())


def test_download_gives_the_same_folder_as_the_local_import(tmp_path, published):
    base, src, _, checksums, requests = published
    downloaded = tmp_path / "downloaded" / "raw"
    summary = acquire(_data(base, checksums), 0, downloaded, progress=False)
    assert summary["downloaded"] == 1
    assert requests == [f"/{REPO}/{COMMIT}/{FOLDER}/{name}" for name in DME_FILES.values()]

    local = tmp_path / "local" / "raw"
    assert acquire(_data(base, checksums, path=str(src)), 0, local, progress=False)["downloaded"] == 0
    assert len(requests) == 4  # the local copy made no request
    assert _listing(downloaded) == _listing(local) == WRITTEN
    for name in DME_FILES.values():
        assert (downloaded / name).read_bytes() == (local / name).read_bytes()
    np.testing.assert_array_equal(load_dme_npy(downloaded).demo_pair, EXPECTED_PAIR)
    assert _listing(downloaded.parent) == ["raw"]  # no scratch folder or temporary left


def test_a_configured_folder_that_is_missing_is_downloaded(tmp_path, published):
    base, _, _, checksums, requests = published
    data = _data(base, checksums, path=str(tmp_path / "no-such-copy"))
    assert dme_downloads(data)
    check_source(data)  # not an error: it means download
    acquire(data, 0, tmp_path / "out" / "raw", progress=False)
    assert len(requests) == 4 and _listing(tmp_path / "out" / "raw") == WRITTEN


def test_checksum_mismatch_names_the_file_and_leaves_nothing(tmp_path, published):
    base, _, _, checksums, _ = published
    wrong = checksums | {"l_data_248.npy": "0" * 64}
    out = tmp_path / "out"
    out.mkdir()
    with pytest.raises(DownloadError) as info:
        acquire(_data(base, wrong), 0, out / "raw", progress=False)
    message = str(info.value)
    assert "l_data_248.npy" in message and "sha256 mismatch" in message
    assert f"{base}/{REPO}/{COMMIT}/{FOLDER}/l_data_248.npy" in message
    assert "\n" not in message
    assert list(out.iterdir()) == []  # no half-written file, no scratch folder


def test_a_failed_download_keeps_an_earlier_result(tmp_path, published):
    base, src, _, checksums, _ = published
    raw = tmp_path / "raw"
    acquire(_data(base, checksums, path=str(src)), 0, raw, progress=False)
    before = {name: sha256_file(raw / name) for name in DME_FILES.values()}
    with pytest.raises(DownloadError, match="traj_data_1225.npy"):
        acquire(_data(base, checksums | {"traj_data_1225.npy": "1" * 64}), 0, raw, progress=False)
    assert {name: sha256_file(raw / name) for name in DME_FILES.values()} == before
    assert _listing(tmp_path) == sorted(["raw", "src", "www"])


def test_404_names_the_url(tmp_path, published):
    base, _, served, checksums, _ = published
    (served / "pc_data_248.npy").unlink()
    out = tmp_path / "out"
    with pytest.raises(DownloadError) as info:
        acquire(_data(base, checksums), 0, out / "raw", progress=False)
    message = str(info.value)
    assert f"{base}/{REPO}/{COMMIT}/{FOLDER}/pc_data_248.npy" in message and "404" in message
    assert "pc_data_248.npy" in message.split(":")[0]  # the file is named first
    assert list(out.iterdir()) == []


def test_a_connection_broken_mid_file_leaves_nothing(tmp_path, server):
    base, _, _ = server
    urls = {name: f"{base}/short/{name}" for name in DME_FILES.values()}
    out = tmp_path / "out"
    expected = "traj_data_1225.npy: .*/short/traj_data_1225.npy: incomplete download: got 106 of 100000 bytes"
    with pytest.raises(DownloadError, match=expected):
        download_dme_npy(out / "raw", urls, DME_SHA256, progress=False)
    assert list(out.iterdir()) == []


def test_an_existing_local_copy_makes_no_network_call(tmp_path, published, monkeypatch):
    base, src, _, checksums, requests = published

    def no_network(*args, **kwargs):
        raise AssertionError("a network call was made")

    monkeypatch.setattr(urllib.request, "urlopen", no_network)
    data = _data("http://192.0.2.1", checksums, path=str(src))  # unroutable (TEST-NET-1), never asked
    assert not dme_downloads(data)
    acquire(data, 0, tmp_path / "raw", progress=False)
    assert requests == [] and _listing(tmp_path / "raw") == WRITTEN


def test_the_project_config_pins_the_public_repository():
    c = validate(compose_config("download", ["data=dme_npy", "data.path=null"]))
    d = c.data
    assert (d.dme_repo, d.dme_commit, d.dme_dir) == (
        "cjerry1243/Deep_Multimodal_Embedding",
        "5cb42497eaf5027da10b053dbd9c2c6b1e452545",
        "Processed_data",
    )
    assert d.file_sha256 == DME_SHA256
    check_source(d)  # valid download settings, no network call
    assert dme_urls(d.dme_base_url, d.dme_repo, d.dme_commit, d.dme_dir)["l_data_248.npy"] == (
        "https://raw.githubusercontent.com/cjerry1243/Deep_Multimodal_Embedding/"
        "5cb42497eaf5027da10b053dbd9c2c6b1e452545/Processed_data/l_data_248.npy"
    )


@pytest.mark.parametrize(
    "field, value, key",
    [
        ("dme_commit", None, "data.dme_commit"),
        ("dme_repo", None, "data.dme_repo"),
        ("dme_base_url", None, "data.dme_base_url"),
        ("file_sha256", {}, "data.file_sha256"),
    ],
)
def test_validate_needs_the_download_settings_without_a_path(field, value, key):
    c = validate(compose_config("download", ["data=dme_npy", "data.path=null"]))
    c.data = dataclasses.replace(c.data, **{field: value})
    with pytest.raises(ConfigError) as err:
        validate(c)
    assert err.value.key == key


@pytest.mark.parametrize(
    "field, value, key",
    [
        ("dme_commit", "master", "data.dme_commit"),
        ("dme_repo", "not a repo", "data.dme_repo"),
        ("dme_base_url", "ftp://mirror.invalid", "data.dme_base_url"),
        ("file_sha256", {"traj_data_1225.npy": "0" * 64}, "data.file_sha256.l_data_1225.npy"),
    ],
)
def test_bad_download_settings_fail_before_any_work(tmp_path, field, value, key):
    data = dataclasses.replace(
        _data("http://127.0.0.1:9", DME_SHA256, path=str(tmp_path / "missing")), **{field: value}
    )
    with pytest.raises(ConfigError) as err:
        acquire(data, 0, tmp_path / "raw", progress=False)
    assert err.value.key == key and not (tmp_path / "raw").exists()


def test_a_path_that_is_a_file_is_refused(tmp_path):
    (tmp_path / "export.npy").write_bytes(b"")
    with pytest.raises(ConfigError) as err:
        check_source(_data("http://127.0.0.1:9", DME_SHA256, path=str(tmp_path / "export.npy")))
    assert err.value.key == "data.path"


@pytest.mark.real_data
@pytest.mark.skipif(not DME_EXPORT_DIR.exists(), reason="real DME export not available")
def test_the_real_export_served_locally_downloads_like_the_local_copy(tmp_path, server):
    base, root, requests = server
    served = root / "cjerry1243/Deep_Multimodal_Embedding/5cb42497eaf5027da10b053dbd9c2c6b1e452545/Processed_data"
    served.mkdir(parents=True)
    for name in DME_FILES.values():
        (served / name).write_bytes((DME_EXPORT_DIR / name).read_bytes())
    c = validate(compose_config("download", ["data=dme_npy", "data.path=null", f"data.dme_base_url={base}"]))
    acquire(c.data, 0, tmp_path / "raw", progress=False)
    assert len(requests) == 4
    assert {name: sha256_file(tmp_path / "raw" / name) for name in DME_FILES.values()} == DME_SHA256
