"""The package's shape, read from its source: each layer imports only the layers below it, an
import inside a function says why it is there, and production code cites no issue numbers.

Layers, lowest first (a module may import its own package and any lower layer):

- the base: errors and numerics (the instruction-set pins, which the package's ``__init__`` sets
  before anything loads numpy); paths and progress; io and runtime (threads, seeds, device);
- config (the schema, Hydra), then tracking (MLflow store, runs, provenance, sweeps);
- data, metrics, models: the domain, each above the one before;
- inference: how a trained model answers (generators, decoding, selection, retrieval), used alike
  by training, the evaluation, the bundle and the workflows;
- training, then evaluation (the harness: floors, folds, the headline), then plots;
- report and generation (the bundle, the CLI, the MLflow model), side by side;
- stage (what every stage script shares), then workflows (one per stage), at the top.
"""

from __future__ import annotations

import ast
import re
from pathlib import Path

import pytest

from trajsynth.paths import ROOT

SRC = ROOT / "src" / "trajsynth"
LAYERS = [
    {"errors", "numerics"},
    {"paths", "progress"},
    {"io", "runtime"},
    {"config"},
    {"tracking"},
    {"data"},
    {"metrics"},
    {"models"},
    {"inference"},
    {"training"},
    {"evaluation"},
    {"plots"},
    {"report", "generation"},
    {"stage"},
    {"workflows"},
]
LAYER_OF = {name: k for k, names in enumerate(LAYERS) for name in names}
LAYER_OF["trajsynth"] = 1  # the package's own __init__ runs first of all: it may import only the base


def modules() -> list[Path]:
    return sorted(p for p in SRC.rglob("*.py") if "__pycache__" not in p.parts)


def top_package(module: str) -> str:
    """trajsynth.inference.flow -> inference; trajsynth.io -> io."""
    return module.split(".")[1] if module.count(".") else module


def module_name(path: Path) -> str:
    parts = path.relative_to(SRC.parent).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def imported(path: Path) -> list[tuple[int, str]]:
    """(line, module) of every trajsynth import in ``path``, function bodies and TYPE_CHECKING included."""
    here = module_name(path)
    package = here if path.name == "__init__.py" else here.rpartition(".")[0]
    out = []
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                parts = package.split(".")[: len(package.split(".")) - node.level + 1]
                base = ".".join([*parts, *([base] if base else [])])
            names = [f"{base}.{a.name}" if base.count(".") == 0 else base for a in node.names]
            out += [(node.lineno, n) for n in names]
        elif isinstance(node, ast.Import):
            out += [(node.lineno, a.name) for a in node.names]
    return [(line, m) for line, m in out if m.split(".")[0] == "trajsynth" and m != "trajsynth"]


def layer_violations(path: Path) -> list[str]:
    own = top_package(module_name(path))
    bad = []
    for line, m in imported(path):
        other = top_package(m)
        if other != own and LAYER_OF[other] >= LAYER_OF[own]:
            bad.append(f"{path.relative_to(ROOT)}:{line}: {own} imports {m}")
    return bad


def test_every_package_has_a_layer():
    packages = {top_package(module_name(p)) for p in modules() if p.parent != SRC or p.name != "__init__.py"}
    assert packages == set(LAYER_OF) - {"trajsynth"}, packages ^ (set(LAYER_OF) - {"trajsynth"})


def test_each_layer_imports_only_the_layers_below_it():
    bad = [v for p in modules() for v in layer_violations(p)]
    assert not bad, "\n".join(bad)


def test_the_layer_check_sees_an_upward_import(tmp_path, monkeypatch):
    """The check itself: a module of the inference package importing a workflow is reported."""
    fake = SRC / "inference" / "generator.py"
    text = fake.read_text() + "\nfrom ..workflows.decoder import run_train_decoder\n"
    monkeypatch.setattr(Path, "read_text", lambda self, *a, **k: text if self == fake else Path.open(self).read())
    assert any("inference imports trajsynth.workflows.decoder" in v for v in layer_violations(fake))


def test_neither_generation_nor_evaluation_imports_workflows():
    bad = [
        f"{p.relative_to(ROOT)}:{line}: {m}"
        for p in modules()
        if top_package(module_name(p)) in ("generation", "evaluation", "inference")
        for line, m in imported(p)
        if top_package(m) == "workflows"
    ]
    assert not bad, bad


def unexplained_imports(source: str) -> list[tuple[int, str]]:
    """Imports inside a function body with no reason written beside them: a comment on the
    import (or on another import of its block), or on the line just above the block."""
    lines = source.splitlines()
    out = []
    for fn in ast.walk(ast.parse(source)):
        if not isinstance(fn, (ast.FunctionDef, ast.AsyncFunctionDef)):
            continue
        found = {id(n): n for n in ast.walk(fn) if isinstance(n, (ast.Import, ast.ImportFrom))}
        imports = sorted(found.values(), key=lambda n: n.lineno)
        ends = {n.end_lineno: n for n in imports}
        for n in imports:
            block, j = [n], n.lineno - 1  # j: the line above, 1-based
            while True:
                while j >= 1 and not lines[j - 1].strip():
                    j -= 1
                if j not in ends:
                    break
                block.append(ends[j])
                j = ends[j].lineno - 1
            above = lines[j - 1].strip() if j >= 1 else ""
            if not above.startswith("#") and not any("#" in lines[b.end_lineno - 1] for b in block):
                out.append((n.lineno, lines[n.lineno - 1].strip()))
    return out


@pytest.mark.parametrize("path", [*modules(), *sorted((ROOT / "src").glob("*.py"))], ids=lambda p: p.name)
def test_an_import_inside_a_function_says_why(path):
    bad = unexplained_imports(path.read_text())
    assert not bad, f"{path.relative_to(ROOT)}: imports inside functions without a reason: {bad}"


def test_the_reason_check_can_fail():
    code = "def f():\n    import torch\n\n    return torch\n\n\ndef g():\n    # lazy: start-up\n    import numpy\n"
    assert unexplained_imports(code) == [(2, "import torch")]


def test_no_issue_numbers_in_production_code():
    """The code says what it does and why; which issue asked for it is git's history."""
    pattern = re.compile(r"\bissues? ?#?[0-9]+", re.IGNORECASE)
    hits = [
        f"{p.relative_to(ROOT)}:{k}: {line.strip()}"
        for p in [*modules(), *sorted((ROOT / "src").glob("*.py"))]
        for k, line in enumerate(p.read_text().splitlines(), 1)
        if pattern.search(line)
    ]
    assert not hits, "\n".join(hits)


def test_every_bug_the_audit_script_puts_back_still_has_its_place():
    """scripts/reintroduce_bugs.py edits the code by exact text: a refactor that moves or rewrites
    that text leaves the script unable to put the bug back, which this says at once."""
    import runpy

    bugs = runpy.run_path(str(ROOT / "scripts" / "reintroduce_bugs.py"), run_name="audit")["BUGS"]
    stale = [
        f"{name}: {path}"
        for name, path, edits, _ in bugs
        if not (ROOT / path).exists() or not all(old in (ROOT / path).read_text() for old, _ in edits)
    ]
    assert not stale, stale
