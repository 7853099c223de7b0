"""Both pipelines' dvc.yaml, written from one template (``pipelines/stages.yaml``).

The synthetic pipeline (``dvc.yaml``) and the real one (``pipelines/real/dvc.yaml``) run the same
scripts on different folders and params files, so each stage is described once and rendered
for each pipeline. Two files rather than one ``foreach`` over the sources: ``dvc repro`` with no
target must run the default (synthetic) pipeline alone, and each pipeline keeps its own dvc.lock.

The deps rule, one sentence: **a stage depends on the data it reads, its script, every conf/
file it composes (conf/params/ aside, whose values DVC tracks key by key as params) and every
src/trajsynth package its script imports.** The template holds the data, params and outs; this
module adds the rest: the conf files from Hydra's own record of what it composed (and the whole
group a stage's sweep walks), the packages from the import statements of the script and of each
module they reach.

    python -m trajsynth.config.dvc_yaml            # write both files
    python -m trajsynth.config.dvc_yaml --check    # exit 1 if either differs (tests run this)
"""

from __future__ import annotations

import argparse
import ast
import functools
import re
import string
import sys
from collections.abc import Iterable
from pathlib import Path
from typing import Any

import yaml
from hydra import compose, initialize_config_dir
from hydra.core.global_hydra import GlobalHydra
from omegaconf import OmegaConf

from ..io import write_text
from ..paths import ROOT
from . import register

TEMPLATE = Path("pipelines") / "stages.yaml"
FIELDS = ("desc", "wdir", "cmd", "deps", "params", "outs", "metrics")  # the order a rendered stage lists them in


# --------------------------------------------------------------------------- code deps


def _module_file(root: Path, name: str) -> Path | None:
    base = root / "src" / Path(*name.split("."))
    for f in (base.with_suffix(".py"), base / "__init__.py"):
        if f.exists():
            return f
    return None


def _imports(path: Path, module: str) -> set[str]:
    """trajsynth modules imported anywhere in ``path``, function bodies included."""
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


def imported_modules(script: Path, root: Path = ROOT) -> list[Path]:
    """Every trajsynth module file the script can import: the closure of the import statements of
    the script and of each module reached (packages' ``__init__`` included), read from the source."""
    todo, seen = sorted(_imports(script, "__main__")), {}
    while todo:
        parts = todo.pop().split(".")
        for k in range(1, len(parts) + 1):  # importing a.b.c runs a/__init__ and a/b/__init__ first
            sub = ".".join(parts[:k])
            f = _module_file(root, sub)
            if f is not None and sub not in seen:
                seen[sub] = f
                todo.extend(_imports(f, sub))
    return sorted(seen.values())


def code_deps(script: Path, root: Path = ROOT) -> list[str]:
    """The script's trajsynth packages as dvc.yaml deps: a package's folder, a top-level module's file."""
    deps = set()
    for f in imported_modules(script, root):
        rel = f.relative_to(root / "src" / "trajsynth")
        deps.add(str(Path("src/trajsynth") / (rel.parts[0] if len(rel.parts) > 1 else rel)))
    return sorted(deps)


# --------------------------------------------------------------------------- conf deps


def conf_deps(stage: str, overrides: Iterable[str], root: Path = ROOT) -> list[str]:
    return list(_conf_deps(stage, tuple(overrides), root))


@functools.cache  # one Hydra compose per stage and pipeline, however often a test renders
def _conf_deps(stage: str, overrides: tuple[str, ...], root: Path) -> tuple[str, ...]:
    """The conf/ files Hydra composes for ``stage`` with ``overrides``: conf/config.yaml, the
    stage's primary file, each group option it chose, and the whole group its sweep walks;
    conf/params/ left out (DVC tracks those values as params)."""
    conf = root / "conf"
    register()
    GlobalHydra.instance().clear()
    with initialize_config_dir(config_dir=str(conf), version_base="1.3"):
        cfg = compose(config_name=stage, overrides=list(overrides), return_hydra_config=True)
    found = {"conf/config.yaml", f"conf/{stage}.yaml"}
    for group, option in OmegaConf.to_container(cfg.hydra.runtime.choices).items():
        path = conf / group.split("@")[0] / f"{option}.yaml"
        if option is not None and path.exists() and not group.startswith("params"):
            found.add(str(path.relative_to(root)))
    swept = cfg.hydra.sweeper.get("params")
    for key in swept.keys() if swept else ():
        if (conf / key).is_dir():  # a sweep over a group's options (ablation: glob(*)) reads them all
            found.add(f"conf/{key}")
    return tuple(sorted(found))


