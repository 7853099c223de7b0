"""The DME export reader: the README's pair walk on fabricated files, every refusal, the real
export's counts and checksums (skipped when absent) and their twin on a fabricated export
written like it (tests/helpers/dme_export.py), and fuzzing of the .npy bytes."""

from __future__ import annotations

import io
import os
import threading

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

from trajsynth.data.dme_npy import DME_FILES, DME_SHA256, import_dme_npy, load_dme_npy
from trajsynth.errors import DataFormatError, DownloadError
from trajsynth.paths import DME_EXPORT_DIR

from .helpers.dme_export import export_checksums, fabricate_export, random_trajectories, save_export

V, G = 6, 8
# five instructions as bag-of-words rows
A, B, C, D, E = (np.eye(V)[i] * (i + 1) for i in range(5))
PAIR_LANG = np.stack([A, B, B, C, D, A])  # pair 2 repeats its neighbour's instruction; pair 4 gets no demo
DEMO_LANG = np.stack([A, A, B, B, B, C, A, A])
EXPECTED_PAIR = [0, 0, 1, 1, 1, 3, 5, 5]  # the walk: first pair >= the previous one with equal words


def write_export(folder, traj=None, demo_lang=DEMO_LANG, pair_lang=PAIR_LANG, pair_pc=None, flat=True):
    """The small export above (8 demonstrations, 6 pairs) in ``folder``; (folder, traj)."""
    rng = np.random.default_rng(0)
    traj = random_trajectories(len(demo_lang), rng) if traj is None else traj
    pair_pc = rng.uniform(0, 2, (len(pair_lang), G)) if pair_pc is None else pair_pc
    return save_export(folder, traj, demo_lang, pair_lang, pair_pc, flat=flat), traj


def test_walk_assigns_demos_to_pairs(tmp_path):
    folder, traj = write_export(tmp_path / "dme")
    export = load_dme_npy(folder)
    np.testing.assert_array_equal(export.demo_pair, EXPECTED_PAIR)
    np.testing.assert_array_equal(export.demos_per_pair, [2, 3, 0, 1, 0, 2])
    np.testing.assert_array_equal(export.pairs_without_demos, [2, 4])
    assert export.traj.shape == (8, 15, 10) and export.traj.dtype == np.float64
    np.testing.assert_allclose(export.traj, traj)
    np.testing.assert_array_equal(export.pair_lang, PAIR_LANG)
    assert export.pair_pc.shape == (6, G)


def test_three_dimensional_traj_is_accepted(tmp_path):
    folder, traj = write_export(tmp_path / "dme", flat=False)
    np.testing.assert_allclose(load_dme_npy(folder).traj, traj)


def test_demo_without_a_pair_names_its_row(tmp_path):
    for demo_lang, row in [(np.stack([A, A, B, E]), 3), (np.stack([A, C, B]), 2)]:  # unknown words; order broken
        folder, _ = write_export(tmp_path / f"dme{row}", demo_lang=demo_lang)
        with pytest.raises(DataFormatError) as info:
            load_dme_npy(folder)
        assert info.value.path == str(folder / "l_data_1225.npy") and f"row {row}" in info.value.reason


def test_quaternions_normalised_within_tolerance_refused_beyond(tmp_path):
    traj = random_trajectories(8, np.random.default_rng(1))
    traj[3, 7, 6:] *= 1.005
    folder, _ = write_export(tmp_path / "ok", traj=traj)
    np.testing.assert_allclose(np.linalg.norm(load_dme_npy(folder).traj[..., 6:], axis=-1), 1.0)
    traj[3, 7, 6:] *= 1.05
    folder, _ = write_export(tmp_path / "bad", traj=traj)
    with pytest.raises(DataFormatError, match="row 3, waypoint 7: quaternion norm") as info:
        load_dme_npy(folder)
    assert info.value.path == str(folder / "traj_data_1225.npy")


@pytest.mark.parametrize("gripper", [[0, 0, 0], [1, 1, 0], [0.5, 0.5, 0]])
def test_gripper_must_be_one_hot(tmp_path, gripper):
    traj = random_trajectories(8, np.random.default_rng(2))
    traj[5, 2, :3] = gripper
    folder, _ = write_export(tmp_path / "dme", traj=traj)
    with pytest.raises(DataFormatError, match="row 5, waypoint 2: gripper"):
        load_dme_npy(folder)


@pytest.mark.parametrize("key", list(DME_FILES))
def test_nan_names_file_and_row(tmp_path, key):
    folder, traj = write_export(tmp_path / "dme")
    arrays = {"traj": traj.reshape(8, -1), "traj_lang": DEMO_LANG, "pair_lang": PAIR_LANG, "pair_pc": np.ones((6, G))}
    bad = arrays[key].copy()
    bad[4, 1] = np.nan
    np.save(folder / DME_FILES[key], bad)
    with pytest.raises(DataFormatError) as info:
        load_dme_npy(folder)
    assert info.value.path == str(folder / DME_FILES[key]) and "row 4" in info.value.reason


