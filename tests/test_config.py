"""Every stage's config composes and validates; bad values fail fast, naming the key."""

import subprocess
import sys
from types import SimpleNamespace

import numpy as np
import pytest
from hydra.errors import ConfigCompositionException
from omegaconf import OmegaConf

from trajsynth.config import Config, validate
from trajsynth.errors import ConfigError
from trajsynth.paths import ROOT

from .helpers.project import compose_config

STAGES = (
    "download",
    "preprocess",
    "dtw_matrix",
    "train_encoder",
    "export_contexts",
    "tsne",
    "train_decoder",
    "ablations",
    "report",
    "train_flow",
    "package",
    "generate",
)


@pytest.mark.parametrize("stage", STAGES)
def test_every_stage_config_composes_and_validates(stage):
    c = validate(compose_config(stage))
    assert isinstance(c, Config) and c.stage == stage
    assert c.paths.root == str(ROOT) and c.paths.processed == str(ROOT / "data" / "processed")


@pytest.mark.parametrize("source", ["synthetic", "robobarista", "dme_npy"])
def test_every_data_option_instantiates(source):
    extra = ["data.path=/some/copy"] if source == "robobarista" else []
    c = validate(compose_config("preprocess", [f"data={source}", *extra]))
    assert c.data.source == source


def test_params_yaml_values_reach_the_config():
    params = OmegaConf.load(ROOT / "params.yaml")
    c = validate(compose_config("train_decoder"))
    assert c.dropout == params.dropout and c.train_encoder.iterations == params.train_encoder.iterations
    assert c.data.synthetic.n_demos == params.data.synthetic.n_demos


def test_profiles_and_experiments_override_params():
    quick = validate(compose_config("train_encoder", ["profile=quick"]))
    assert quick.train_encoder.iterations < 20000 and quick.data.synthetic.n_demos < 1225
    real = validate(compose_config("preprocess", ["experiment=real_data"]))
    assert real.data.source == "dme_npy" and real.data.path.endswith("robobarista-dme")


def test_decodings_reach_the_fold_settings():
    from trajsynth.inference.decoding import Decoding
    from trajsynth.workflows.crossval import fold_settings

    params = OmegaConf.load(ROOT / "params.yaml")
    c = validate(compose_config("crossval", ["hparams_search=crossval"]))
    ds = SimpleNamespace(pc_grid=np.zeros((1, 9)), bow=np.zeros((1, 4)), traj15=np.zeros((1, 15, 10)))
    s = fold_settings(c, ds, 2)
    assert s.decodings == [Decoding(**d) for d in OmegaConf.to_container(params.evaluate.decodings)]
    assert (s.evaluate.pool_pairs, s.evaluate.pool_temperature) == (
        params.evaluate.pool_pairs,
        params.evaluate.pool_temperature,
    )
    assert s.evaluate is c.evaluate and s.seed == c.seed + 2  # the section as it is; the fold's own seed


def test_top_level_sweep_keys():
    c = validate(compose_config("train_decoder", ["dropout=0.2", "n_mix_trans=10", "alpha=0", "context=none"]))
    assert (c.dropout, c.n_mix_trans, c.alpha, c.context) == (0.2, 10, 0.0, "none")


@pytest.mark.parametrize(
    "override, key",
    [
        ("dropout=-0.1", "dropout"),
        ("dropout=1.5", "dropout"),
        ("n_mix_trans=0", "n_mix_trans"),
        ("n_mix_rot=0", "n_mix_rot"),
        ("context=everything", "context"),
        ("train_encoder.negatives=some", "train_encoder.negatives"),
        ("train_encoder.batch_size=0", "train_encoder.batch_size"),
        ("train_encoder.lr_decay=1.01", "train_encoder.lr_decay"),
        ("train_encoder.margin_scale=-0.1", "train_encoder.margin_scale"),
        ("train_decoder.epochs=0", "train_decoder.epochs"),
        ("train_decoder.lr=0", "train_decoder.lr"),
        ("train_decoder.lr_decay=0", "train_decoder.lr_decay"),
        ("train_decoder.clip=0", "train_decoder.clip"),
        ("gamma=-0.1", "gamma"),
        ("encoder.activation=swish", "encoder.activation"),
        ("data.test_fraction=1.0", "data.test_fraction"),
        ("train_encoder.t_s=12", "train_encoder.t_s"),
        ("data.synthetic.min_waypoints=2", "data.synthetic.min_waypoints"),
        ("evaluate.decodings.0.selection=best", "evaluate.decodings[0].selection"),
        ("evaluate.decodings.3.n_candidates=0", "evaluate.decodings[3].n_candidates"),
        ("evaluate.pool_temperature=0", "evaluate.pool_temperature"),
        ("evaluate.decodings.1.name=mbr", "evaluate.decodings"),  # two decodings named mbr
        ("package.decoding=best", "package.decoding"),  # not an evaluate.decodings name
        ("package.max_samples=0", "package.max_samples"),
        ("package.generator=gan", "package.generator"),
        ("package.noise_scale=0", "package.noise_scale"),
        ("generate.generator=gan", "generate.generator"),
        ("generate.noise_scale=0", "generate.noise_scale"),
        ("generate.selection=best", "generate.selection"),
        ("generate.n_candidates=0", "generate.n_candidates"),
        ("generate.bias=-1", "generate.bias"),
        ("generate.n_samples=0", "generate.n_samples"),
        ("device=tpu", "device"),
    ],
)
def test_range_errors_name_the_key_and_what_is_allowed(override, key):
    with pytest.raises(ConfigError) as err:
        stage = "generate" if key.startswith("generate.") else "train_decoder"  # the only config with generate:
        validate(compose_config(stage, [override]))
    assert err.value.key == key
    assert "allowed" in str(err.value) or "must" in str(err.value)
    assert "\n" not in str(err.value)


