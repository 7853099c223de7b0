"""The instruction-set pins (trajsynth/numerics.py): set before numpy or torch load, in names the
installed libraries read."""

from __future__ import annotations

import ast
import hashlib
import json
import os
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

from trajsynth.numerics import OPENBLAS_PIN, PINS, has_avx2_fma, numerics_tags

ROOT = Path(__file__).resolve().parents[1]
# what a stage script may import before its first `trajsynth` import: none of these loads numpy or torch
BEFORE_TRAJSYNTH = {"__future__", "logging", "time", "sys", "os", "pathlib", "json", "hydra", "omegaconf", "typing"}


def _run(code: str, **env: str) -> dict:
    environ = {k: v for k, v in os.environ.items() if k not in (*PINS, OPENBLAS_PIN[0])}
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


# one process with the pins, one with a user's own settings: what each library then uses
PROBE = """
import sys, json, os, hydra, omegaconf
before = sorted(m for m in ("numpy", "torch") if m in sys.modules)
import trajsynth.stage
import numpy._core._multiarray_umath as m, threadpoolctl, torch
blas = sorted({str(i.get("architecture")) for i in threadpoolctl.threadpool_info() if i["internal_api"] == "openblas"})
print(json.dumps({"before": before, "env": {k: os.environ.get(k) for k in trajsynth.numerics.PINS},
    "dispatch": m.__cpu_dispatch__, "v3": m.__cpu_features__.get("X86_V3"), "blas": blas,
    "torch": torch.backends.cpu.get_cpu_capability()}))
"""
OWN = {"NPY_DISABLE_CPU_FEATURES": "X86_V3", "ONEDNN_MAX_CPU_ISA": "", "ATEN_CPU_CAPABILITY": "default"}


def test_the_pins_are_set_before_numpy_and_torch_load_and_each_library_reads_its_own():
    pinned = _run(PROBE)
    assert pinned["before"] == []  # Hydra, which a stage script imports first, loads neither
    assert pinned["env"] == PINS
    # numpy ignores a name it does not know: every pinned name is one of its dispatch targets
    assert set(PINS["NPY_DISABLE_CPU_FEATURES"].split()) <= set(pinned["dispatch"])
    assert pinned["torch"] in ("AVX2", "DEFAULT") and pinned["v3"] is not False
    assert pinned["blas"] == (["Haswell"] if has_avx2_fma() else pinned["blas"])
    # a user's settings are kept, and each library reads its variable when it loads (x86-64-v3, torch's
    # default kernels and OpenBLAS's Sandybridge ones are levels this machine has)
    own = _run(PROBE, **OWN, OPENBLAS_CORETYPE="Sandybridge")
    assert {k: own["env"][k] for k in OWN} == OWN
    assert own["v3"] is False and own["torch"] == "DEFAULT" and own["blas"] == ["Sandybridge"]


def test_openblas_is_pinned_only_where_the_cpu_has_avx2_and_fma(tmp_path):
    flags = tmp_path / "cpuinfo"
    flags.write_text("processor\t: 0\nflags\t\t: fpu sse2 avx2 fma\n")
    assert has_avx2_fma(str(flags))
    flags.write_text("processor\t: 0\nflags\t\t: fpu sse2 avx\n")
    assert not has_avx2_fma(str(flags))
    assert not has_avx2_fma(str(tmp_path / "none"))


def test_the_tags_say_what_was_in_effect():
    import torch  # noqa: F401 - loaded, as in a stage that trains: the tags then say its level

    tags = numerics_tags()
    assert {f"numerics.{k}" for k in PINS} <= set(tags)
    assert tags["numerics.torch_cpu_capability"] in ("AVX2", "DEFAULT")
    assert "X86_V4" not in tags["numerics.numpy_arccos"]  # the resampling's arccos: never an SVML kernel


def dvc_md5(path: Path) -> str:
    """The md5 DVC records for ``path`` in a dvc.lock: of the file's bytes; of a folder, of the JSON
    list of its files' md5s and relative paths, with ``.dir`` appended."""
    if path.is_file():
        return hashlib.md5(path.read_bytes()).hexdigest()
    entries = [
        {"md5": hashlib.md5(p.read_bytes()).hexdigest(), "relpath": p.relative_to(path).as_posix()}
        for p in sorted(path.rglob("*"))
        if p.is_file()
    ]
    return hashlib.md5(json.dumps(entries, sort_keys=True).encode()).hexdigest() + ".dir"


@pytest.mark.parametrize("pipeline", ["dvc.yaml", "pipelines/real/dvc.yaml"])
def test_the_raw_and_processed_data_are_the_bytes_the_committed_lock_records(pipeline, tmp_path):
    """The download and preprocess stages' data, made again here as the stages make it, are byte
    for byte what the committed dvc.lock records: what another machine of this kind gets too
    (the pins above), or the first place a rerun departs from the committed results."""
    from trajsynth.config import load_config
    from trajsynth.data.sources import acquire, process, settings
    from trajsynth.paths import DME_EXPORT_DIR

    real = pipeline != "dvc.yaml"
    if real and not DME_EXPORT_DIR.exists():
        pytest.skip(f"the real export is not here ({DME_EXPORT_DIR})")
    c = load_config("preprocess", ["experiment=real_data"] if real else [])
    lock = yaml.safe_load((ROOT / pipeline).with_name("dvc.lock").read_text())["stages"]
    recorded = {o["path"]: o["md5"] for stage in ("download", "preprocess") for o in lock[stage]["outs"]}
    prefix = "data/real" if real else "data"
    acquire(c.data, c.seed, tmp_path / "raw", progress=False)
    assert dvc_md5(tmp_path / "raw") == recorded[f"{prefix}/raw"]
    process(c.data, tmp_path / "raw", settings(c.preprocess, c.data, c.seed)).save(tmp_path / "processed")
    assert dvc_md5(tmp_path / "processed") == recorded[f"{prefix}/processed"]
