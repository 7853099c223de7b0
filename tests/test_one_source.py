"""Values live only in the params files (params.yaml, pipelines/real/params.yaml): a class or
function that carries a params section into the library has no default of its own for a key of
that section, so a value cannot be changed in one place and silently kept in another.

The classes and functions that take a section are listed in HOMES; a dataclass anywhere in the
package whose fields restate three or more keys of one section must be listed too, so a new
copy of a section cannot appear unnoticed.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest
import yaml

from trajsynth.paths import ROOT

SRC = ROOT / "src" / "trajsynth"
PARAMS_FILES = ("params.yaml", "pipelines/real/params.yaml")

# (module file, class or function[.method]) -> the sections whose keys it takes ("" is the top level)
HOMES = {
    ("data/preprocess.py", "PreprocessSettings"): ("preprocess", "data", ""),
    ("data/features.py", "occupancy_grids"): ("preprocess",),
    ("data/groups.py", "export_groups"): ("evaluate.groups",),
    ("data/raw_reader.py", "read_raw_dataset"): ("data",),
    ("evaluation/folds.py", "FoldSettings"): ("evaluate", ""),
    ("generation/bundle.py", "DefaultDecoding"): ("package",),
    ("generation/bundle.py", "ModelBundle"): ("evaluate", "package"),
    ("inference/flow.py", "FlowGenerator"): ("evaluate.flow",),
    ("models/decoder.py", "TrajectoryDecoderConfig"): ("decoder", ""),
    ("models/decoder.py", "TrajectoryDecoder.loss"): ("",),  # alpha, beta, gamma of Equation 3-15
    ("models/encoder.py", "DMEEncoderConfig"): ("encoder",),
    ("models/flow.py", "FlowConfig"): ("evaluate.flow",),
    ("training/flow_training.py", "fit_flow"): ("evaluate.flow", ""),
}
# Dataclasses that share key names with a section but are not a copy of it (the guard below).
NOT_A_SECTION = {
    # a request's decoding: the same three words as an evaluate.decodings entry, and its start /
    # selection defaults are the thesis's decoding, the one every other answer is compared with
    ("inference/decoding.py", "Decoding"),
    # a generated answer: the options it was made with, recorded beside the trajectories
    ("generation/generate.py", "Generated"),
}


def sections() -> dict[str, set[str]]:
    """{section: its keys} over both params files ("" the top level; a list of dicts its items' keys)."""
    out: dict[str, set[str]] = {}

    def walk(node, name):
        if isinstance(node, list) and node and all(isinstance(x, dict) for x in node):
            for item in node:
                walk(item, name)
        elif isinstance(node, dict):
            keys = out.setdefault(name, set())
            for k, v in node.items():
                if k != "defaults":
                    keys.add(k)
                    walk(v, f"{name}.{k}".lstrip("."))

    for f in PARAMS_FILES:
        walk(yaml.safe_load((ROOT / f).read_text()), "")
    return out


def defaults_of(path: Path, name: str) -> dict[str, int]:
    """{field or argument: line} of the literal defaults of class or function ``name`` in ``path``."""
    tree = ast.parse(path.read_text())
    *outer, last = name.split(".")
    scope = tree.body
    for part in outer:
        scope = next(n for n in scope if isinstance(n, ast.ClassDef) and n.name == part).body
    node = next(n for n in scope if isinstance(n, (ast.ClassDef, ast.FunctionDef)) and n.name == last)
    if isinstance(node, ast.ClassDef):
        pairs = [(st.target.id, st.value) for st in node.body if isinstance(st, ast.AnnAssign) and st.value is not None]
    else:
        a = node.args
        pairs = [(arg.arg, d) for arg, d in zip(a.args[len(a.args) - len(a.defaults) :], a.defaults)]
        pairs += [(k.arg, d) for k, d in zip(a.kwonlyargs, a.kw_defaults) if d is not None]
    return {k: d.lineno for k, d in pairs if not (isinstance(d, ast.Constant) and d.value is None)}  # None: not given


@pytest.mark.parametrize("home", sorted(HOMES), ids=lambda h: f"{h[0]}:{h[1]}")
def test_no_default_restates_a_params_value(home):
    keys = set().union(*(sections()[s] for s in HOMES[home]))
    found = {k: line for k, line in defaults_of(SRC / home[0], home[1]).items() if k in keys}
    assert not found, f"src/trajsynth/{home[0]}: {home[1]} gives defaults to params keys {found} (line numbers)"


def test_the_check_sees_a_restated_value(tmp_path):
    (tmp_path / "m.py").write_text(
        "class S:\n    patience: int = 10\n    seed: int\n\n\ndef f(x, *, k=5, j=None):\n    pass\n"
    )
    assert defaults_of(tmp_path / "m.py", "S") == {"patience": 2}
    assert defaults_of(tmp_path / "m.py", "f") == {"k": 6}  # None is "not given", not a value


def test_every_copy_of_a_section_is_a_listed_home():
    """A dataclass whose fields name three or more keys of one section carries that section: it is
    in HOMES (and so checked above) or in NOT_A_SECTION with its reason."""
    found = []
    for path in sorted(SRC.rglob("*.py")):
        rel = str(path.relative_to(SRC))
        if rel == "config/schema.py":  # the schema is the section's own type
            continue
        for node in ast.walk(ast.parse(path.read_text())):
            if not isinstance(node, ast.ClassDef):
                continue
            fields = {
                st.target.id for st in node.body if isinstance(st, ast.AnnAssign) and isinstance(st.target, ast.Name)
            }
            for section, keys in sections().items():
                if len(fields & keys) >= 3 and (rel, node.name) not in HOMES and (rel, node.name) not in NOT_A_SECTION:
                    found.append(f"{rel}:{node.name} restates {section or 'the top level'}: {sorted(fields & keys)}")
    assert not found, "\n".join(found)