# --------------------------------------------------------------------------- rendering


def _for(value: Any, pipeline: str) -> list:
    """A template field: a list for both pipelines, or ``{all: [...], <pipeline>: [...]}``."""
    if isinstance(value, dict) and set(value) <= {"all", "synthetic", "real"}:
        return [*(value.get("all") or []), *(value.get(pipeline) or [])]
    return list(value or [])


def _substitute(item: Any, folders: dict[str, str]) -> Any:
    if isinstance(item, str):
        return string.Template(item).substitute(folders)
    if isinstance(item, dict):
        return {_substitute(k, folders): _substitute(v, folders) for k, v in item.items()}
    if isinstance(item, list):
        return [_substitute(v, folders) for v in item]
    return item


def render_stage(name: str, spec: dict, pipe: dict, pipeline: str, root: Path = ROOT) -> dict:
    folders = pipe["folders"]
    script = f"src/{name}.py"
    overrides = list(pipe.get("overrides") or [])
    inputs = _substitute(_for(spec.get("deps"), pipeline), folders)
    deps = [*inputs, script, *conf_deps(name, overrides, root), *code_deps(root / script, root)]
    keys = _for(spec.get("params"), pipeline)
    params = keys if pipe["params"] == "params.yaml" else [{pipe["params"]: keys}]
    stage = {
        "desc": _substitute(spec["desc"], folders).strip() if spec.get("desc") else None,
        "wdir": pipe.get("wdir"),
        "cmd": " ".join(["python", script, *overrides]),
        "deps": list(dict.fromkeys(deps)),
        "params": params if keys else None,
        "outs": _substitute(_for(spec.get("outs"), pipeline), folders),
        "metrics": _substitute(_for(spec.get("metrics"), pipeline), folders),
    }
    return {k: stage[k] for k in FIELDS if stage[k]}


def render(pipeline: str, template: dict, root: Path = ROOT) -> str:
    """The text of ``pipeline``'s dvc.yaml."""
    pipe = template["pipelines"][pipeline]
    body = {}
    if pipe.get("plots"):
        body["plots"] = pipe["plots"]
    body["stages"] = {
        name: render_stage(name, template["stages"][name], pipe, pipeline, root) for name in pipe["stages"]
    }
    header = "".join(f"# {line}".rstrip() + "\n" for line in pipe["header"].strip().splitlines())
    note = f"# Written by `python -m trajsynth.config.dvc_yaml` from {TEMPLATE}: edit that file, not this one.\n"
    text = yaml.safe_dump(body, sort_keys=False, default_flow_style=False, width=110, allow_unicode=True)
    text = re.sub(r"\n(  [a-z_]+:\n)", r"\n\n\1", text)  # a blank line before each stage
    return note + header + text


def load_template(root: Path = ROOT) -> dict:
    return yaml.safe_load((root / TEMPLATE).read_text())


def rendered(root: Path = ROOT) -> dict[Path, str]:
    """{dvc.yaml path: its rendered text} for both pipelines."""
    template = load_template(root)
    return {root / p["file"]: render(name, template, root) for name, p in template["pipelines"].items()}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m trajsynth.config.dvc_yaml", description=__doc__.split("\n")[0])
    parser.add_argument("--check", action="store_true", help="exit 1 if a dvc.yaml differs from its rendering")
    args = parser.parse_args(argv)
    stale = []
    for path, text in rendered().items():
        if path.exists() and path.read_text() == text:
            continue
        if args.check:
            stale.append(str(path.relative_to(ROOT)))
        else:
            write_text(path, text)
            print(f"wrote {path.relative_to(ROOT)}")
    if stale:
        print(
            f"error: {', '.join(stale)} differ from {TEMPLATE}: run python -m trajsynth.config.dvc_yaml",
            file=sys.stderr,
        )
        return 1
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
