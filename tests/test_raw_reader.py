"""The raw-layout reader: exact parses of a hand-written dataset, every refusal with its file and
line, the eval hole closed, and fuzzing that only ever gives a parse or a DataFormatError."""

from __future__ import annotations

import json
import os
import threading
import warnings
from pathlib import Path

import numpy as np
import pytest
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from trajsynth.data import raw_reader
from trajsynth.data.raw_reader import (
    SkippedDemoWarning,
    parse_demonstration,
    read_manual,
    read_point_cloud,
    read_raw_dataset,
    read_user_input,
)
from trajsynth.errors import DataFormatError

FUZZ = settings(max_examples=200, deadline=None, suppress_health_check=[HealthCheck.too_slow])

DEMO_A = (
    "\"open\"\n[0.1, 0.2, 0.3, 0, 0, 0, 1]\n'close'\n[0.4,0.5,0.6,0,0,1,0]\n"
    "hold 0.3 0.1\n[ 0.7 , 0.8 , 0.9 , 0 , 1 , 0 , 0 ]\n"
)
DEMO_A_ARRAY = np.array(
    [
        [1, 0, 0, 0.1, 0.2, 0.3, 0, 0, 0, 1],
        [0, 1, 0, 0.4, 0.5, 0.6, 0, 0, 1, 0],
        [0, 0, 1, 0.7, 0.8, 0.9, 0, 1, 0, 0],
    ],
    dtype=float,
)
DEMO_B = "close\r\n\r\n[-1e-2, 2.5E-1, +3, 1, 0, 0, 0]\r\n\r\n[.5, 0., -0.25, 1, 0, 0, 0]\r\n"
DEMO_B_ARRAY = np.array([[0, 1, 0, -0.01, 0.25, 3, 1, 0, 0, 0], [0, 1, 0, 0.5, 0, -0.25, 1, 0, 0, 0]], dtype=float)
GOOD_DEMO = "open\n[0, 0, 0, 0, 0, 0, 1]\n[0.1, 0, 0, 0, 0, 0, 1]\n"


def write(path: Path, text: str | bytes) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    if isinstance(text, bytes):
        path.write_bytes(text)
    else:
        path.write_bytes(text.encode("utf-8"))  # keep CRLF as written
    return path


def make_dataset(root: Path) -> Path:
    """Two objects, three parts, four pairs, five demonstrations."""
    write(root / "folds.json", json.dumps({"obj001": 1, "obj002": 2}))
    o1 = root / "obj001"
    write(o1 / "manual_a.yaml", 'steps:\n  - [part1, "pull the handle"]\n  - [part2, "press the button"]\n')
    write(o1 / "pointcloud_obj001_part1", "0.1,0.2,0.3\n0.4,0.5,0.6\n")
    write(o1 / "pointcloud_obj001_part2", "1,2,3,255,0,0\r\n\r\n4,5,6,0,255,0\r\n")
    write(
        o1 / "user_input" / "u1.yaml",
        "entries:\n"
        "  d1: {part: part1, uuid: aaa, user: alice, family: pull}\n"
        "  d2: {part: part2, uuid: bbb, step: 1, user: 7}\n"
        "  d5: {part: part1, uuid: eee, family: pull}\n",
    )
    write(o1 / "user_input" / "aaa", DEMO_A)
    write(o1 / "user_input" / "bbb", DEMO_B)
    write(o1 / "user_input" / "eee", GOOD_DEMO)
    o2 = root / "obj002"
    write(o2 / "manual_x.yaml", "steps:\n- [knob, turn the knob]\n- [knob, turn the knob back]\n")
    write(o2 / "pointcloud_obj002_knob", "0,0,0\n1,1,1\n2,2,2\n")
    write(
        o2 / "user_input" / "z.yaml",
        "entries:\n  d3: {part: knob, uuid: ccc, family: turn}\n"
        "  d4: {part: knob, uuid: ddd, step: 1, family: twist}\n",
    )
    write(o2 / "user_input" / "ccc", GOOD_DEMO)
    write(o2 / "user_input" / "ddd", GOOD_DEMO.replace("open", "hold 1 2 3"))
    return root


