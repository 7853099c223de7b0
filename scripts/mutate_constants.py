"""Constant mutation: every numeric constant that decides a published number, moved one at a
time in a copy of the project, must make the fast tests that guard the numbers fail.

    python scripts/mutate_constants.py [--jobs 2] [--out reports/mutation_constants.md] [--limit N]

Mutants, by the three kinds of the test audit (docs/testing.md, "Mutation testing"):

- ``upstream``: a constant or params value upstream of the committed results (grouping, copies,
  resampling, retrieval, selection, the folds; both params files at once), multiplied and
  divided by 10 (floats) or moved by one (integers);
- ``edge``: a tolerance or threshold of the metric, the success rule or an input check, moved the
  same way;
- ``grammar``: a reader's rule loosened (a hand-written text change: :data:`GRAMMAR`).

Code constants are found with ``ast`` in the modules of :data:`SCOPE`: every module-level
numeric constant, and inside functions every float literal that is compared or is a small floor
or tolerance (below 0.05); other literals there are indices, axes and coordinates. Each mutant
runs :data:`TESTS` with ``-x`` in one process; it is *killed* when they fail. The report lists
every survivor.
"""

from __future__ import annotations

import argparse
import ast
import os
import re
import shutil
import subprocess
import sys
import tempfile
import time
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path

import yaml

ROOT = Path(__file__).resolve().parents[1]
SRC = ROOT / "src" / "trajsynth"
# module (under src/trajsynth) -> kind of its constants
SCOPE = {
    "metrics/dtw.py": "edge",
    "metrics/success.py": "edge",
    "metrics/trajectory_stats.py": "edge",
    "metrics/interaction.py": "edge",
    "data/raw_reader.py": "edge",
    "data/dme_npy.py": "edge",
    "data/processed.py": "edge",
    "data/groups.py": "upstream",
    "data/copies.py": "upstream",
    "data/resample.py": "upstream",
    "data/offsets.py": "upstream",
    "data/preprocess.py": "upstream",
    "evaluation/methods.py": "upstream",
    "evaluation/baselines.py": "upstream",
    "evaluation/headline.py": "edge",
    "evaluation/statistics.py": "edge",
    "evaluation/fold_retrieval.py": "upstream",
    "evaluation/fold_answers.py": "upstream",
    "inference/retrieval.py": "upstream",
    "inference/selection.py": "upstream",
}
# params keys (both params files) that feed tested code; all upstream of the committed results
PARAMS = [
    "evaluate.groups.adjacent_corr",
    "evaluate.groups.duplicate_corr",
    "evaluate.groups.copy_tolerance_m",
    "evaluate.val_fraction",
    "evaluate.n_folds",
    "evaluate.k",
    "evaluate.chance_draws",
    "evaluate.control_candidates",
    "evaluate.bootstrap_resamples",
    "evaluate.pool_pairs_grid.0",
    "evaluate.pool_pairs_grid.1",
    "evaluate.pool_pairs_grid.2",
    "evaluate.pool_temperature_grid.0",
    "evaluate.pool_temperature_grid.1",
    "evaluate.pool_temperature_grid.2",
    "preprocess.grid_cells",
    "preprocess.voxel_sizes.0",
    "preprocess.voxel_sizes.1",
    "preprocess.interp_step_m",
    "preprocess.interp_step_deg",
    "preprocess.encoder_waypoints",
    "preprocess.decoder_waypoints",
    "seed",
]
PARAM_FILES = ("params.yaml", "pipelines/real/params.yaml")
# (file, old, new, what): the readers' grammar loosened
GRAMMAR = [
    ("data/raw_reader.py", "re.ASCII | re.IGNORECASE", "re.IGNORECASE", "numbers: any Unicode digit"),
    ("data/raw_reader.py", "item = item.strip(_BLANKS)", "item = item.strip()", "numbers: any whitespace around"),
    ("data/raw_reader.py", "bad = _OUTSIDE_ASCII.search(text)", "bad = None", "files: any character"),
    ("data/raw_reader.py", '|\\r(?!\\n)"', '"', "files: a lone carriage return"),
    (
        "data/raw_reader.py",
        'tokens = [token for token in re.split(r"[ \\t]+", text) if token]',
        "tokens = text.split()",
        "gripper lines: any whitespace",
    ),
    ("data/raw_reader.py", 'if not text.endswith("]"):', "if False:", "waypoints: no closing bracket"),
    ("data/raw_reader.py", "if len(values) != 7:", "if len(values) < 7:", "waypoints: more than 7 numbers"),
    (
        "data/dme_npy.py",
        'dtype.kind != "f" or dtype.itemsize != 8',
        'dtype.kind not in "fiu"',
        "export: any real dtype",
    ),
    ("data/raw_reader.py", 'if uuid is None or "/" in uuid', "if uuid is None", "user_input: a uuid with a path"),
]
# the fast tests that guard the published numbers, the most sensitive first (-x stops at the first failure)
TESTS = [
    "tests/test_edges.py",
    "tests/test_grammar.py",
    "tests/test_golden.py",
    "tests/test_metrics_dtw.py",
    "tests/test_published_numbers.py",
    "tests/test_evaluation.py",
    "tests/test_offsets_resample.py",
    "tests/test_raw_reader.py",
    "tests/test_dme_npy.py",
    "tests/test_metrics_stats.py",
    "tests/test_baselines.py",
    "tests/test_features_splits.py",
]
SKIP = {".venv", ".git", "data", "models", "mutants", "mlartifacts", "logs", ".hypothesis", ".pytest_cache", ".dvc"}


