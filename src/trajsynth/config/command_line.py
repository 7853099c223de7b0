"""A stage's command line checked before Hydra starts: a config mistake ends in one ``error:`` line
and exit status 2, before any MLflow run or folder is opened.

Hydra reports its own composition errors (``dropoutt=0.2``, ``data=nonexistent``) in several lines
with exit status 1, and its ``+`` appends a key the schema does not have (``+foo=1``) that the
stage would ignore. So each stage script calls :func:`check_command_line` first: it composes the
config its overrides give and validates it, as the stage would; for a sweep, the first job's and
each other value of each swept key, so that no job of a sweep fails on its config after the
others have started.
"""

from __future__ import annotations

import itertools
import sys
from collections.abc import Sequence
from pathlib import Path

import yaml
from hydra import compose, initialize_config_dir
from hydra.core.global_hydra import GlobalHydra
from hydra.core.override_parser.overrides_parser import OverridesParser
from hydra.errors import HydraException, MissingConfigException
from omegaconf.errors import OmegaConfBaseException

from ..errors import TrajsynthError, why
from ..paths import CONF_DIR, ROOT
from . import register, validate
from .schema import suggest_key

# Flags that hand the command line to Hydra itself (help, config printing, completion, another
# config): nothing of the stage runs, so nothing is checked here.
HYDRA_OWN = ("-h", "--help", "--hydra-help", "--version", "-c", "--cfg", "-i", "--info", "-p", "--package")
HYDRA_OWN += ("-sc", "--shell-completion", "-cp", "--config-path", "-cn", "--config-name", "-cd", "--config-dir")
HYDRA_OWN += ("--experimental-rerun",)


# At most this many values of one swept key are checked before the sweep starts (each is a compose).
MAX_CHECKED_VALUES = 64


def _sweep_jobs(parser: OverridesParser, overrides: Sequence[str]) -> list[tuple[str | None, list[str]]]:
    """The command lines to check for a sweep: each sweep (``dropout=0,0.2``, ``range(0,5)``) at its
    first value, then each other value of each swept key with the rest at their first, so a value
    that only a later job would get (``dropout=0,7``) is refused before any job starts. Each with
    the override naming that value (None for the first)."""
    fixed, values = [], {}
    for text, o in zip(overrides, parser.parse_overrides(list(overrides)), strict=True):
        if not o.is_sweep_override():
            fixed.append((text, None))
            continue
        try:
            swept = list(itertools.islice(o.sweep_string_iterator(), MAX_CHECKED_VALUES))
        except Exception:  # noqa: BLE001 - a glob over a group's options: Hydra checks it as it sweeps
            continue
        key = o.get_key_element()
        fixed.append((f"{key}={swept[0]}", key))
        values[key] = swept[1:]
    first = [text for text, _ in fixed]
    jobs: list[tuple[str | None, list[str]]] = [(None, first)]
    for key, rest in values.items():
        for v in rest:
            jobs.append((f"{key}={v}", [f"{key}={v}" if k == key else text for text, k in fixed]))
    return jobs


OPTIONAL_GROUPS = ("experiment", "ablation", "profile", "hparams_search", "params")


def _missing_option(overrides: Sequence[str]) -> str | None:
    """An override choosing an option that is not there in an optional group (``experiment=nope``),
    which Hydra would silently skip."""
    for text in overrides:
        key, _, value = text.lstrip("+").partition("=")
        if key in OPTIONAL_GROUPS and value not in ("", "null"):
            options = sorted(p.stem for p in (CONF_DIR / key).glob("*.yaml"))
            for v in value.split(","):
                if "(" not in v and v not in options:
                    return f"{text}: no such option; allowed: {' | '.join(options)}"
    return None


def explain(err: Exception, overrides: Sequence[str], culprit: str | None = None) -> str:
    """Hydra's message in one line, naming the override it concerns."""
    if isinstance(err, MissingConfigException) and err.options:
        group = (err.missing_cfg_file or "").rsplit("/", 1)[0]
        given = next((o for o in overrides if o.lstrip("+~").split("=", 1)[0] == group), group)
        return f"{given}: no such option; allowed: {' | '.join(sorted(err.options))}"
    lines = [line.strip() for line in str(err).splitlines() if line.strip()]
    first = lines[0] if lines else type(err).__name__
    if first.startswith("Could not override '"):
        key = first.split("'")[1]
        given = next((o for o in overrides if o.split("=", 1)[0] == key), key)
        near = suggest_key(key)
        return f"{given}: no such key" + (f"; did you mean {near}?" if near else "")
    cause = err.__cause__
    detail = str(cause).splitlines()[0].strip() if cause is not None and str(cause).strip() else ""
    where = f"{culprit}: " if culprit and culprit not in first else ""
    return where + "; ".join(x for x in (first, detail) if x)


def yaml_syntax(err: yaml.YAMLError) -> str:
    """A config file that is not YAML (params.yaml, a conf/ file) in one line:
    ``file:line:column: not valid YAML (what the parser expected)``, the file relative to the
    repository. Hydra lets PyYAML's error through with a traceback of dozens of lines."""
    mark = getattr(err, "problem_mark", None) or getattr(err, "context_mark", None)
    if mark is None:
        return f"a config file is not valid YAML ({why(err)})"
    path = Path(mark.name)
    shown = path.relative_to(ROOT) if path.is_absolute() and path.is_relative_to(ROOT) else path
    context, problem = getattr(err, "context", None), getattr(err, "problem", None) or type(err).__name__
    return f"{shown}:{mark.line + 1}:{mark.column + 1}: not valid YAML ({'; '.join(filter(None, (context, problem)))})"


def _culprit(config_name: str, overrides: Sequence[str]) -> str | None:
    """The first override that fails on its own (for a message that does not name one)."""
    for text in overrides:
        try:
            with initialize_config_dir(config_dir=str(CONF_DIR), version_base="1.3"):
                compose(config_name=config_name, overrides=[text])
        except Exception:  # noqa: BLE001 - any failure names it
            return text
        finally:
            GlobalHydra.instance().clear()
    return None


def check_command_line(config_name: str, argv: Sequence[str] | None = None) -> None:
    """Compose and validate ``config_name`` with the overrides of ``argv`` (default: sys.argv);
    on a mistake print one ``error:`` line and exit with status 2."""
    args = list(sys.argv[1:] if argv is None else argv)
    if any(a.split("=", 1)[0] in HYDRA_OWN for a in args):
        return
    overrides = [a for a in args if not a.startswith("-")]
    register()
    GlobalHydra.instance().clear()
    missing = _missing_option(overrides)
    if missing:
        _fail(missing)
    job: tuple[str | None, list[str]] = (None, overrides)  # the one being checked
    try:
        parser = OverridesParser.create()
        with initialize_config_dir(config_dir=str(CONF_DIR), version_base="1.3"):
            for job in _sweep_jobs(parser, overrides):
                validate(compose(config_name=config_name, overrides=job[1]))
    except TrajsynthError as err:
        _fail(f"the sweep's job with {job[0]}: {err}" if job[0] else str(err))
    except yaml.YAMLError as err:
        _fail(yaml_syntax(err))
    except (HydraException, OmegaConfBaseException, AssertionError, ValueError) as err:
        # AssertionError: Hydra's answer to +key.sub=1 under a null section
        GlobalHydra.instance().clear()
        _fail(explain(err, overrides, _culprit(config_name, overrides)))
    finally:
        GlobalHydra.instance().clear()


def _fail(message: str) -> None:
    print(f"error: {message}", file=sys.stderr, flush=True)
    raise SystemExit(2)
