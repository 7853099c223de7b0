"""What DVC records is what ran: every `trajsynth` module a stage can import is covered by that
stage's `deps` in dvc.yaml (a file dep or a folder above it), so no change to code a stage runs
can leave its outputs looking up to date. The imports are read from the source, function bodies
included (the stage scripts import their workflow lazily, so a fresh interpreter's sys.modules
after importing a script would miss most of them)."""

from __future__ import annotations

import pytest
import yaml

from trajsynth.config.dvc_yaml import imported_modules
from trajsynth.paths import PIPELINES, ROOT


def stages():
    for pipeline in PIPELINES:
        for name, entry in yaml.safe_load((ROOT / pipeline).read_text())["stages"].items():
            yield pytest.param(pipeline, name, entry, id=f"{pipeline}:{name}")


@pytest.mark.parametrize("pipeline, name, entry", list(stages()))
def test_every_imported_module_is_a_dependency(pipeline, name, entry):
    script = ROOT / entry["cmd"].split()[1]
    deps = [d for d in entry.get("deps", []) if isinstance(d, str)]
    modules = [str(f.relative_to(ROOT)) for f in imported_modules(script)]
    missing = [m for m in modules if not any(m == d or m.startswith(d.rstrip("/") + "/") for d in deps)]
    assert not missing, f"{pipeline}:{name} imports modules its deps do not list: {missing}"