BAD_SHAPES = [
    ("traj", np.zeros((8, 149)), "shape"),
    ("traj", np.zeros((8, 15, 9)), "shape"),
    ("traj", np.zeros(1200), "dimensions"),
    ("traj_lang", np.zeros((7, V)), "7 rows"),
    ("pair_lang", np.zeros((6, V + 1)), "columns"),
    ("pair_pc", np.zeros((5, G)), "5 rows"),
    ("pair_pc", np.zeros((6, G, 1)), "dimensions"),
    ("pair_pc", np.zeros((0, G)), "empty"),
    ("pair_pc", np.zeros((6, 0)), "empty"),
    ("pair_lang", np.array([["a"] * V] * 6), "dtype"),
    ("pair_pc", np.zeros((6, G), dtype=complex), "dtype"),
    ("pair_pc", np.array([[None] * G] * 6, dtype=object), "readable"),  # pickled: refused unread
]


@pytest.mark.parametrize("key, array, reason", BAD_SHAPES)
def test_wrong_shapes_and_dtypes(tmp_path, key, array, reason):
    folder, _ = write_export(tmp_path / "dme")
    np.save(folder / DME_FILES[key], array, allow_pickle=True)
    with pytest.raises(DataFormatError, match=reason) as info:
        load_dme_npy(folder)
    assert info.value.path == str(folder / DME_FILES[key])


def test_missing_file(tmp_path):
    folder, _ = write_export(tmp_path / "dme")
    (folder / "pc_data_248.npy").unlink()
    with pytest.raises(DataFormatError, match="missing") as info:
        load_dme_npy(folder)
    assert info.value.path == str(folder / "pc_data_248.npy")


def test_import_copies_checked_files(tmp_path):
    src, _ = write_export(tmp_path / "src")
    dest = import_dme_npy(src, tmp_path / "dest", sha256=export_checksums(src))
    assert sorted(p.name for p in dest.iterdir()) == sorted(DME_FILES.values())
    assert export_checksums(dest) == export_checksums(src)
    np.testing.assert_array_equal(load_dme_npy(dest).demo_pair, EXPECTED_PAIR)


def test_import_refuses_checksum_mismatch_and_missing_files(tmp_path):
    src, _ = write_export(tmp_path / "src")
    wrong = export_checksums(src) | {"l_data_248.npy": "0" * 64}
    with pytest.raises(DownloadError, match="l_data_248.npy: sha256 mismatch"):
        import_dme_npy(src, tmp_path / "dest", sha256=wrong)
    with pytest.raises(DownloadError, match="traj_data_1225.npy"):  # fabricated files vs the real checksums
        import_dme_npy(src, tmp_path / "dest")
    (src / "pc_data_248.npy").unlink()
    with pytest.raises(DownloadError, match="pc_data_248.npy: missing"):
        import_dme_npy(src, tmp_path / "dest", sha256=None)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["src"]  # nothing half-written


def test_import_refuses_files_that_do_not_load(tmp_path):
    src, _ = write_export(tmp_path / "src", pair_pc=np.zeros((5, G)))
    with pytest.raises(DataFormatError, match="5 rows"):
        import_dme_npy(src, tmp_path / "dest", sha256=None)
    assert not (tmp_path / "dest").exists()


@pytest.mark.parametrize("kind", ["link outside", "fifo", "link to /dev/zero"])
def test_import_reads_nothing_outside_the_folder_and_no_special_file(tmp_path, kind):
    src, _ = write_export(tmp_path / "src")
    elsewhere, _ = write_export(tmp_path / "elsewhere")  # a loadable file: only the link gives it away
    path = src / "pc_data_248.npy"
    path.unlink()
    if kind == "fifo":
        os.mkfifo(path)
    else:
        path.symlink_to(elsewhere / path.name if kind == "link outside" else "/dev/zero")
    outcome: list = []

    def run() -> None:
        try:
            import_dme_npy(src, tmp_path / "dest", sha256=None)
        except DownloadError as e:
            outcome.append(str(e))

    worker = threading.Thread(target=run, daemon=True)
    worker.start()
    worker.join(timeout=10)
    assert not worker.is_alive(), "the import blocked on a fifo or a device"
    assert len(outcome) == 1 and outcome[0].startswith(f"{path}: refused")
    assert ("fifo, device or socket" if kind == "fifo" else "outside") in outcome[0]
    assert not (tmp_path / "dest").exists()


@pytest.mark.real_data
@pytest.mark.skipif(not DME_EXPORT_DIR.exists(), reason="real DME export not available")
def test_real_export(tmp_path):
    assert export_checksums(DME_EXPORT_DIR) == DME_SHA256
    export = load_dme_npy(DME_EXPORT_DIR)
    counts = export.demos_per_pair
    assert export.traj.shape == (1225, 15, 10) and export.pair_lang.shape == (248, 250)
    assert export.pair_pc.shape == (248, 1000)
    assert len(export.demo_pair) == 1225 and (counts > 0).sum() == 244 and len(export.pairs_without_demos) == 4
    assert counts[counts > 0].min() == 2 and counts.max() == 11
    assert np.all(np.diff(export.demo_pair) >= 0)
    # the README's three pairs that share their neighbour's instruction get nothing of their own
    for first, second in [(42, 43), (149, 150), (235, 236)]:
        np.testing.assert_array_equal(export.pair_lang[first], export.pair_lang[second])
        assert counts[first] > 0 and counts[second] == 0
    dest = import_dme_npy(DME_EXPORT_DIR, tmp_path / "dme")
    assert export_checksums(dest) == DME_SHA256