# --------------------------------------------------------------------------- good parses


def test_parse_quoted_unquoted_and_hold_options(tmp_path):
    np.testing.assert_allclose(parse_demonstration(write(tmp_path / "a", DEMO_A)), DEMO_A_ARRAY)


def test_parse_crlf_and_blank_lines(tmp_path):
    out = parse_demonstration(write(tmp_path / "b", DEMO_B))
    assert out.shape == (2, 10) and out.dtype == np.float64
    np.testing.assert_allclose(out, DEMO_B_ARRAY)


def test_gripper_action_applies_until_the_next_one(tmp_path):
    text = "open\n[0,0,0,0,0,0,1]\n[1,0,0,0,0,0,1]\n'hold'\n[2,0,0,0,0,0,1]\n"
    out = parse_demonstration(write(tmp_path / "d", text))
    np.testing.assert_array_equal(out[:, :3], [[1, 0, 0], [1, 0, 0], [0, 0, 1]])
    np.testing.assert_array_equal(out[:, 3], [0, 1, 2])


def test_quaternion_within_tolerance_is_normalised(tmp_path):
    text = "open\n[0,0,0, 0,0,0.6,0.8]\n[0,0,0, 0,0,0,1.009]\n"
    out = parse_demonstration(write(tmp_path / "q", text))
    np.testing.assert_allclose(np.linalg.norm(out[:, 6:], axis=1), 1.0, atol=1e-12)
    np.testing.assert_allclose(out[1, 6:], [0, 0, 0, 1])


def test_read_raw_dataset(tmp_path):
    ds = read_raw_dataset(make_dataset(tmp_path / "raw"), strict=False)
    assert ds.folds == {"obj001": 1, "obj002": 2}
    assert ds.skipped == []
    assert [(p.object_id, p.part_id, p.step, p.instruction) for p in ds.pairs] == [
        ("obj001", "part1", 0, "pull the handle"),
        ("obj001", "part2", 1, "press the button"),
        ("obj002", "knob", 0, "turn the knob"),
        ("obj002", "knob", 1, "turn the knob back"),
    ]
    # families: pair 0 has two demos that agree; pair 1 none; pairs 2/3 one each
    assert [p.family for p in ds.pairs] == ["pull", None, "turn", "twist"]
    clouds = {(c.object_id, c.part_id): c.points for c in ds.clouds}
    assert set(clouds) == {("obj001", "part1"), ("obj001", "part2"), ("obj002", "knob")}
    np.testing.assert_array_equal(clouds["obj001", "part1"], [[0.1, 0.2, 0.3], [0.4, 0.5, 0.6]])
    assert clouds["obj001", "part2"].shape == (2, 6)
    assert clouds["obj002", "knob"].shape == (3, 3)

    by_uuid = {d.uuid: d for d in ds.demos}
    assert [d.uuid for d in ds.demos] == ["aaa", "bbb", "eee", "ccc", "ddd"]
    assert (by_uuid["aaa"].step, by_uuid["aaa"].user, by_uuid["aaa"].family) == (0, "alice", "pull")
    assert (by_uuid["bbb"].step, by_uuid["bbb"].user) == (1, "7")
    assert (by_uuid["ccc"].step, by_uuid["ddd"].step) == (0, 1)  # first matching step vs explicit step
    np.testing.assert_allclose(by_uuid["aaa"].waypoints, DEMO_A_ARRAY)
    np.testing.assert_allclose(by_uuid["bbb"].waypoints, DEMO_B_ARRAY)
    np.testing.assert_array_equal(by_uuid["ddd"].waypoints[:, :3], [[0, 0, 1], [0, 0, 1]])
    assert by_uuid["aaa"].source_file == str(tmp_path / "raw" / "obj001" / "user_input" / "aaa")


