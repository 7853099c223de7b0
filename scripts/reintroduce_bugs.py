"""Reintroduce the bugs the test audit found (issue "tests that guard every number we publish")
one at a time in a copy of the project, and check that the test suite's relevant files fail.

    python scripts/reintroduce_bugs.py          # prints one line per bug; exit 1 if a bug passes

Each bug is a text replacement in one source file; the copy leaves this checkout untouched.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
TOP_LEVEL_SKIP = {
    ".venv",
    ".git",
    "data",
    "models",
    "mutants",
    "mlartifacts",
    "mlflow.db",
    "logs",
    "reports",
    ".hypothesis",
    ".pytest_cache",
    ".dvc",
}


def IGNORE(folder: str, names: list[str]) -> set[str]:
    """Leave out the environment, the pipeline's data and results (top level only) and caches."""
    top = TOP_LEVEL_SKIP if Path(folder) == ROOT else set()
    return {n for n in names if n in top or n == "__pycache__" or n.startswith("mlflow.db")}


GOLDEN_TWIN = "tests/test_golden.py::test_the_twin_recomputes_its_committed_results"
# (name, file, [(old, new), ...], test files (or test ids) that must fail)
BUGS = [
    (
        "Table 5-5's gripper-share columns permuted",
        "src/trajsynth/evaluation/synthesis.py",
        [("**dict(zip(GRIPPER_STATES, d))}", "**dict(zip(GRIPPER_STATES, [d[0], d[2], d[1]]))}")],
        ["tests/test_published_numbers.py"],
    ),
    (
        "the sweep summary drops unfinished jobs",
        "src/trajsynth/tracking/sweep.py",
        [
            (
                "    if runs.empty:\n        return runs\n",
                '    if runs.empty:\n        return runs\n    runs = runs[runs.status == "FINISHED"]\n',
            )
        ],
        ["tests/test_sweep_summary.py"],
    ),
    (
        "the logged encoder loss not averaged like hinge_loss",
        "src/trajsynth/training/encoder_eval.py",
        [
            (
                "loss += float(((torch.relu(excess) * mask).sum(1) / n_dissimilar.clamp_min(1)).sum())",
                "loss += float((torch.relu(excess) * mask).sum(1).sum())",
            )
        ],
        ["tests/test_training_numbers.py"],
    ),
    (
        "rotation offsets in the other convention, in both directions",
        "src/trajsynth/data/offsets.py",
        [
            (
                "(Rotation.from_quat(later) * Rotation.from_quat(earlier).inv())",
                "(Rotation.from_quat(earlier).inv() * Rotation.from_quat(later))",
            ),
            ("q = Rotation.from_quat(dq) * q", "q = q * Rotation.from_quat(dq)"),
        ],
        ["tests/test_training_numbers.py"],
    ),
    (
        "the resume guard compares only the seed",
        "src/trajsynth/training/checkpoint.py",
        [
            (
                "    for key, value in now.items():\n        if key not in saved",
                '    for key, value in {"seed": now.get("seed")}.items():\n        if key not in saved',
            )
        ],
        ["tests/test_training_numbers.py"],
    ),
    (
        "a paired difference taken b - a",
        "src/trajsynth/evaluation/statistics.py",
        [
            (
                "np.asarray(a, dtype=float) - np.asarray(b, dtype=float)",
                "np.asarray(b, dtype=float) - np.asarray(a, dtype=float)",
            )
        ],
        ["tests/test_published_numbers.py", "tests/test_evaluation.py"],
    ),
    # Constants upstream of the committed results (issue: the committed results guard themselves):
    # the golden test's fabricated twin recomputes what needs no model and must notice each.
    (
        "a grouping threshold moved (adjacent grids linked from a correlation of 0.88, not 0.9)",
        "pipelines/real/params.yaml",
        [("    adjacent_corr: 0.9 ", "    adjacent_corr: 0.88")],
        [GOLDEN_TWIN],
    ),
    (
        "a resampling detail changed (arc length as the sum of translation and rotation steps)",
        "src/trajsynth/data/resample.py",
        [("np.cumsum(np.hypot(dp, da))", "np.cumsum(dp + da)")],
        [GOLDEN_TWIN],
    ),
    (
        "a retrieval weight changed (the pool's pair weights at twice the temperature)",
        "src/trajsynth/inference/retrieval.py",
        [("np.exp((near - near[:, :1]) / temperature)", "np.exp((near - near[:, :1]) / (2 * temperature))")],
        [GOLDEN_TWIN],
    ),
]


def check(name: str, file: str, edits: list[tuple[str, str]], tests: list[str]) -> bool:
    with tempfile.TemporaryDirectory() as tmp:
        copy = Path(tmp) / "project"
        # symlinks kept as links: conf/params/*.yaml point at the params files, which a bug may edit
        shutil.copytree(ROOT, copy, ignore=IGNORE, symlinks=True)
        path = copy / file
        text = path.read_text()
        for old, new in edits:
            if old not in text:
                raise SystemExit(f"{file}: the text to break is gone; update {Path(__file__).name}: {old!r}")
            text = text.replace(old, new)
        path.write_text(text)
        env = {**os.environ, "PYTHONPATH": str(copy / "src"), "OMP_NUM_THREADS": "1"}
        run = subprocess.run(
            # -n0: in one process, -x ends a failing run with exit 1 (under xdist workers, 2: "interrupted")
            [sys.executable, "-m", "pytest", "-q", "-x", "-n0", "-p", "no:cacheprovider", *tests],
            cwd=copy,
            env=env,
            capture_output=True,
            text=True,
        )
    if not edits:  # the control: the unbroken copy must pass, or a "caught" above means nothing
        print(f"control, no bug: pytest exit {run.returncode} ({' '.join(tests)})", flush=True)
        return run.returncode == 0
    caught = run.returncode == 1
    print(f"{'caught' if caught else 'MISSED'}: {name} ({' '.join(tests)}, pytest exit {run.returncode})", flush=True)
    return caught


def main() -> int:
    files = sorted({t for *_, tests in BUGS for t in tests})
    results = [check("control", BUGS[0][1], [], files)] + [check(*bug) for bug in BUGS]
    leftover = subprocess.run(["grep", "-rn", "or True", "tests/"], cwd=ROOT, capture_output=True, text=True).stdout
    print("caught: no test asserts '... or True'" if not leftover else f"MISSED: 'or True' in tests:\n{leftover}")
    return 0 if all(results) and not leftover else 1


if __name__ == "__main__":
    sys.exit(main())
