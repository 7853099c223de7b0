"""`python src/<stage>.py --help`: what the stage does (its script's docstring), what it reads and
writes and the values DVC tracks for it (its entry in dvc.yaml), before Hydra's config listing."""

from __future__ import annotations

import ast
from pathlib import Path

from ..paths import ROOT
from .pipeline import stage_entry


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
    lines += [
        "",
        f"Stage of {pipeline} ({entry['cmd']}).",
        f"Reads:  {names(entry.get('deps'), data_only=True) or '(nothing but code and config)'}",
        f"Writes: {names(outs)}",
        f"Tracked values (params.yaml; `dvc params diff` shows a change): {names(entry.get('params'))}",
    ]
    return "\n".join(lines)