@dataclass
class Mutant:
    kind: str
    target: str  # file:line name, or params key
    operator: str
    file: str  # relative to the project root
    old: str  # the text replaced (code), or the key (params)
    new: str
    line: int = 0
    col: tuple[int, int] = (0, 0)


def _moved(value) -> list[tuple[str, object]]:
    if isinstance(value, bool):
        return []
    if isinstance(value, int):
        return [("+1", value + 1), ("-1", value - 1)]
    if value == 0:
        return [("+1e-3", 1e-3)]
    return [("x10", value * 10), ("/10", value / 10)]


def code_mutants() -> list[Mutant]:
    out = []
    for rel, kind in SCOPE.items():
        path = SRC / rel
        tree = ast.parse(path.read_text())
        docstrings = {
            id(n.body[0].value)
            for n in ast.walk(tree)
            if isinstance(n, (ast.Module, ast.FunctionDef, ast.ClassDef, ast.AsyncFunctionDef))
            and n.body
            and isinstance(n.body[0], ast.Expr)
            and isinstance(n.body[0].value, ast.Constant)
        }
        compared = {id(c) for n in ast.walk(tree) if isinstance(n, ast.Compare) for c in ast.walk(n)}
        top = {
            id(n.value): t.id
            for n in tree.body
            if isinstance(n, ast.Assign | ast.AnnAssign)
            for t in (n.targets if isinstance(n, ast.Assign) else [n.target])
            if isinstance(t, ast.Name) and isinstance(getattr(n, "value", None), ast.Constant)
        }
        for node in ast.walk(tree):
            if not isinstance(node, ast.Constant) or id(node) in docstrings:
                continue
            v = node.value
            if isinstance(v, bool) or not isinstance(v, int | float):
                continue
            name = top.get(id(node))
            if name is None and not (isinstance(v, float) and (id(node) in compared or 0 < abs(v) < 0.05)):
                continue  # inside a function only a float that is compared, or a small floor or tolerance
            for op, new in _moved(v):
                out.append(
                    Mutant(
                        kind,
                        f"{rel}:{node.lineno} {name or repr(v)}",
                        op,
                        f"src/trajsynth/{rel}",
                        repr(v),
                        repr(new),
                        node.lineno,
                        (node.col_offset, node.end_col_offset),
                    )
                )
    return out


def params_mutants() -> list[Mutant]:
    data = yaml.safe_load((ROOT / PARAM_FILES[1]).read_text())
    out = []
    for key in PARAMS:
        value = data
        for part in key.split("."):
            value = value[int(part)] if isinstance(value, list) else value[part]
        for op, new in _moved(value):
            out.append(Mutant("upstream", f"params {key} = {value!r}", op, "params", key, repr(new)))
    return out


def grammar_mutants() -> list[Mutant]:
    return [
        Mutant("grammar", f"{f}: {what}", "loosen", f"src/trajsynth/{f}", old, new) for f, old, new, what in GRAMMAR
    ]


def _set_key(data, key: str, value) -> None:
    parts = key.split(".")
    for part in parts[:-1]:
        data = data[int(part)] if isinstance(data, list) else data[part]
    last = parts[-1]
    if isinstance(data, list):
        data[int(last)] = value
    else:
        data[last] = value


def apply(m: Mutant, copy: Path) -> None:
    if m.file == "params":
        for name in PARAM_FILES:
            path = copy / name
            data = yaml.safe_load(path.read_text())
            _set_key(data, m.old, yaml.safe_load(m.new))
            path.write_text(yaml.safe_dump(data, sort_keys=False))
        return
    path = copy / m.file
    text = path.read_text()
    if m.line:
        lines = text.split("\n")
        row = lines[m.line - 1]
        a, b = m.col
        if row[a:b] != m.old and float(row[a:b]) != float(m.old):
            raise SystemExit(f"{m.target}: expected {m.old!r} at columns {a}-{b}, found {row[a:b]!r}")
        lines[m.line - 1] = row[:a] + m.new + row[b:]
        text = "\n".join(lines)
    else:
        if m.old not in text:
            raise SystemExit(f"{m.file}: the text to loosen is gone; update {Path(__file__).name}: {m.old!r}")
        text = text.replace(m.old, m.new)
    path.write_text(text)