def test_type_errors_and_unknown_keys_fail_at_compose_time():
    with pytest.raises(ConfigCompositionException, match="dropout"):
        compose_config("train_decoder", ["dropout=abc"])
    with pytest.raises(ConfigCompositionException, match="nonsense"):
        compose_config("train_decoder", ["nonsense=1"])


def test_unknown_data_source_lists_the_options():
    with pytest.raises(Exception) as err:
        compose_config("preprocess", ["data=imagenet"])
    msg = str(err.value)
    assert "data/imagenet" in msg and "synthetic" in msg and "dme_npy" in msg


def test_robobarista_needs_a_url_or_a_path():
    with pytest.raises(ConfigError, match="data.url"):
        validate(compose_config("download", ["data=robobarista"]))


@pytest.mark.integration
@pytest.mark.parametrize(
    "override, expected",
    [
        ("dropout=-1", "dropout"),
        ("n_mix_trans=0", "n_mix_trans"),
        ("data=imagenet", "imagenet"),
        ("data=dme_npy data.path=/dev/null", "data.path"),  # a file, not the export's folder
        ("data=dme_npy data.path=null data.dme_commit=master", "data.dme_commit"),
    ],
)
def test_stage_script_fails_fast_with_one_line(tmp_path, override, expected):
    """A config error stops the stage before any work, naming the key, and before torch or MLflow
    load (what makes a refusal slow; their import times are what `-X importtime` lists)."""
    cmd = [
        sys.executable,
        "-X",
        "importtime",
        str(ROOT / "src" / "download.py"),
        *override.split(),
        f"paths.root={tmp_path}",
        f"tracking.uri=sqlite:///{tmp_path}/mlflow.db",
    ]
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=60, cwd=tmp_path)
    imported = {line.rsplit("|", 1)[1].strip() for line in proc.stderr.splitlines() if line.startswith("import time:")}
    message = [line for line in proc.stderr.splitlines() if not line.startswith("import time:")]
    assert proc.returncode == 2
    assert len(message) == 1 and expected in message[0], message
    assert not (tmp_path / "data").exists()  # nothing written
    assert not {"torch", "mlflow"} & imported, sorted({"torch", "mlflow"} & imported)
    assert "trajsynth.stage" in imported  # the probe sees the project's own imports


def test_stage_help_says_what_the_stage_does_reads_and_writes():
    from trajsynth.config.help import stage_help

    text = stage_help("train_decoder")
    assert text.startswith("Stage `train_decoder`: the RNN-MDN")
    assert "Reads:  data/processed, data/contexts\n" in text and "Writes: models/decoder," in text
    assert "Values DVC tracks for it (params.yaml;" in text and "\n  dropout: 0.0\n" in text
    assert "\n  defaults" not in text  # the data-source choice is no value to set
    crossval = stage_help("crossval")  # only in the real pipeline: its own params file
    assert "Stage of pipelines/real/dvc.yaml" in crossval and "(pipelines/real/params.yaml;" in crossval
    assert stage_help("report").endswith("\n  profile_name: none")
    assert "not a pipeline stage" in stage_help("generate")


@pytest.mark.integration
def test_help_flag_opens_with_the_stage_description():
    proc = subprocess.run(
        [sys.executable, "src/package.py", "--help"], cwd=ROOT, capture_output=True, text=True, timeout=120
    )
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert proc.stdout.startswith("Stage `package`:") and "Writes: models/bundle" in proc.stdout
    assert "\n  package.registered_name: trajsynth\n" in proc.stdout and "Config groups (group=option):" in proc.stdout
    assert "${" not in proc.stdout and len(proc.stdout.splitlines()) < 80  # resolved, and short
