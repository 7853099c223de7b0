"""What DVC records is what ran: every `trajsynth` module a stage can import is covered by that
stage's `deps` in dvc.yaml (a file dep or a folder above it), so no change to code a stage runs
can leave its outputs looking up to date. The imports are read from the source, function bodies
included (the stages and workflows import lazily, so a fresh interpreter's sys.modules after
importing a script would miss most of them)."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest
import yaml

from trajsynth.paths import PIPELINES, ROOT


def stages():
    for pipeline in PIPELINES:
        for name, entry in yaml.safe_load((ROOT / pipeline).read_text())["stages"].items():
            yield pytest.param(pipeline, name, entry, id=f"{pipeline}:{name}")


def _module_file(name: str) -> Path | None:
    base = ROOT / "src" / Path(*name.split("."))
    for f in (base.with_suffix(".py"), base / "__init__.py"):
        if f.exists():
            return f
    return None


def _imports(path: Path, module: str) -> set[str]:
    """Module names imported anywhere in ``path`` (inside functions too: the stages import lazily)."""
    package = module if path.name == "__init__.py" else module.rpartition(".")[0]
    names = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                parts = package.split(".")[: len(package.split(".")) - node.level + 1]
                base = ".".join([*parts, *([base] if base else [])])
            names.add(base)
            names.update(f"{base}.{a.name}" for a in node.names)  # `from pkg import submodule`
        elif isinstance(node, ast.Import):
            names.update(a.name for a in node.names)
    return {n for n in names if n.split(".")[0] == "trajsynth"}


def imported_modules(script: Path) -> list[str]:
    """Every trajsynth module the script can import: the closure of the import statements of the
    script and of each module reached (packages' ``__init__`` included), read from the source."""
    todo, seen = sorted(_imports(script, "__main__")), {}
    while todo:
        name = todo.pop()
        parts = name.split(".")
        for k in range(1, len(parts) + 1):  # importing a.b.c runs a/__init__ and a/b/__init__ first
            sub = ".".join(parts[:k])
            f = _module_file(sub)
            if f is not None and sub not in seen:
                seen[sub] = f
                todo.extend(_imports(f, sub))
    return sorted(str(f.relative_to(ROOT)) for f in seen.values())


@pytest.mark.parametrize("pipeline, name, entry", list(stages()))
def test_every_imported_module_is_a_dependency(pipeline, name, entry):
    script = ROOT / entry["cmd"].split()[1]
    deps = [d for d in entry.get("deps", []) if isinstance(d, str)]
    missing = [
        m for m in imported_modules(script) if not any(m == d or m.startswith(d.rstrip("/") + "/") for d in deps)
    ]
    assert not missing, f"{pipeline}:{name} imports modules its deps do not list: {missing}"
