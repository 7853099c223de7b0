"""Grammar tests for every reader of raw data: the characters and forms each format forbids are
refused with one line naming the file (and the line, where the format has lines), and the forms
it allows still parse. The formats: spec/robobarista.md ("On-disk layout") for demonstrations,
point clouds, manuals, user_input files and folds.json; the export's README for its .npy files."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from tests.helpers.dme_export import fabricate_export
from trajsynth.data.dme_npy import DME_FILES, load_dme_npy
from trajsynth.data.raw_reader import parse_demonstration, read_folds, read_point_cloud, read_user_input
from trajsynth.errors import DataFormatError

WAYPOINT = "[0.1, 0.2, 0.3, 0, 0, 0, 1]"


def refusal(read, path: Path, named: Path | None = None) -> DataFormatError:
    """The DataFormatError ``read(path)`` raises: one line, naming ``named`` (default ``path``)."""
    with pytest.raises(DataFormatError) as info:
        read(path)
    assert "\n" not in str(info.value), "one line"
    assert info.value.path == str(named or path)
    return info.value


def demo(tmp_path: Path, text: str) -> Path:
    path = tmp_path / "demo"
    path.write_bytes(text.encode("utf-8"))
    return path


# Characters outside printable ASCII, tab and LF/CRLF: str.strip() and str.split() would drop
# most of these silently around a number or a gripper word.
NOT_ASCII = [
    ("no-break space", "\u00a0"),
    ("em space", "\u2003"),
    ("ideographic space", "\u3000"),
    ("file separator", "\x1c"),
    ("unit separator", "\x1f"),
    ("next line (NEL)", "\x85"),
    ("vertical tab", "\x0b"),
    ("form feed", "\x0c"),
    ("NUL", "\x00"),
    ("zero-width space", "\u200b"),
    ("byte-order mark inside", "\ufeff"),
]


@pytest.mark.parametrize("name, char", NOT_ASCII, ids=[n for n, _ in NOT_ASCII])
def test_a_demonstration_refuses_characters_outside_ascii_naming_the_line(tmp_path, name, char):
    for text, line in (
        (f"open\n{WAYPOINT}\n[0.1, 0.2, 0.3{char}, 0, 0, 0, 1]\n", 3),  # beside a number
        (f"hold{char}0.3\n{WAYPOINT}\n{WAYPOINT}\n", 1),  # between a gripper word and its option
        (f"open\n{WAYPOINT}\n{WAYPOINT}{char}\n", 3),  # at the end of a line
    ):
        e = refusal(parse_demonstration, demo(tmp_path, text))
        assert e.line == line and f"U+{ord(char):04X}" in e.reason and "outside the format" in e.reason


@pytest.mark.parametrize("name, char", NOT_ASCII, ids=[n for n, _ in NOT_ASCII])
def test_a_point_cloud_refuses_characters_outside_ascii_naming_the_line(tmp_path, name, char):
    path = tmp_path / "pointcloud_obj001_1"
    path.write_text(f"0.1,0.2,0.3\n0.1,0.2,{char}0.3\n", encoding="utf-8")
    e = refusal(read_point_cloud, path)
    assert e.line == 2 and f"U+{ord(char):04X}" in e.reason


def test_a_lone_carriage_return_is_refused_and_crlf_is_a_line_end(tmp_path):
    e = refusal(parse_demonstration, demo(tmp_path, f"open\r{WAYPOINT}\n{WAYPOINT}\n"))
    assert e.line == 1 and "carriage return" in e.reason
    crlf = parse_demonstration(demo(tmp_path, f"open\r\n{WAYPOINT}\r\n{WAYPOINT}\r\n"))
    assert crlf.shape == (2, 10)
    cloud = tmp_path / "pointcloud_obj001_1"
    cloud.write_bytes(b"0.1,0.2,0.3\r\n0.4,0.5,0.6\r\n")
    np.testing.assert_array_equal(read_point_cloud(cloud), [[0.1, 0.2, 0.3], [0.4, 0.5, 0.6]])
    cloud.write_bytes(b"0.1,0.2,0.3\r0.4,0.5,0.6\n")
    assert refusal(read_point_cloud, cloud).line == 1


# Number forms Python's float() takes that the format's numbers (the public tool's Python float
# literals, ASCII digits) do not; each refused as "not a number", naming the line.
NOT_NUMBERS = ["1_0", "0x1", "0b1", "1e", "e5", "--1", "+-1", "1.2.3", ".", "1e5j", "٣", "３", "1,", "(1)", "'1'"]


@pytest.mark.parametrize("number", NOT_NUMBERS)
def test_number_forms_outside_the_grammar_are_refused(tmp_path, number):
    e = refusal(parse_demonstration, demo(tmp_path, f"open\n{WAYPOINT}\n[0.1, 0.2, {number}, 0, 0, 0, 1]\n"))
    assert e.line == 3
    path = tmp_path / "pointcloud_obj001_1"
    path.write_text(f"0.1,0.2,0.3\n0.1,0.2,{number}\n", encoding="utf-8")
    assert refusal(read_point_cloud, path).line == 2


@pytest.mark.parametrize("number", ["nan", "inf", "-Infinity", "1e400"])
def test_non_finite_numbers_are_refused_as_such(tmp_path, number):
    e = refusal(parse_demonstration, demo(tmp_path, f"open\n{WAYPOINT}\n[0.1, 0.2, {number}, 0, 0, 0, 1]\n"))
    assert e.line == 3 and "non-finite" in e.reason


@pytest.mark.parametrize("number, value", [("1.", 1.0), (".5", 0.5), ("+3", 3.0), ("-1e-2", -0.01), ("2.5E-1", 0.25)])
def test_the_forms_the_grammar_allows_still_parse(tmp_path, number, value):
    traj = parse_demonstration(demo(tmp_path, f"open\n{WAYPOINT}\n[0.1, 0.2,\t{number} , 0, 0, 0, 1]\n"))
    assert traj[1, 5] == value
    path = tmp_path / "pointcloud_obj001_1"
    path.write_text(f"0.1,0.2,0.3\n0.1, 0.2,\t{number}\n", encoding="ascii")
    assert read_point_cloud(path)[1, 2] == value


@pytest.mark.parametrize(
    "line, reason",
    [
        ("Hold", "unknown line"),  # the gripper words are lower case
        ("hold,0.3", "unknown line"),  # options are separated by blanks
        ("'hold", "unknown line"),  # unbalanced quotes
        ("hold x", "not a number"),
        ("(0.1, 0.2, 0.3, 0, 0, 0, 1)", "unknown line"),  # a waypoint is a list
        ("[[0.1, 0.2, 0.3, 0, 0, 0, 1]]", "not a number"),
        ("[0.1, 0.2, 0.3, 0, 0, 0, 1,]", "not a number"),  # a trailing comma leaves an empty item
        ("[0.1, 0.2, 0.3, 0, 0, 0, 1", "closing"),
        ("[0.1, 0.2, 0.3, 0, 0, 1]", "6 numbers"),
    ],
)
def test_demonstration_lines_outside_the_grammar(tmp_path, line, reason):
    e = refusal(parse_demonstration, demo(tmp_path, f"open\n{WAYPOINT}\n{line}\n{WAYPOINT}\n"))
    assert e.line == 3 and reason in e.reason


@pytest.mark.parametrize(
    "text, reason",
    [
        ("0.1;0.2;0.3", "not a number"),  # the separator is a comma
        ("0.1 0.2 0.3", "not a number"),
        ("0.1,0.2,0.3,", "not a number"),
        ("0.1,0.2", "column"),
        ("0.1,0.2,0.3 # a comment", "not a number"),  # no comments
    ],
)
def test_point_cloud_lines_outside_the_grammar(tmp_path, text, reason):
    path = tmp_path / "pointcloud_obj001_1"
    path.write_text(f"0.4,0.5,0.6\n{text}\n", encoding="ascii")
    e = refusal(read_point_cloud, path)
    assert e.line == 2 and reason in e.reason


@pytest.mark.parametrize(
    "data, reason",
    [
        ({"obj001": 1.0}, "not an integer"),
        ({"obj001": True}, "not an integer"),
        ({"obj001": "1"}, "not an integer"),
        ([["obj001", 1]], "expected an object"),
    ],
)
def test_folds_json_outside_the_grammar(tmp_path, data, reason):
    path = tmp_path / "folds.json"
    path.write_text(json.dumps(data))
    assert reason in refusal(read_folds, path).reason


@pytest.mark.parametrize("uuid", ["../x", "a/b", "a\\b", ".", "..", ""])
def test_a_user_input_uuid_must_be_a_plain_file_name(tmp_path, uuid):
    path = tmp_path / "user_input.yaml"
    path.write_text(json.dumps({"entries": {"e1": {"part": "1", "uuid": uuid}}}))
    assert "plain file name" in refusal(read_user_input, path).reason


@pytest.mark.parametrize(
    "dtype",
    ["float32", "float16", "int64", "uint8", "longdouble", ">f4"],
)
def test_an_export_file_must_be_float64_as_its_readme_says(tmp_path, dtype):
    fab = fabricate_export(tmp_path / "export", [2, 2, 3], vocabulary=6, grid=8, seed=1)
    path = fab.folder / DME_FILES["pair_pc"]
    np.save(path, np.round(fab.pair_pc).astype(dtype))
    assert "float64" in refusal(load_dme_npy, path.parent, named=path).reason


def test_an_export_file_in_either_byte_order_of_float64_is_read_alike(tmp_path):
    fab = fabricate_export(tmp_path / "export", [2, 2, 3], vocabulary=6, grid=8, seed=1)
    np.save(fab.folder / DME_FILES["pair_pc"], fab.pair_pc.astype(">f8"))
    np.testing.assert_array_equal(load_dme_npy(fab.folder).pair_pc, fab.pair_pc)
