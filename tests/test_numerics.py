"""The instruction-set pins (trajsynth/numerics.py): set before numpy or torch load, in names the
installed libraries read."""

from __future__ import annotations

import ast
import json
import os
import subprocess
import sys
from pathlib import Path

from trajsynth.numerics import PINS, numerics_tags

ROOT = Path(__file__).resolve().parents[1]
# what a stage script may import before its first `trajsynth` import: none of these loads numpy or torch
BEFORE_TRAJSYNTH = {"__future__", "logging", "time", "sys", "os", "pathlib", "json", "hydra", "omegaconf", "typing"}


def _run(code: str, **env: str) -> dict:
    environ = {k: v for k, v in os.environ.items() if k not in PINS}
    out = subprocess.run(
        [sys.executable, "-c", code], env={**environ, **env}, capture_output=True, text=True, timeout=120, check=True
    )
    return json.loads(out.stdout.strip().splitlines()[-1])


def test_every_stage_script_imports_trajsynth_before_anything_that_loads_numpy():
    late = {}
    for script in sorted((ROOT / "src").glob("*.py")):
        for node in ast.parse(script.read_text()).body:
            if isinstance(node, ast.Import | ast.ImportFrom):
                names = [node.module] if isinstance(node, ast.ImportFrom) else [a.name for a in node.names]
                top = {str(n).split(".")[0] for n in names}
                if "trajsynth" in top:
                    break
                if top - BEFORE_TRAJSYNTH:
                    late[script.name] = sorted(top - BEFORE_TRAJSYNTH)
                    break
    assert not late, f"imported before trajsynth (its pins come too late): {late}"


def test_the_pins_are_set_before_numpy_and_torch_load_and_a_users_value_wins():
    code = (
        "import sys, json, os, hydra, omegaconf\n"
        "before = sorted(m for m in ('numpy', 'torch') if m in sys.modules)\n"
        "import trajsynth.stage\n"
        "import numpy._core._multiarray_umath as m\n"
        "print(json.dumps({'before': before, 'env': {k: os.environ.get(k) for k in trajsynth.numerics.PINS},"
        " 'dispatch': m.__cpu_dispatch__, 'v3': m.__cpu_features__.get('X86_V3')}))"
    )
    pinned = _run(code)
    assert pinned["before"] == []  # Hydra, which a stage script imports first, loads neither
    assert pinned["env"] == PINS
    # numpy ignores a name it does not know: every pinned name is one of its dispatch targets
    assert set(PINS["NPY_DISABLE_CPU_FEATURES"].split()) <= set(pinned["dispatch"])
    # a user's setting is kept, and numpy reads it at import (x86-64-v3 is a level this machine has)
    own = _run(code, NPY_DISABLE_CPU_FEATURES="X86_V3", MKL_CBWR="")
    assert own["env"]["NPY_DISABLE_CPU_FEATURES"] == "X86_V3" and own["env"]["MKL_CBWR"] == ""
    assert own["v3"] is False and pinned["v3"] is not False


def test_torch_reads_its_pin_and_never_dispatches_above_avx2():
    code = "import json, trajsynth, torch; print(json.dumps(torch.backends.cpu.get_cpu_capability()))"
    assert _run(code) in ("AVX2", "DEFAULT")
    assert _run(code, ATEN_CPU_CAPABILITY="default") == "DEFAULT"  # the variable is the one torch reads


def test_the_tags_say_what_was_in_effect():
    import torch  # noqa: F401 - loaded, as in a stage that trains: the tags then say its level

    tags = numerics_tags()
    assert {f"numerics.{k}" for k in PINS} <= set(tags)
    assert tags["numerics.torch_cpu_capability"] in ("AVX2", "DEFAULT")
    assert "X86_V4" not in tags["numerics.numpy_arccos"]  # the resampling's arccos: never an SVML kernel
