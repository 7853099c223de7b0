"""Training settings for tests that call the training loops: the train_decoder / train_encoder
sections of params.yaml (their one home), typed by the schema, with what a test changes."""

from __future__ import annotations

from tests.helpers.params import PARAMS
from trajsynth.config.schema import TrainDecoderConfig, TrainEncoderConfig

LOSS_WEIGHTS = {k: PARAMS[k] for k in ("alpha", "beta", "gamma")}  # Equation 3-15, as train_decoder takes them


def decoder_training(**changes) -> TrainDecoderConfig:
    """The decoder training params.yaml runs (thesis Section 5-4-1), with ``changes``."""
    return TrainDecoderConfig(**{**PARAMS["train_decoder"], **changes})


def encoder_training(**changes) -> TrainEncoderConfig:
    """The encoder training params.yaml runs (thesis Section 4-4), with ``changes``."""
    return TrainEncoderConfig(**{**PARAMS["train_encoder"], **changes})