def test_export_like_fabricated_export(tmp_path):
    """test_real_export's checks on a fabricated export written like the real one: files named
    traj_data_1225.npy etc. whatever their row counts, (D, 150) float64 trajectories, pairs that
    share their neighbour's instruction, pairs without demonstrations; then imported with its
    own checksums (the real ones would refuse it)."""
    per_pair = [2, 3, 0, 4, 2, 5, 0, 2, 3, 2, 2, 0]
    repeats = (4, 10)  # pair 4 repeats pair 3's instruction, pair 10 pair 9's
    fab = fabricate_export(tmp_path / "fab", per_pair, repeats_previous=repeats, vocabulary=9, grid=27, seed=3)
    assert export_checksums(fab.folder) == fab.checksums != DME_SHA256
    export = load_dme_npy(fab.folder)
    n_demos = sum(per_pair)
    assert export.traj.shape == (n_demos, 15, 10) and export.pair_lang.shape == (12, 9)
    assert export.pair_pc.shape == (12, 27)
    np.testing.assert_allclose(export.traj, fab.traj, rtol=0, atol=1e-15)
    np.testing.assert_array_equal(export.demo_pair, fab.demo_pair)
    counts = export.demos_per_pair
    np.testing.assert_array_equal(counts, [2, 3, 0, 6, 0, 5, 0, 2, 3, 4, 0, 0])
    np.testing.assert_array_equal(export.pairs_without_demos, [2, 4, 6, 10, 11])
    assert np.all(np.diff(export.demo_pair) >= 0)
    for first, second in [(3, 4), (9, 10)]:
        np.testing.assert_array_equal(export.pair_lang[first], export.pair_lang[second])
        assert counts[first] > 0 and counts[second] == 0
    with pytest.raises(DownloadError, match="traj_data_1225.npy: sha256 mismatch"):
        import_dme_npy(fab.folder, tmp_path / "refused")  # the pinned real checksums
    dest = import_dme_npy(fab.folder, tmp_path / "dme", sha256=fab.checksums)
    assert export_checksums(dest) == fab.checksums
    np.testing.assert_array_equal(load_dme_npy(dest).demo_pair, fab.demo_pair)


# --------------------------------------------------------------------------- fuzzing


def _npy_bytes(array) -> bytes:
    buffer = io.BytesIO()
    np.save(buffer, array)
    return buffer.getvalue()


VALID_PC = _npy_bytes(np.ones((6, G)))
mutated_npy = st.lists(st.tuples(st.integers(0, len(VALID_PC) - 1), st.integers(0, 255)), min_size=1, max_size=6).map(
    lambda edits: bytes(_apply(VALID_PC, edits))
)


def _apply(data: bytes, edits) -> bytearray:
    out = bytearray(data)
    for position, value in edits:
        out[position] = value
    return out


header_edits = st.lists(
    st.tuples(st.integers(0, 127), st.sampled_from(b"0123456789(),' <>fiuSOb|:{}")), min_size=1, max_size=4
)
small_arrays = hnp.arrays(
    dtype=st.one_of(hnp.floating_dtypes(), hnp.integer_dtypes(), hnp.boolean_dtypes(), hnp.byte_string_dtypes()),
    shape=hnp.array_shapes(min_dims=1, max_dims=3, min_side=0, max_side=10),
).map(_npy_bytes)
npy_bytes = st.one_of(
    st.binary(max_size=300),
    mutated_npy,
    header_edits.map(lambda edits: bytes(_apply(VALID_PC, edits))),
    small_arrays,
)


@settings(max_examples=200, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(data=npy_bytes, key=st.sampled_from(list(DME_FILES)))
def test_fuzz_load_dme_npy(tmp_path_factory, data, key):
    folder = tmp_path_factory.getbasetemp() / "fuzz_dme"
    if not folder.exists():
        write_export(folder, pair_pc=np.ones((6, G)))
    path = folder / DME_FILES[key]
    good = path.read_bytes()
    path.write_bytes(data)
    try:
        export = load_dme_npy(folder)
    except DataFormatError as e:
        # the damaged file is named: as the error's file, or, for two files that disagree (6 columns
        # in the pairs' file, 1 in the demonstrations'), in the message beside the other one
        assert e.path == str(path) or path.name in str(e), str(e)
    else:
        assert len(export.demo_pair) == len(export.traj) and (export.demo_pair >= 0).all()
        assert np.isfinite(export.traj).all()
    finally:
        path.write_bytes(good)
