"""Structured configs (dataclasses) that validate every stage's Hydra config."""

from omegaconf import OmegaConf

from ..paths import CONF_DIR, ROOT, SHARED_DIR
from .schema import CONTEXT_VARIANTS, DATA_SOURCES, Config, flatten, register_schema, validate

__all__ = ["CONTEXT_VARIANTS", "DATA_SOURCES", "Config", "flatten", "load_config", "register", "validate"]


def register() -> None:
    """Make the schema and the path resolvers known to Hydra (idempotent)."""
    register_schema()
    if not OmegaConf.has_resolver("repo_root"):
        OmegaConf.register_new_resolver("repo_root", lambda: str(ROOT))
    if not OmegaConf.has_resolver("shared_root"):
        OmegaConf.register_new_resolver("shared_root", lambda: str(SHARED_DIR))
    if not OmegaConf.has_resolver("stage_help"):
        from .help import stage_help  # lazy: it reads dvc.yaml files, needed only to render --help

        OmegaConf.register_new_resolver("stage_help", stage_help)


def load_config(stage: str, overrides: list[str] = ()) -> Config:
    """The validated config ``stage`` runs with (``conf/<stage>.yaml`` and params.yaml), for code
    outside a Hydra entry point: benchmarks, scripts, notebooks."""
    # lazy: Hydra's compose API is for code outside an entry point, which the stages never need
    from hydra import compose, initialize_config_dir
    from hydra.core.global_hydra import GlobalHydra

    register()
    GlobalHydra.instance().clear()
    with initialize_config_dir(config_dir=str(CONF_DIR), version_base="1.3"):
        return validate(compose(config_name=stage, overrides=list(overrides)))