def test_disagreeing_families_leave_the_pair_family_unknown(tmp_path):
    root = make_dataset(tmp_path / "raw")
    path = root / "obj001" / "user_input" / "u1.yaml"
    path.write_text(path.read_text().replace("uuid: eee, family: pull", "uuid: eee, family: push"))
    assert read_raw_dataset(root, strict=False).pairs[0].family is None


def test_folds_json_is_optional(tmp_path):
    root = make_dataset(tmp_path / "raw")
    (root / "folds.json").unlink()
    assert read_raw_dataset(root, strict=False).folds is None


# --------------------------------------------------------------------------- demonstration refusals

W = "[0, 0, 0, 0, 0, 0, 1]"
REFUSALS = [
    ("unknown line", f"open\n{W}\nfoo\n{W}\n", 3, "unknown line"),
    ("unknown gripper word", f"opened\n{W}\n{W}\n", 1, "unknown line"),
    ("non-numeric hold option", f"hold fast\n{W}\n{W}\n", 1, "not a number"),
    ("unmatched quotes", f"\"open'\n{W}\n{W}\n", 1, "unknown line"),
    ("too few numbers", f"open\n{W}\n[0, 0, 0, 0, 0, 1]\n", 3, "6 numbers"),
    ("too many numbers", f"open\n[0, 0, 0, 0, 0, 0, 0, 1]\n{W}\n", 2, "8 numbers"),
    ("empty brackets", f"open\n{W}\n[]\n", 3, "not a number"),
    ("unclosed bracket", f"open\n{W}\n[0, 0, 0, 0, 0, 0, 1\n", 3, "closing"),
    ("python-only number", f"open\n{W}\n[1_0, 0, 0, 0, 0, 0, 1]\n", 3, "not a number"),
    ("nan", f"open\n{W}\n[nan, 0, 0, 0, 0, 0, 1]\n", 3, "non-finite"),
    ("inf", f"open\n{W}\n[0, -inf, 0, 0, 0, 0, 1]\n", 3, "non-finite"),
    ("overflow to inf", f"open\n{W}\n[0, 0, 1e999, 0, 0, 0, 1]\n", 3, "non-finite"),
    ("waypoint before gripper", f"\n{W}\nopen\n{W}\n{W}\n", 2, "before any gripper"),
    ("zero quaternion", f"open\n{W}\n[0, 0, 0, 0, 0, 0, 0]\n", 3, "zero quaternion"),
    ("quaternion norm 1.02", f"open\n{W}\n[0, 0, 0, 0, 0, 0, 1.02]\n", 3, "norm"),
    ("quaternion norm 0.98", f"open\n[0, 0, 0, 0, 0, 0, 0.98]\n{W}\n", 2, "norm"),
    ("huge quaternion", f"open\n{W}\n[0, 0, 0, 1e308, 1e308, 0, 0]\n", 3, "norm"),
    ("one waypoint", f"open\n{W}\nclose\n", None, "1 waypoint"),
    ("empty file", "", None, "0 waypoint"),
    ("python code", f"open\n{W}\n[1, 2, __import__('os').getcwd(), 4, 5, 6, 7]\n", 3, "not a number"),
]


@pytest.mark.parametrize("text, line, reason", [r[1:] for r in REFUSALS], ids=[r[0] for r in REFUSALS])
def test_demo_refusals_name_file_and_line(tmp_path, text, line, reason):
    path = write(tmp_path / "demo", text)
    with pytest.raises(DataFormatError) as info:
        parse_demonstration(path)
    assert info.value.path == str(path)
    assert info.value.line == line
    assert reason in info.value.reason


def test_non_utf8_bytes_name_the_line(tmp_path):
    path = write(tmp_path / "demo", b"open\n" + W.encode() + b"\n\xff\xfe\n")
    with pytest.raises(DataFormatError) as info:
        parse_demonstration(path)
    assert (info.value.path, info.value.line) == (str(path), 3)
    assert "UTF-8" in info.value.reason


