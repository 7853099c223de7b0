"""The wording of a manual step: a template of the part's family (or a vague one) with its
slots filled from the vocabulary."""

from __future__ import annotations

from .vocabulary import VOCABULARY, ObjectKind


def manual_step(rng, kind: ObjectKind, family: str, slots: dict, second: bool, vague: bool = False) -> str:
    """One manual step; ``vague`` takes wording shared by every family (the vague templates)."""
    v = VOCABULARY
    templates = v.vague_templates if vague else v.second_step_templates[family] if second else v.templates[family]
    if vague and family == "hold_below":  # a cup is held under an outlet, not "worked"
        templates = [t for t in templates if "{part_word}" not in t]
    if not slots.get("position"):  # no position word for a part that is alone of its family
        templates = [t for t in templates if "{position}" not in t] or templates
    purposes = kind.purposes.get(family, v.generic_purposes[family])
    filled = dict(slots)
    filled["purpose"] = purposes[int(rng.integers(len(purposes)))].format(thing=slots["thing"])
    filled["position"] = slots.get("position") or "front"
    filled["part_word"] = v.part_words[int(rng.integers(len(v.part_words)))]
    return templates[int(rng.integers(len(templates)))].format(**filled)


def position_words(rng, n: int) -> tuple:
    """Words telling apart the ``n`` parts of one family on one object ("" for a lone part)."""
    if n == 1:
        return ("",)
    if n in VOCABULARY.positions_by_count:
        options = VOCABULARY.positions_by_count[n]
        return options[int(rng.integers(len(options)))]
    ordinals = VOCABULARY.ordinals
    return ordinals[:n] if n <= len(ordinals) else tuple(f"number {i + 1}" for i in range(n))
