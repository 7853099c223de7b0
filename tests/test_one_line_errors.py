"""What used to end in a traceback is one line naming what to change: a diverged training (the
learning rate), a params file that is not YAML (its file, line and column), a size far beyond
any real setting (the key and its bound)."""

from __future__ import annotations

import dataclasses
import pickle
import shutil
import subprocess
import sys
from dataclasses import fields, is_dataclass
from typing import get_type_hints

import pytest
import yaml

from trajsynth.config import validate
from trajsynth.config.command_line import yaml_syntax
from trajsynth.config.schema import MAX_EPOCHS, Config
from trajsynth.errors import ConfigError, TrajsynthError
from trajsynth.paths import ROOT
from trajsynth.training.decoder_training import TrainingDivergedError, check_finite


def test_a_diverged_training_is_a_project_error_saying_what_to_lower():
    with pytest.raises(TrainingDivergedError) as info:
        check_finite({"loss": float("nan"), "nll_rot": 1.0}, epoch=3, batch=2, lr=0.01)
    assert isinstance(info.value, TrajsynthError)  # a stage ends FAILED with this line, exit status 2
    assert str(info.value) == (
        "training diverged at epoch 3, batch 2: non-finite loss=nan; lower the learning rate "
        "(train_decoder.lr=0.01), or check the inputs for NaN/inf"
    )
    back = pickle.loads(pickle.dumps(info.value))  # from a fold's worker process to the stage
    assert str(back) == str(info.value) and (back.epoch, back.batch, back.lr) == (3, 2, 0.01)


def test_a_yaml_syntax_error_names_the_file_line_and_column(tmp_path):
    path = tmp_path / "params.yaml"
    path.write_text("seed: 0\nencoder:\n  embed_dim: [25\n  h_pc: 150\n")
    with pytest.raises(yaml.YAMLError) as info:
        yaml.safe_load(path.open())
    assert yaml_syntax(info.value) == (
        f"{path}:4:7: not valid YAML (while parsing a flow sequence; expected ',' or ']', but got ':')"
    )


WORK_SIZE_EXEMPT = {  # ints bounded by something else, or intervals and patiences a large value makes idle
    "train_encoder.decay_every",
    "train_encoder.eval_every",
    "train_encoder.checkpoint_every",
    "train_decoder.patience",
    "evaluate.fold",
    "evaluate.encoder_patience",
    "evaluate.patience",
    "generate.grid_row",
    "generate.bow_row",
    "seed",
}


def _int_keys(cls, prefix=""):
    for f in fields(cls):
        hint = get_type_hints(cls)[f.name]
        inner = [a for a in (getattr(hint, "__args__", None) or (hint,)) if is_dataclass(a)]
        if inner:
            yield from _int_keys(inner[0], f"{prefix}{f.name}.")
        elif hint in (int, list[int]):
            yield f"{prefix}{f.name}", f.metadata


def test_every_size_key_has_an_upper_bound_and_a_huge_value_is_one_line():
    unbounded = [k for k, meta in _int_keys(Config) if k not in WORK_SIZE_EXEMPT and "le" not in meta]
    assert not unbounded
    cfg = validate_config_with(epochs=MAX_EPOCHS)
    assert cfg.train_decoder.epochs == MAX_EPOCHS
    with pytest.raises(
        ConfigError, match=r"^config error: train_decoder.epochs: got 1(0){20}; allowed: x >= 1 and x <= 10000$"
    ):
        validate_config_with(epochs=10**20)


def validate_config_with(**train_decoder) -> Config:
    from trajsynth.config import load_config  # lazy: Hydra's compose, for these two checks only

    c = load_config("train_decoder")
    c.train_decoder = dataclasses.replace(c.train_decoder, **train_decoder)
    return validate(c)


@pytest.mark.integration
def test_a_stage_given_a_params_file_that_is_not_yaml_or_a_huge_epochs_ends_with_one_line(tmp_path):
    for name in ("src", "conf", "pipelines"):
        shutil.copytree(ROOT / name, tmp_path / name, symlinks=True, ignore=shutil.ignore_patterns("__pycache__"))
    shutil.copy2(ROOT / "dvc.yaml", tmp_path / "dvc.yaml")  # a project: run in it, its conf/ is the one checked
    text = (ROOT / "params.yaml").read_text()
    (tmp_path / "params.yaml").write_text(text + "broken: [1, 2\nnext: 3\n")
    script = str(tmp_path / "src" / "train_decoder.py")
    n = len(text.splitlines())
    for args, last in (
        ([], f"error: params.yaml:{n + 2}:5: not valid YAML (while parsing a flow sequence; "),
        (["train_decoder.epochs=100000000000000000000"], "error: config error: train_decoder.epochs: got 1"),
    ):
        if args:
            (tmp_path / "params.yaml").write_text(text)
        proc = subprocess.run(
            [sys.executable, script, *args], cwd=tmp_path, capture_output=True, text=True, timeout=120
        )
        lines = [line for line in proc.stderr.splitlines() if line.strip()]
        assert proc.returncode == 2 and "Traceback" not in proc.stderr, proc.stderr[-3000:]
        assert lines == [lines[-1]] and lines[-1].startswith(last), proc.stderr[-3000:]