def test_eval_payload_is_refused_and_not_executed(tmp_path):
    sentinel = tmp_path / "pwned"
    payloads = [
        f"__import__('os').system('touch {sentinel}')",
        f"[1, 2, __import__('os').system('touch {sentinel}'), 4, 5, 6, 7]",
        f"\"open\"; __import__('os').system('touch {sentinel}')",
    ]
    for payload in payloads:
        path = write(tmp_path / "demo", f"open\n{W}\n{payload}\n{W}\n")
        with pytest.raises(DataFormatError) as info:
            parse_demonstration(path)
        assert (info.value.path, info.value.line) == (str(path), 3)
    assert not sentinel.exists()


# --------------------------------------------------------------------------- dataset-level refusals


def _break(root: Path, rel: str, old: str, new: str) -> Path:
    path = root / rel
    path.write_bytes(path.read_bytes().replace(old.encode(), new.encode()))
    return path


SKIPS = [
    # (file to edit, old, new, file named in the skip, line, reason)
    (
        "obj001/user_input/bbb",
        "[.5, 0., -0.25, 1, 0, 0, 0]",
        "[.5, 0., -0.25, 1, 0, 0]",
        "obj001/user_input/bbb",
        5,
        "6 numbers",
    ),
    ("obj001/user_input/u1.yaml", "uuid: bbb", "uuid: nofile", "obj001/user_input/u1.yaml", 3, "missing"),
    ("obj001/user_input/u1.yaml", "part: part2", "part: part9", "obj001/user_input/u1.yaml", 3, "step 1 is part"),
    (
        "obj002/user_input/z.yaml",
        "part: knob, uuid: ccc",
        "part: lid, uuid: ccc",
        "obj002/user_input/z.yaml",
        2,
        "no manual step",
    ),
    ("obj002/user_input/z.yaml", "step: 1", "step: 5", "obj002/user_input/z.yaml", 3, "not in the manual"),
]


@pytest.mark.parametrize("rel, old, new, named, line, reason", SKIPS)
def test_malformed_demo_is_skipped_or_raised_when_strict(tmp_path, rel, old, new, named, line, reason):
    root = make_dataset(tmp_path / "raw")
    _break(root, rel, old, new)
    with pytest.warns(SkippedDemoWarning, match=reason):
        ds = read_raw_dataset(root, strict=False)
    assert len(ds.demos) == 4 and len(ds.pairs) == 4
    assert ds.skipped == [{"file": str(root / named), "line": line, "reason": ds.skipped[0]["reason"]}]
    assert reason in ds.skipped[0]["reason"]
    with pytest.raises(DataFormatError) as info:
        read_raw_dataset(root, strict=True)
    assert (info.value.path, info.value.line) == (str(root / named), line)


FATAL = [
    # (file to edit, old, new, file named, line, reason) -- raised even when not strict
    ("obj001/manual_a.yaml", '"press the button"]', '"press the button"]]', "obj001/manual_a.yaml", 3, "invalid YAML"),
    ("obj001/manual_a.yaml", "[part2, ", "[", "obj001/manual_a.yaml", 3, "not [part_id, instruction]"),
    ("obj001/manual_a.yaml", "steps:", "stops:", "obj001/manual_a.yaml", 1, "'steps'"),
    ("obj002/user_input/z.yaml", "uuid: ccc, ", "", "obj002/user_input/z.yaml", 2, "'uuid'"),
    ("obj002/user_input/z.yaml", "uuid: ccc", "uuid: ../ccc", "obj002/user_input/z.yaml", 2, "plain file name"),
    ("obj002/user_input/z.yaml", "step: 1", "step: one", "obj002/user_input/z.yaml", 3, "'step'"),
    ("obj002/user_input/z.yaml", "family: turn}", "family: turn]", "obj002/user_input/z.yaml", 2, "invalid YAML"),
    ("obj002/user_input/z.yaml", "uuid: ccc", 'uuid: "ccc', "obj002/user_input/z.yaml", 4, "quoted scalar from line 2"),
    ("obj001/pointcloud_obj001_part2", "4,5,6,0,255,0", "4,5,6,0,255", "obj001/pointcloud_obj001_part2", 3, "columns"),
    ("obj001/pointcloud_obj001_part1", "0.4,0.5,0.6", "0.4,0.5,x", "obj001/pointcloud_obj001_part1", 2, "not a number"),
    ("obj001/pointcloud_obj001_part1", "0.4,0.5,0.6", "0.4,0.5", "obj001/pointcloud_obj001_part1", 2, "column"),
    ("obj001/pointcloud_obj001_part1", "0.4,0.5,0.6", "0.4,0.5,nan", "obj001/pointcloud_obj001_part1", 2, "non-finite"),
    ("folds.json", '"obj002": 2', '"obj002": 2,', "folds.json", 1, "invalid JSON"),
    ("folds.json", '"obj002": 2', '"obj002": "two"', "folds.json", None, "not an integer"),
]


