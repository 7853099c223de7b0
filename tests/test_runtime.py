"""The device setting (auto | cpu | cuda): what it resolves to here, and its errors."""

from __future__ import annotations

import pytest
import torch

from trajsynth.config import validate
from trajsynth.errors import ConfigError
from trajsynth.runtime import resolve_device

from .helpers.project import compose_config


def test_auto_is_cuda_only_where_torch_sees_one():
    expected = "cuda" if torch.cuda.is_available() else "cpu"
    assert resolve_device("auto").type == expected
    assert resolve_device("cpu").type == "cpu"


@pytest.mark.skipif(torch.cuda.is_available(), reason="this machine has CUDA")
def test_cuda_without_a_gpu_names_the_key():
    with pytest.raises(ConfigError, match="generate.device.*no CUDA device"):
        resolve_device("cuda", key="generate.device")


def test_unknown_device_is_a_config_error():
    with pytest.raises(ConfigError, match="device"):
        resolve_device("tpu")
    with pytest.raises(ConfigError, match="device"):
        validate(compose_config("train_decoder", ["device=tpu"]))
