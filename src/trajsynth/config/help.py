"""`python src/<stage>.py --help`: what the stage does (its script's docstring), what it reads and
writes and the values DVC tracks for it (its entry in dvc.yaml), before Hydra's config listing."""

from __future__ import annotations

import ast
import json
from pathlib import Path

import yaml

from ..paths import ROOT
from .pipeline import stage_entry, tracked_keys


def params_file(entry: dict) -> str:
    """The params file an entry's ``params:`` reads (``params.yaml`` unless it names one)."""
    named = [next(iter(i)) for i in entry.get("params") or [] if isinstance(i, dict)]
    return named[0] if named else "params.yaml"


def tracked_values(entry: dict, root: Path = ROOT) -> list[str]:
    """``key: value`` for every value DVC tracks for the stage, sections unfolded, from its params file."""
    path = root / params_file(entry)
    values = yaml.safe_load(path.read_text()) if path.exists() else {}

    def leaves(prefix: str, node) -> list[str]:
        if isinstance(node, dict):
            return [line for k, v in node.items() for line in leaves(f"{prefix}.{k}", v)]
        return [f"  {prefix}: {json.dumps(node) if isinstance(node, list | dict) else node}"]

    lines = []
    for key in tracked_keys(entry):
        node = values
        for part in key.split("."):
            node = node.get(part) if isinstance(node, dict) else None
        lines += leaves(key, node)
    return lines


def stage_help(stage: str, root: Path = ROOT) -> str:
    script = root / "src" / f"{stage}.py"
    lines = []
    if script.exists():
        lines.append((ast.get_docstring(ast.parse(script.read_text())) or "").strip())
    found = stage_entry(stage, root=root)
    if found is None:
        lines.append(f"\n(`{stage}` is not a pipeline stage: `dvc repro` does not run it.)")
        return "\n".join(lines)
    pipeline, entry = found

    def names(items, data_only=False):
        paths = [next(iter(i)) if isinstance(i, dict) else str(i) for i in items or []]
        # data_only: the data a stage reads, not its code, config or the other stages' run records
        return ", ".join(p for p in paths if not (data_only and (p.startswith(("src/", "conf/")) or "/runs/" in p)))

    outs = [*entry.get("outs", []), *entry.get("metrics", []), *entry.get("plots", [])]
    values = tracked_values(entry, root)
    lines += [
        "",
        f"Stage of {pipeline} ({entry['cmd']}).",
        f"Reads:  {names(entry.get('deps'), data_only=True) or '(nothing but code and config)'}",
        f"Writes: {names(outs)}",
        f"Values DVC tracks for it ({params_file(entry)}; `dvc params diff` shows a change):",
        *(values or ["  (none)"]),
    ]
    return "\n".join(lines)
