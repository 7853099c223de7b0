"""Values for tests that call the library directly: params.yaml's (their one home), with what a
test changes."""

from __future__ import annotations

import yaml

from trajsynth.models.decoder import DecoderConfig, context_dim_for
from trajsynth.models.encoder import EncoderConfig
from trajsynth.paths import ROOT

PARAMS = yaml.safe_load((ROOT / "params.yaml").read_text())


def decoder_config(**changes) -> DecoderConfig:
    """The decoder params.yaml trains (the thesis's 2 x 256 LSTM, 5 + 5 mixtures), with ``changes``."""
    sizes = dict(
        context_dim=context_dim_for(PARAMS["context"], PARAMS["encoder"]["embed_dim"]),
        **PARAMS["decoder"],
        n_mix_trans=PARAMS["n_mix_trans"],
        n_mix_rot=PARAMS["n_mix_rot"],
        dropout=PARAMS["dropout"],
    )
    return DecoderConfig(**{**sizes, **changes})


def encoder_config(pc_dim: int, lang_dim: int, **changes) -> EncoderConfig:
    """The encoder params.yaml trains (the sizes of thesis Section 4-2), with ``changes``."""
    return EncoderConfig(pc_dim=pc_dim, lang_dim=lang_dim, **{**PARAMS["encoder"], **changes})


def synthetic_args(**changes) -> dict:
    """generate_synthetic's keyword arguments: params.yaml's data.synthetic (the real dataset's
    sizes and the tracked difficulty), with ``changes`` (a size, a knob, the seed)."""
    return {"seed": 0, **PARAMS["data"]["synthetic"], **changes}
