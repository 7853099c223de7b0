"""Profiles written into ``params.yaml``, so that what DVC records is what a stage runs with.

A profile (``conf/profile/<name>.yaml``) is a set of smaller values for a quick look or the
tests. Given on the command line (``python src/<stage>.py profile=quick``) it changes one ad-hoc
run. For ``dvc repro`` it must not be applied at compose time: DVC reads the values of each
stage's ``params`` from ``params.yaml`` and would record values the stage never used. So the
profile is written into ``params.yaml`` itself, comments and order kept:

    python -m trajsynth.config.profile quick      # then: dvc repro;  back: git checkout params.yaml
"""

from __future__ import annotations

import argparse
import sys
from io import StringIO
from pathlib import Path
from typing import Any

import yaml

from ..errors import ConfigError
from ..io import write_text
from ..paths import ROOT

PROFILE_DIR = ROOT / "conf" / "profile"


def profile_names(profile_dir: Path = PROFILE_DIR) -> list[str]:
    return sorted(p.stem for p in profile_dir.glob("*.yaml"))


def profile_values(name: str, profile_dir: Path = PROFILE_DIR) -> dict[str, Any]:
    """The values a profile sets, as a nested dict (its ``# @package _global_`` header is a comment)."""
    path = profile_dir / f"{name}.yaml"
    if not path.is_file():
        raise ConfigError("profile", f"got {name!r}; allowed: {' | '.join(profile_names(profile_dir))}")
    values = yaml.safe_load(path.read_text()) or {}
    if not isinstance(values, dict):
        raise ConfigError("profile", f"{path} must hold a mapping of config keys")
    return values


def _merge(target: Any, values: dict[str, Any], prefix: str) -> list[str]:
    """Set ``values`` into the round-trip mapping ``target``; returns the dotted keys changed."""
    changed = []
    for key, value in values.items():
        dotted = f"{prefix}{key}"
        if isinstance(value, dict):
            if not isinstance(target.get(key), dict):
                target[key] = {}
            changed += _merge(target[key], value, dotted + ".")
        elif target.get(key) != value:
            target[key] = value
            changed.append(dotted)
    return changed


def apply_profile(params_path: Path, name: str, profile_dir: Path = PROFILE_DIR) -> list[str]:
    """Write profile ``name``'s values into ``params_path`` (atomically); returns the keys changed."""
    from ruamel.yaml import YAML  # round-trip YAML: params.yaml keeps its comments and key order

    rt = YAML()
    rt.width = 4096  # never fold the long comment lines
    rt.indent(mapping=2, sequence=4, offset=2)  # the file's own style: "  - item"
    values = profile_values(name, profile_dir)
    params = rt.load(params_path.read_text())
    changed = _merge(params, values, "")
    out = StringIO()
    rt.dump(params, out)
    write_text(params_path, out.getvalue())  # atomic: a temporary name, then rename
    return changed


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m trajsynth.config.profile", description=__doc__.split("\n\n")[0])
    parser.add_argument("profile", help=f"one of: {', '.join(profile_names())}")
    parser.add_argument(
        "--params", type=Path, default=ROOT / "params.yaml", help="the params file (default: %(default)s)"
    )
    args = parser.parse_args(argv)
    try:
        changed = apply_profile(args.params, args.profile)
    except ConfigError as err:
        print(f"error: {err}", file=sys.stderr)  # the CLI's answer, not a log line
        return 2
    print(f"{args.params}: profile {args.profile} set {len(changed)} values" + "".join(f"\n  {k}" for k in changed))
    return 0


if __name__ == "__main__":
    sys.exit(main())