def run(m: Mutant | None, workdir: Path) -> tuple[Mutant | None, str, float]:
    """Copy the project, apply ``m`` (None: the control), run the tests: 'killed', 'survived', or 'error'."""
    start = time.perf_counter()
    with tempfile.TemporaryDirectory(dir=workdir) as tmp:
        copy = Path(tmp) / "project"
        shutil.copytree(
            ROOT,
            copy,
            ignore=lambda d, names: (
                {n for n in names if n in SKIP or n == "__pycache__"}
                if Path(d) == ROOT
                else {n for n in names if n == "__pycache__"}
            ),
            symlinks=True,  # conf/params/*.yaml link to the params files a mutant edits
        )
        if m is not None:
            apply(m, copy)
        env = {**os.environ, "PYTHONPATH": f"{copy / 'src'}:{copy}", "OMP_NUM_THREADS": "1", "NUMBA_NUM_THREADS": "1"}
        proc = subprocess.run(
            [
                sys.executable,
                "-m",
                "pytest",
                "-q",
                "-x",
                "-n0",
                "-p",
                "no:cacheprovider",
                "-m",
                "not integration",
                *TESTS,
            ],
            cwd=copy,
            env=env,
            capture_output=True,
            text=True,
        )
    failed = re.search(r"^FAILED (\S+)", proc.stdout, re.MULTILINE)
    if proc.returncode == 0:
        verdict = "survived"
    elif proc.returncode == 1:
        verdict = "killed by " + (failed.group(1).split("::")[-1][:70] if failed else "a failing test")
    else:
        verdict = f"killed (pytest exit {proc.returncode}: the copy does not run)"
    return m, verdict, time.perf_counter() - start


def report(results: list[tuple[Mutant, str, float]], seconds: float, jobs: int) -> str:
    kinds = ("upstream", "edge", "grammar")
    lines = [
        "# Constant mutation",
        "",
        f"`python scripts/mutate_constants.py --jobs {jobs}`: {len(results)} mutants in {seconds / 60:.1f} min "
        f"({jobs} at a time). Tests: {', '.join(t.removeprefix('tests/') for t in TESTS)} (``-x``, the unit layer).",
        "",
        "| kind | mutants | killed | survived |",
        "| --- | --- | --- | --- |",
    ]
    for k in kinds:
        r = [v for m, v, _ in results if m.kind == k]
        lines.append(
            f"| {k} | {len(r)} | {sum(v.startswith('killed') for v in r)} | {sum(v == 'survived' for v in r)} |"
        )
    lines += ["", "## Survivors", ""]
    survivors = [(m, v) for m, v, _ in results if v == "survived"]
    lines += [f"- {m.kind}: `{m.target}` {m.operator} ({m.old} -> {m.new})" for m, _ in survivors] or ["None."]
    lines += ["", "## Every mutant", "", "| kind | target | operator | result | s |", "| --- | --- | --- | --- | --- |"]
    lines += [f"| {m.kind} | `{m.target}` | {m.operator} | {v} | {s:.0f} |" for m, v, s in results]
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--jobs", type=int, default=2)
    parser.add_argument("--out", default=None, help="write the report here (Markdown)")
    parser.add_argument("--limit", type=int, default=None, help="run only the first N mutants")
    parser.add_argument("--list", action="store_true", help="list the mutants and stop")
    args = parser.parse_args(argv)
    mutants = code_mutants() + params_mutants() + grammar_mutants()
    if args.list:
        for m in mutants:
            print(f"{m.kind:9} {m.target} {m.operator} -> {m.new}")
        print(f"{len(mutants)} mutants")
        return 0
    mutants = mutants[: args.limit]
    start = time.perf_counter()
    with tempfile.TemporaryDirectory() as workdir:
        _, control, _ = run(None, Path(workdir))
        if control != "survived":
            print(f"control (no mutant) does not pass: {control}")
            return 1
        print(f"control passes; {len(mutants)} mutants, {args.jobs} at a time", flush=True)
        results = []
        with ThreadPoolExecutor(args.jobs) as pool:
            for k, (m, verdict, s) in enumerate(pool.map(lambda m: run(m, Path(workdir)), mutants), start=1):
                results.append((m, verdict, s))
                print(f"[{k}/{len(mutants)}] {m.kind} {m.target} {m.operator}: {verdict} ({s:.0f} s)", flush=True)
    text = report(results, time.perf_counter() - start, args.jobs)
    if args.out:
        Path(args.out).write_text(text)
    print(text.split("## Every mutant")[0])
    return 0 if all(v != "survived" for _, v, _ in results) else 1


if __name__ == "__main__":
    sys.exit(main())
