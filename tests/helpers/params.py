"""Values for tests that call the library directly: params.yaml's (their one home), with what a
test changes."""

from __future__ import annotations

import dataclasses
import functools

import yaml

from trajsynth.config import load_config
from trajsynth.config.schema import EvaluateConfig, FlowEvalConfig
from trajsynth.data.preprocess import PreprocessSettings
from trajsynth.evaluation.folds import FoldSettings
from trajsynth.models.decoder import TrajectoryDecoderConfig, context_dim_for
from trajsynth.models.encoder import DMEEncoderConfig
from trajsynth.paths import ROOT

PARAMS = yaml.safe_load((ROOT / "params.yaml").read_text())


def decoder_config(**changes) -> TrajectoryDecoderConfig:
    """The decoder params.yaml trains (the thesis's 2 x 256 LSTM, 5 + 5 mixtures), with ``changes``."""
    sizes = dict(
        context_dim=context_dim_for(PARAMS["context"], PARAMS["encoder"]["embed_dim"]),
        **PARAMS["decoder"],
        n_mix_trans=PARAMS["n_mix_trans"],
        n_mix_rot=PARAMS["n_mix_rot"],
        dropout=PARAMS["dropout"],
    )
    return TrajectoryDecoderConfig(**{**sizes, **changes})


def encoder_config(pc_dim: int, lang_dim: int, **changes) -> DMEEncoderConfig:
    """The encoder params.yaml trains (the sizes of thesis Section 4-2), with ``changes``."""
    return DMEEncoderConfig(pc_dim=pc_dim, lang_dim=lang_dim, **{**PARAMS["encoder"], **changes})


def preprocess_settings(**changes) -> PreprocessSettings:
    """params.yaml's preprocess section with its data.test_fraction and seed, with ``changes``."""
    p = {**PARAMS["preprocess"], "voxel_sizes": tuple(PARAMS["preprocess"]["voxel_sizes"])}
    return PreprocessSettings(
        **{**p, "test_fraction": PARAMS["data"]["test_fraction"], "seed": PARAMS["seed"], **changes}
    )


def synthetic_args(**changes) -> dict:
    """generate_synthetic's keyword arguments: params.yaml's data.synthetic (the real dataset's
    sizes and the tracked difficulty), with ``changes`` (a size, a knob, the seed)."""
    return {"seed": 0, **PARAMS["data"]["synthetic"], **changes}


# What the fold tests were written against: small fixed choices, so a tuned value in params.yaml
# (which the published numbers use) never moves a hand-computed expectation.
FOLD_TEST_VALUES = dict(
    models=["full"],
    patience=10,
    encoder_patience=0,
    bias_grid=[0.0],
    n_samples=10,
    k=5,
    chance_draws=10,
    pool_pairs=5,
    pool_temperature=0.035,
    pool_pairs_grid=[],  # no pool grid: the two values above, fixed
    pool_temperature_grid=[],
    control_candidates=100,
    decodings=[],
    guided=False,
)


@functools.cache
def _evaluate() -> EvaluateConfig:
    return load_config("crossval").evaluate  # params.yaml's section, validated by the schema


def flow_section(**changes) -> FlowEvalConfig:
    """params.yaml's evaluate.flow, enabled, with ``changes`` (a tiny network, few steps)."""
    return dataclasses.replace(_evaluate().flow, **{"enabled": True, **changes})


def evaluate_section(**changes) -> EvaluateConfig:
    """params.yaml's evaluate section with :data:`FOLD_TEST_VALUES` and ``changes``; no flow unless
    ``flow=`` gives one (:func:`flow_section`)."""
    flow = changes.pop("flow", None) or dataclasses.replace(_evaluate().flow, enabled=False)
    return dataclasses.replace(_evaluate(), **{**FOLD_TEST_VALUES, **changes, "flow": flow})


def fold_settings(seed: int = 0, nets: dict | None = None, **evaluate) -> FoldSettings:
    """A fold's settings with :func:`evaluate_section` (``evaluate`` its changes) and no networks
    unless ``nets`` gives them (encoder, encoder_training, decoder, decoder_training, loss_weights)."""
    none = dict(encoder=None, encoder_training=None, decoder=None, decoder_training=None, loss_weights=None)
    return FoldSettings(evaluate=evaluate_section(**evaluate), **{**none, **(nets or {})}, seed=seed, device="cpu")
