"""Structured configs (dataclasses) that validate every stage's Hydra config."""

from omegaconf import OmegaConf

from ..paths import ROOT, SHARED_DIR
from .schema import CONTEXT_VARIANTS, DATA_SOURCES, Config, flatten, register_schema, validate

__all__ = ["CONTEXT_VARIANTS", "DATA_SOURCES", "Config", "flatten", "register", "validate"]


def register() -> None:
    """Make the schema and the path resolvers known to Hydra (idempotent)."""
    register_schema()
    if not OmegaConf.has_resolver("repo_root"):
        OmegaConf.register_new_resolver("repo_root", lambda: str(ROOT))
    if not OmegaConf.has_resolver("shared_root"):
        OmegaConf.register_new_resolver("shared_root", lambda: str(SHARED_DIR))
    if not OmegaConf.has_resolver("stage_help"):
        from .help import stage_help

        OmegaConf.register_new_resolver("stage_help", stage_help)