@pytest.mark.parametrize("rel, old, new, named, line, reason", FATAL)
def test_malformed_files_raise_even_when_not_strict(tmp_path, rel, old, new, named, line, reason):
    root = make_dataset(tmp_path / "raw")
    _break(root, rel, old, new)
    with pytest.raises(DataFormatError) as info:
        read_raw_dataset(root, strict=False)
    assert (info.value.path, info.value.line) == (str(root / named), line)
    assert reason in info.value.reason


def test_manual_step_without_a_cloud_is_fatal(tmp_path):
    root = make_dataset(tmp_path / "raw")
    (root / "obj001" / "pointcloud_obj001_part2").unlink()
    with pytest.raises(DataFormatError) as info:
        read_raw_dataset(root, strict=False)
    assert (info.value.path, info.value.line) == (str(root / "obj001" / "manual_a.yaml"), 3)
    assert "pointcloud_obj001_part2" in info.value.reason


def test_non_utf8_yaml_and_csv_are_data_format_errors(tmp_path):
    root = make_dataset(tmp_path / "raw")
    for rel in ("obj001/manual_a.yaml", "obj001/user_input/u1.yaml", "obj002/pointcloud_obj002_knob"):
        path = root / rel
        good = path.read_bytes()
        path.write_bytes(good + b"\x80\n")
        with pytest.raises(DataFormatError) as info:
            read_raw_dataset(root, strict=False)
        assert info.value.path == str(path) and "UTF-8" in info.value.reason
        path.write_bytes(good)
    read_raw_dataset(root, strict=False)  # restored: reads again


# --------------------------------------------------------------------------- size limits, special files


@pytest.mark.parametrize(
    "rel, read",
    [
        ("obj002/pointcloud_obj002_knob", read_point_cloud),
        ("obj001/manual_a.yaml", read_manual),
        ("obj001/user_input/u1.yaml", read_user_input),
        ("obj001/user_input/aaa", parse_demonstration),
    ],
    ids=["cloud", "manual", "user_input", "demonstration"],
)
def test_a_file_over_the_limit_is_refused_by_its_size(tmp_path, rel, read):
    path = make_dataset(tmp_path / "raw") / rel
    size = path.stat().st_size
    read(path, size)  # at the limit: read
    with pytest.raises(DataFormatError) as info:
        read(path, size - 1)
    assert info.value.path == str(path) and info.value.line is None
    assert f"{size} bytes" in info.value.reason and str(size - 1) in info.value.reason
    assert "data.max_file_bytes" in info.value.reason and "\n" not in str(info.value)


