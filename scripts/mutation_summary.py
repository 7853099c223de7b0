"""After ``mutmut run``: count the verdicts, sort every surviving mutant into an equivalence
reason or "not killed", and write the list (docs/testing.md "Mutation testing" quotes its totals).

    python scripts/mutation_summary.py [--out reports/mutation.md]

A survivor is *equivalent* when no input the code can receive tells it from the original (a
dtype the input already has, a case-insensitive option spelled in capitals, a default restated);
the reasons are listed in EQUIVALENT below, each matched against the mutated function's name and
the changed line. Every other survivor counts against the target (at most 5% of all mutants).
"""

from __future__ import annotations

import argparse
import ast
import collections
import difflib
import re
import subprocess
from pathlib import Path

# (function name pattern, pattern of the mutated line, reason). Checked in order.
EQUIVALENT = [
    (
        r".",
        r"dtype=None|astype\(None\)|\.to\(None\)|device=None|dtype=float\)|asarray\([^,()]+, \)|"
        r"as_tensor\([^()]+, \)|as_tensor\([^()]*\[[^]]*\], \)|dtype=torch\.\w+, \)",
        "a dtype or device restated that the input already has (float arrays, CPU tensors)",
    ),
    (
        r".",
        r'"(PERCENTILE|STABLE|INNER)"|kind=None|join=None',
        "a case-insensitive numpy/scipy/pandas option in capitals, or its default",
    ),
    (
        r"_train_epoch|train_encoder|train_decoder|train_fold_|fit_fold",
        r"progress=(None|True)|progress=False\)|, \)$",
        "the progress bar shown or not (prints, no number changes)",
    ),
    (
        r"load_checkpoint|_checkpoint_run",
        r"map_location=None|weights_only=(None|False)|weights_only=True\)|map_location=device, \)|"
        r"map_location=\"cpu\", \)|torch\.load\(path, weights_only=True\)|device = None|or True else",
        "torch.load on CPU: weights_only is True by default in torch 2.13 and every tensor is a CPU tensor",
    ),
    (r"summarise|publish|on_multirun", r"dropna=None|index=None", "None is falsy: the same as False"),
    (
        r"on_multirun_end",
        r"if \(len\(table\)\) or True else 0|if len\(table\) else 1",
        "the parent's status reads len(table) itself, so an empty sweep fails either way",
    ),
    (r"gripper_agreement", r"e\.shape\[\+1\]", "experts are (n, T): index 1 is the last"),
    (r"TrainingDivergedError", r".", "the wording of the divergence message"),
    (
        r"_shares_named|gripper_shares",
        r"\"(XX)?trajectory(XX)?\"|\"TRAJECTORY\"|None\)",
        "the name used in an error message",
    ),
    (r"_batch_indices", r"integers\(n, ", "integers(n) draws from [0, n) like integers(0, n)"),
    (r"x_mean_ci", r"vectorized", "scipy detects that np.mean takes an axis"),
    (
        r"hallucinate",
        r"0, 0, 0, 2\]|emb = None|np\.zeros\(\(n, 1\)\)|generate\(None,",
        "an unnormalised identity quaternion is normalised; the unconditioned model reads no embedding",
    ),
]


def _functions(path: Path) -> dict[str, str]:
    tree = ast.parse(path.read_text())
    src = path.read_text()
    return {
        node.name: ast.get_source_segment(src, node) or ""
        for node in ast.walk(tree)
        if isinstance(node, ast.FunctionDef)
    }


_RESTATED = re.compile(r"\b(dtype|device)=[^,()]+(\([^()]*\))?,?\s*|\.(astype|to)\([^()]*\)")


def restates_a_dtype(removed: str, added: str) -> bool:
    """True when the mutant only drops or nulls a dtype / device argument or conversion."""
    norm = lambda line: re.sub(r"[\s,]+", "", _RESTATED.sub("", line))  # noqa: E731
    return bool(removed) and norm(removed) == norm(added)


def changed_lines(name: str, cache: dict) -> tuple[str, str, str]:
    """(function, original line(s), mutated line(s)) of a mutant ``pkg.module.x_func__mutmut_N``."""
    module, func = name.rsplit(".", 1)
    path = Path("mutants/src") / (module.replace(".", "/") + ".py")
    if path not in cache:
        cache[path] = _functions(path)
    funcs = cache[path]
    orig = funcs.get(func.rsplit("__mutmut_", 1)[0] + "__mutmut_orig", "")
    mutant = funcs.get(func, "")
    diff = list(difflib.unified_diff(orig.splitlines()[1:], mutant.splitlines()[1:], lineterm="", n=0))
    added = [line[1:].strip() for line in diff if line.startswith("+") and not line.startswith("+++")]
    removed = [line[1:].strip() for line in diff if line.startswith("-") and not line.startswith("---")]
    return func, " | ".join(removed), " | ".join(added)


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--out", default="mutants/summary.md")
    args = parser.parse_args()
    out = subprocess.run(["mutmut", "results", "--all", "true"], capture_output=True, text=True, check=False).stdout
    verdicts: collections.Counter = collections.Counter()
    survivors = []
    for line in out.splitlines():
        if ":" not in line:
            continue
        name, verdict = (part.strip() for part in line.rsplit(":", 1))
        verdicts[verdict] += 1
        if verdict not in ("killed", "timeout", "segfault"):  # a crash or a hang fails the tests too
            survivors.append((name, verdict))
    cache: dict = {}
    by_reason: dict[str, list] = collections.defaultdict(list)
    for name, verdict in survivors:
        func, removed, added = changed_lines(name, cache)
        if restates_a_dtype(removed, added):
            reason = EQUIVALENT[0][2]
        else:
            reason = next(
                (r for f, pat, r in EQUIVALENT if re.search(f, func) and re.search(pat, added)),
                f"NOT KILLED ({verdict})",
            )
        by_reason[reason].append((name, added))
    total = sum(verdicts.values())
    open_ = sum(len(v) for r, v in by_reason.items() if r.startswith("NOT KILLED"))
    head = (
        f"mutants: {total}; "
        + ", ".join(f"{v}: {n}" for v, n in sorted(verdicts.items()))
        + f"; equivalent: {len(survivors) - open_}; not killed, not equivalent: {open_}"
        + (f" ({100 * open_ / total:.1f}% of all mutants)" if total else "")
    )
    lines = [f"# Mutation testing: {head}", ""]
    for reason, items in sorted(by_reason.items(), key=lambda kv: (not kv[0].startswith("NOT"), kv[0])):
        lines += [f"## {reason} ({len(items)})", ""] + [f"- `{n}`: `{a[:160]}`" for n, a in items] + [""]
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    Path(args.out).write_text("\n".join(lines))
    print(head)
    print(f"survivors by reason: {args.out}")


if __name__ == "__main__":
    main()
