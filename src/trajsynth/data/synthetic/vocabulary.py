"""The generator's words, loaded once from ``vocabulary.yaml`` beside this module.

The file is package data (pyproject.toml), so an installed package reads its own copy. It is
checked on load, so a typo in it (a family name, a missing table) fails at import with the
file and the entry named, instead of silently falling back to generic wording.
"""

from __future__ import annotations

from dataclasses import dataclass
from importlib import resources

import yaml

from .families import FAMILIES


@dataclass(frozen=True)
class ObjectKind:
    noun: str  # what the instructions call the object
    families: dict  # family -> weight of a part of this object having it
    things: tuple  # what it dispenses or works on (drinks, paper, ...)
    purposes: dict  # family -> purpose phrases ("{thing}" is filled in)


@dataclass(frozen=True)
class Vocabulary:
    colours: dict  # name -> (r, g, b)
    kinds: tuple  # ObjectKind, ...
    templates: dict  # family -> a part's first manual step
    second_step_templates: dict  # family -> a part's second manual step
    generic_purposes: dict  # family -> purposes of a kind that lists none for it
    vague_templates: tuple  # steps that fit several families (instruction_ambiguity)
    part_words: tuple
    vessels: tuple
    outlets: tuple
    counts: tuple
    positions_by_count: dict  # number of parts of one family on one object -> options of position words
    ordinals: tuple


def _phrases(where: str, value) -> tuple:
    if not (isinstance(value, list) and value and all(isinstance(v, str) and v for v in value)):
        raise ValueError(f"{where}: expected a non-empty list of strings, got {value!r}")
    return tuple(value)


def _per_family(where: str, value) -> dict:
    if not isinstance(value, dict) or set(value) != set(FAMILIES):
        got = list(value) if isinstance(value, dict) else value
        raise ValueError(f"{where}: expected one entry per family {list(FAMILIES)}, got {got!r}")
    return {f: _phrases(f"{where}.{f}", v) for f, v in value.items()}


def _kind(where: str, entry) -> ObjectKind:
    if not isinstance(entry, dict) or set(entry) != {"noun", "families", "things", "purposes"}:
        raise ValueError(f"{where}: expected the keys noun, families, things, purposes, got {entry!r}")
    noun, families, purposes = entry["noun"], entry["families"], entry["purposes"]
    if not (isinstance(noun, str) and noun):
        raise ValueError(f"{where}.noun: expected a word, got {noun!r}")
    if not (
        isinstance(families, dict)
        and families
        and all(f in FAMILIES and isinstance(w, int) and w > 0 for f, w in families.items())
    ):
        raise ValueError(f"{where}.families: expected family -> positive integer weight, got {families!r}")
    if not (isinstance(purposes, dict) and set(purposes) <= set(families)):
        raise ValueError(
            f"{where}.purposes: expected phrases for families of this kind {list(families)}, got {purposes!r}"
        )
    return ObjectKind(
        noun=noun,
        families=dict(families),
        things=_phrases(f"{where}.things", entry["things"]),
        purposes={f: _phrases(f"{where}.purposes.{f}", p) for f, p in purposes.items()},
    )


def load_vocabulary(path) -> Vocabulary:
    """The vocabulary in the YAML file ``path`` (a path or an importlib.resources file);
    ValueError naming the file and the entry when it is malformed."""
    data = yaml.safe_load(path.read_text(encoding="utf-8"))
    expected = (
        "colours",
        "object_kinds",
        "templates",
        "second_step_templates",
        "generic_purposes",
        "vague_templates",
        "part_words",
        "vessels",
        "outlets",
        "counts",
        "positions_by_count",
        "ordinals",
    )
    if not isinstance(data, dict) or set(data) != set(expected):
        got = sorted(data) if isinstance(data, dict) else data
        raise ValueError(f"{path}: expected the keys {list(expected)}, got {got!r}")
    colours = data["colours"]
    if not (
        isinstance(colours, dict)
        and colours
        and all(
            isinstance(rgb, list) and len(rgb) == 3 and all(isinstance(c, int) and 0 <= c <= 255 for c in rgb)
            for rgb in colours.values()
        )
    ):
        raise ValueError(f"{path}: colours: expected name -> [r, g, b] in 0..255, got {colours!r}")
    kinds = data["object_kinds"]
    if not (isinstance(kinds, list) and kinds):
        raise ValueError(f"{path}: object_kinds: expected a non-empty list, got {kinds!r}")
    positions = data["positions_by_count"]
    if not (
        isinstance(positions, dict)
        and all(
            isinstance(n, int)
            and isinstance(options, list)
            and options
            and all(isinstance(o, list) and len(o) == n for o in options)
            for n, options in positions.items()
        )
    ):
        raise ValueError(f"{path}: positions_by_count: expected count -> lists of that many words, got {positions!r}")
    return Vocabulary(
        colours={name: tuple(rgb) for name, rgb in colours.items()},
        kinds=tuple(_kind(f"{path}: object_kinds[{i}]", k) for i, k in enumerate(kinds)),
        templates=_per_family(f"{path}: templates", data["templates"]),
        second_step_templates=_per_family(f"{path}: second_step_templates", data["second_step_templates"]),
        generic_purposes=_per_family(f"{path}: generic_purposes", data["generic_purposes"]),
        vague_templates=_phrases(f"{path}: vague_templates", data["vague_templates"]),
        part_words=_phrases(f"{path}: part_words", data["part_words"]),
        vessels=_phrases(f"{path}: vessels", data["vessels"]),
        outlets=_phrases(f"{path}: outlets", data["outlets"]),
        counts=_phrases(f"{path}: counts", data["counts"]),
        positions_by_count={
            n: tuple(_phrases(f"{path}: positions_by_count.{n}", o) for o in options)
            for n, options in positions.items()
        },
        ordinals=_phrases(f"{path}: ordinals", data["ordinals"]),
    )


VOCABULARY = load_vocabulary(resources.files(__package__).joinpath("vocabulary.yaml"))