def test_the_dataset_limit_reaches_every_file(tmp_path):
    root = make_dataset(tmp_path / "raw")
    cloud = write(root / "obj001" / "pointcloud_obj001_part2", "1,2,3,255,0,0\n" * 100)
    limit = cloud.stat().st_size - 1  # now the largest file: every other is under the limit
    assert all(p.stat().st_size <= limit for p in root.rglob("*") if p.is_file() and p != cloud)
    with pytest.raises(DataFormatError) as info:
        read_raw_dataset(root, strict=False, max_file_bytes=limit)
    assert info.value.path == str(cloud) and "data.max_file_bytes" in info.value.reason
    assert len(read_raw_dataset(root, strict=False, max_file_bytes=limit + 1).demos) == 5


def test_a_fifo_given_as_a_cloud_is_refused_without_blocking(tmp_path):
    fifo = tmp_path / "pointcloud_fifo"
    os.mkfifo(fifo)
    outcome: list = []

    def read() -> None:
        try:
            read_point_cloud(fifo)
        except DataFormatError as e:
            outcome.append(e)

    reader = threading.Thread(target=read, daemon=True)
    reader.start()
    reader.join(timeout=5)
    if reader.is_alive():  # unblock the reader so the test run can end
        with open(fifo, "wb"):
            pass
        pytest.fail("reading a fifo blocked")
    assert len(outcome) == 1 and "not a regular file" in outcome[0].reason


CLOUD = "0.1,0.2,0.3\r\n\r\n1,2,3\n  \t\n4,5,6\r\n"


@pytest.mark.parametrize("chunk", [1, 2, 3, 5, 7])
def test_the_streamed_cloud_check_agrees_across_chunk_edges(tmp_path, monkeypatch, chunk):
    monkeypatch.setattr(raw_reader, "READ_CHUNK_BYTES", chunk)
    monkeypatch.setattr(raw_reader, "CLOUD_CHUNK_ROWS", 2)  # the strict parser packs several blocks
    good = write(tmp_path / "good", "\ufeff" + CLOUD)  # blank-with-tab line: the strict parser reads it
    np.testing.assert_array_equal(read_point_cloud(good), [[0.1, 0.2, 0.3], [1, 2, 3], [4, 5, 6]])
    for text, line, reason in [
        (CLOUD.replace("\r\n1", "\r1"), 2, "carriage return"),  # a lone CR right at a chunk edge
        (CLOUD + "7,8,9\r", 6, "carriage return"),
        (CLOUD.replace("4,5", "4,\u00a05"), 5, "U+00A0"),
        (CLOUD.encode() + b"\xff\n", 6, "not UTF-8"),
    ]:
        with pytest.raises(DataFormatError) as info:
            read_point_cloud(write(tmp_path / "bad", text))
        assert info.value.line == line and reason in info.value.reason


# --------------------------------------------------------------------------- fuzzing

VALID_LINES = [
    "open",
    "close",
    "hold",
    '"open"',
    "'close'",
    "hold 0.3 0.1",
    "",
    "\r",
    "[0.1, 0.2, 0.3, 0, 0, 0, 1]",
    "[1,2,3,0.6,0,0,0.8]",
    "[0, 0, 0, 0, 0, 0, 1.005]",
]
demo_text = st.lists(st.one_of(st.sampled_from(VALID_LINES), st.text(max_size=40)), max_size=12).map("\n".join)


def _parse_or_format_error(fn, path: Path):
    try:
        return fn(path)
    except DataFormatError as e:
        assert e.path == str(path)
        return None


@FUZZ
@given(data=st.one_of(st.binary(max_size=400), demo_text.map(str.encode)))
def test_fuzz_parse_demonstration(tmp_path_factory, data):
    path = tmp_path_factory.getbasetemp() / "fuzz_demo"
    path.write_bytes(data)
    out = _parse_or_format_error(parse_demonstration, path)
    if out is not None:
        assert out.ndim == 2 and out.shape[1] == 10 and len(out) >= 2
        assert np.isfinite(out).all()
        np.testing.assert_allclose(np.linalg.norm(out[:, 6:], axis=1), 1.0)
        np.testing.assert_array_equal(out[:, :3].sum(axis=1), 1.0)


