"""One instruction set for the numerical libraries, so results do not depend on the CPU's vector width.

numpy, torch, MKL and oneDNN each pick their kernels at run time by what the CPU offers. On a
machine with AVX-512 numpy's float64 ``arccos``, ``arctan2``, ``power`` (and a dozen more) run
SVML kernels instead of the C library's, torch's vectorised kernels (``tanh``, ``exp``,
``sigmoid``; with ``ATEN_CPU_CAPABILITY=default`` even this project's machine gets other bits for
a matmul and an LSTM), MKL's and OpenBLAS's GEMM take other code paths: their last bits differ from
an AVX2 machine's, and training amplifies those bits (``arccos`` sits in the resampling's
arc length, so even the processed data's bytes differ). Pinning every library to the AVX2 level
(x86-64-v3) makes a machine with AVX-512 compute as one without, but for MKL (below).

The settings are environment variables the libraries read when they load, so they are set when
``trajsynth`` is imported, before any stage imports numpy or torch (a stage script imports only
Hydra first). ``setdefault``: a variable the user set, even to an empty string, is left alone
(``NPY_DISABLE_CPU_FEATURES= ATEN_CPU_CAPABILITY= ONEDNN_MAX_CPU_ISA= OPENBLAS_CORETYPE= dvc repro``
runs each library's own choice). On a CPU without AVX2 each library falls back to what it has.

Not pinned: MKL, torch's BLAS. Its switch, ``MKL_CBWR=AVX2``, changes this machine's own bits (the
bundled RNN-MDN's answers differ with it), so pinning it would move every learned number: whether to
is a choice for when the seed spread says how much such a move matters.
:func:`numerics_tags` says what was in effect; every stage's MLflow run carries it.
"""

from __future__ import annotations

import os
import sys

# variable -> value: each library's documented switch for its highest instruction set
PINS = {
    # numpy: no x86-64-v4 (AVX-512) dispatch targets; AVX2 (x86-64-v3) kernels stay in use
    "NPY_DISABLE_CPU_FEATURES": "X86_V4 AVX512_ICL AVX512_SPR",
    # torch's ATen vectorised kernels at the AVX2 level
    "ATEN_CPU_CAPABILITY": "avx2",
    # oneDNN (torch's mkldnn kernels) no higher than AVX2
    "ONEDNN_MAX_CPU_ISA": "AVX2",
}
# OpenBLAS (numpy's and scipy's BLAS) would take its SkylakeX kernels on AVX-512: its Haswell ones
# instead. Unlike the others this is not a ceiling but a choice, which a CPU without AVX2 and FMA
# cannot run, so it is set only where the CPU has both.
OPENBLAS_PIN = ("OPENBLAS_CORETYPE", "Haswell")


def has_avx2_fma(cpuinfo: str = "/proc/cpuinfo") -> bool:
    """Whether the CPU lists the avx2 and fma flags (Linux; elsewhere: False, nothing is set)."""
    try:
        with open(cpuinfo) as f:
            flags = next((line.split(":", 1)[1].split() for line in f if line.startswith("flags")), [])
    except OSError:
        return False
    return "avx2" in flags and "fma" in flags


def pin_instruction_set() -> list[str]:
    """Set each of :data:`PINS` the environment does not set; returns the libraries already
    loaded, for which it came too late in this process."""
    for key, value in PINS.items():
        os.environ.setdefault(key, value)
    if has_avx2_fma():
        os.environ.setdefault(*OPENBLAS_PIN)
    return [name for name in ("numpy", "torch") if name in sys.modules]


def numerics_tags() -> dict[str, str]:
    """What the process computes with: the pins in effect, what numpy dispatches to and, where the
    process loaded torch, torch's kernels' level (read at the end of a stage, when it has)."""
    import numpy as np  # lazy: this module loads before numpy, which must see the pins first
    from numpy.lib.introspect import opt_func_info

    arccos = opt_func_info(func_name="^arccos$", signature="float64").get("arccos", {}).get("dd", {})
    return {
        **{f"numerics.{k}": os.environ.get(k, "") for k in (*PINS, OPENBLAS_PIN[0])},
        "numerics.numpy_arccos": str(arccos.get("current", "unknown")),
        "numerics.numpy": np.__version__,
        "numerics.torch_cpu_capability": (
            sys.modules["torch"].backends.cpu.get_cpu_capability() if "torch" in sys.modules else "not loaded"
        ),
    }