yaml_values = st.recursive(
    st.one_of(st.none(), st.booleans(), st.integers(), st.floats(allow_nan=True), st.text(max_size=10)),
    lambda inner: st.one_of(st.lists(inner, max_size=4), st.dictionaries(st.text(max_size=6), inner, max_size=4)),
    max_leaves=15,
)
structured_yaml = st.one_of(
    yaml_values,
    st.fixed_dictionaries({"steps": yaml_values}),
    st.fixed_dictionaries({"entries": yaml_values}),
    st.fixed_dictionaries(
        {
            "entries": st.dictionaries(
                st.text(max_size=4),
                st.dictionaries(st.sampled_from(["part", "uuid", "step", "user", "family"]), yaml_values, max_size=5),
                max_size=3,
            )
        }
    ),
    # nearly valid files, to reach past the first structure check
    st.fixed_dictionaries(
        {"steps": st.lists(st.lists(st.one_of(st.text(max_size=5), st.integers()), min_size=1, max_size=3), max_size=3)}
    ),
    st.fixed_dictionaries(
        {
            "entries": st.dictionaries(
                st.text(max_size=4),
                st.fixed_dictionaries(
                    {
                        "part": st.sampled_from(["knob", "lid", 3]),
                        "uuid": st.sampled_from(["ccc", "ddd", "../x", "nofile", 12]),
                    },
                    optional={
                        "step": st.one_of(st.none(), st.integers(-1, 3)),
                        "family": st.one_of(st.none(), st.text(max_size=3)),
                    },
                ),
                max_size=3,
            )
        }
    ),
).map(lambda v: yaml.safe_dump(v, allow_unicode=True))


@FUZZ
@given(text=st.one_of(st.text(max_size=300), structured_yaml))
def test_fuzz_yaml_readers(tmp_path_factory, text):
    path = tmp_path_factory.getbasetemp() / "fuzz.yaml"
    path.write_bytes(text.encode("utf-8", errors="surrogatepass"))
    steps = _parse_or_format_error(read_manual, path)
    if steps is not None:
        assert steps and all(isinstance(p, str) and isinstance(i, str) for p, i, _ in steps)
    entries = _parse_or_format_error(read_user_input, path)
    if entries is not None:
        assert all(isinstance(e["uuid"], str) and "/" not in e["uuid"] for e in entries)


@FUZZ
@given(text=st.one_of(st.text(max_size=300), structured_yaml), which=st.sampled_from(["manual", "user", "folds"]))
def test_fuzz_whole_dataset_with_one_bad_file(tmp_path_factory, text, which):
    root = tmp_path_factory.getbasetemp() / "fuzz_raw"
    if not root.exists():
        make_dataset(root)
    rel = {"manual": "obj002/manual_x.yaml", "user": "obj002/user_input/z.yaml", "folds": "folds.json"}[which]
    path = root / rel
    good = path.read_bytes()
    path.write_bytes(text.encode("utf-8", errors="surrogatepass"))
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", SkippedDemoWarning)
            read_raw_dataset(root, strict=False)
    except DataFormatError as e:
        assert Path(e.path).is_relative_to(root)
    finally:
        path.write_bytes(good)


number = st.one_of(st.floats(width=32).map(repr), st.integers(-5, 5).map(str), st.sampled_from(["", " ", "x", "1e999"]))
csv_text = st.lists(st.lists(number, min_size=0, max_size=7).map(",".join), max_size=8).map("\n".join)


@FUZZ
@given(text=st.one_of(st.text(max_size=300), csv_text))
def test_fuzz_point_cloud(tmp_path_factory, text):
    path = tmp_path_factory.getbasetemp() / "fuzz_cloud"
    path.write_bytes(text.encode("utf-8", errors="surrogatepass"))
    points = _parse_or_format_error(read_point_cloud, path)
    if points is not None:
        assert points.ndim == 2 and points.shape[0] >= 1 and points.shape[1] >= 3
        assert np.isfinite(points).all()
