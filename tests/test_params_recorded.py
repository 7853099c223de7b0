"""What DVC records is what ran: for every stage of both pipelines and every profile, the
config the stage composes from its `dvc.yaml` command equals the values of its `params` in its
pipeline's params file (params.yaml; pipelines/real/params.yaml for the real pipeline), and that
file holds every tracked value (no hidden value in a group file). A profile is written into
params.yaml only, so the real pipeline's values stay what its own file says."""

from __future__ import annotations

import shlex
import shutil
from pathlib import Path

import pytest
import yaml
from omegaconf import OmegaConf

from tests.helpers.project import compose_config
from trajsynth.config.profile import apply_profile, profile_names, profile_values
from trajsynth.paths import CONF_DIR, PIPELINES, ROOT

PROFILES = [None, *profile_names()]
# Not tracked as params: where things are (paths), where runs are recorded (tracking), which stage
# this is, and the data source's location, checksums and name, set by the data group file that
# each stage declares as a dependency (conf/data/*.yaml).
UNTRACKED = (
    "paths",
    "tracking",
    "stage",
    "outputs",  # where an ad-hoc run writes: no number depends on it
    "rerun_finished",  # whether a finished sweep job runs again: its numbers are the same either way
    "ablation",
    "sweep_summary",
    "generate",
    "data.source",
    "data.url",
    "data.sha256",
    "data.path",
    "data.file_sha256",
    "data.dme_repo",
    "data.dme_commit",
    "data.dme_dir",
    "data.dme_base_url",
)


def untracked(key: str) -> bool:
    return any(key == u or key.startswith(u + ".") for u in UNTRACKED)


def stages(with_params: bool = False):
    for dvc_file in (ROOT / p for p in PIPELINES):
        for name, stage in yaml.safe_load(dvc_file.read_text())["stages"].items():
            if with_params and not stage.get("params"):
                continue
            yield pytest.param(dvc_file, name, stage, id=f"{dvc_file.parent.name}:{name}")


def stage_compose_args(stage: dict) -> tuple[str, list[str]]:
    """The config name and overrides of a dvc.yaml command `python src/<stage>.py [k=v ...]`."""
    words = shlex.split(stage["cmd"])
    assert words[:1] == ["python"] and words[1].startswith("src/"), stage["cmd"]
    return Path(words[1]).stem, [w for w in words[2:] if w != "-m"]


# each pipeline's params file, and the conf/params option that reaches it (a symlink in conf/params/)
PARAMS_FILES = {"params.yaml": "synthetic", "pipelines/real/params.yaml": "real"}


def tracked_keys(stage: dict) -> tuple[str, list[str]]:
    """(the params file, its keys) a stage's ``params:`` lists; one file per stage."""
    keys, files = [], set()
    for entry in stage.get("params", []):
        if isinstance(entry, dict):  # {file: [keys]}
            (file,) = entry
            files.add(file)
            keys += list(entry[file])
        else:
            files.add("params.yaml")
            keys.append(entry)
    assert len(files) <= 1 and files <= set(PARAMS_FILES), files
    return (files.pop() if files else "params.yaml"), keys


def lookup(tree: dict, dotted: str):
    for part in dotted.split("."):
        tree = tree[part]
    return tree


@pytest.fixture(scope="module")
def conf_dirs(tmp_path_factory) -> dict:
    """A copy of conf/ per profile, params.yaml with the profile written in (as users do); the real
    pipeline's file as it is (the profile writer never touches it)."""
    dirs = {}
    for profile in PROFILES:
        conf = tmp_path_factory.mktemp(f"conf_{profile}") / "conf"
        shutil.copytree(CONF_DIR, conf, symlinks=False)  # conf/params/*.yaml: real files in the copy
        if profile:
            apply_profile(conf / "params" / "synthetic.yaml", profile, conf / "profile")
        dirs[profile] = conf
    return dirs


@pytest.mark.parametrize("profile", PROFILES, ids=lambda p: p or "params.yaml")
@pytest.mark.parametrize(("dvc_file", "name", "stage"), list(stages(with_params=True)))
def test_the_values_dvc_records_are_the_values_the_stage_runs_with(conf_dirs, profile, dvc_file, name, stage):
    conf = conf_dirs[profile]
    config_name, overrides = stage_compose_args(stage)
    cfg = compose_config(config_name, overrides, conf_dir=conf)
    file, keys = tracked_keys(stage)
    recorded = yaml.safe_load((conf / "params" / f"{PARAMS_FILES[file]}.yaml").read_text())
    for key in keys:
        if key == "defaults":  # the params file's defaults list: DVC records the data source chosen there
            choice = next(d["/data"] for d in recorded["defaults"] if isinstance(d, dict) and "/data" in d)
            assert cfg.data.source == choice, f"{dvc_file.relative_to(ROOT)}:{name}: defaults data={choice}"
            continue
        used = OmegaConf.select(cfg, key)
        used = OmegaConf.to_container(used, resolve=True) if OmegaConf.is_config(used) else used
        where = f"{dvc_file.relative_to(ROOT)}:{name}: {key}"
        if isinstance(used, dict):  # a section: each of its values, less the untracked ones (see UNTRACKED)
            used = {k: v for k, v in leaves(used, key + ".") if not untracked(k)}
            assert used == dict(leaves(lookup(recorded, key), key + ".")), where
        else:
            assert used == lookup(recorded, key), where


def leaves(tree, prefix=""):
    if isinstance(tree, dict):
        for k, v in tree.items():
            yield from leaves(v, f"{prefix}{k}.")
    else:
        yield prefix[:-1], tree


@pytest.mark.parametrize(("dvc_file", "name", "stage"), list(stages()))
def test_params_yaml_holds_every_value_a_stage_composes(dvc_file, name, stage):
    """A value set anywhere but the pipeline's params file (a group file, the schema) would be invisible to DVC."""
    config_name, overrides = stage_compose_args(stage)
    cfg = OmegaConf.to_container(compose_config(config_name, overrides), resolve=True)
    file = "pipelines/real/params.yaml" if dvc_file.parent.name == "real" else "params.yaml"
    params = yaml.safe_load((ROOT / file).read_text())
    for key, value in leaves(cfg):
        if untracked(key):
            continue
        assert key.split(".")[0] in params and lookup(params, key) == value, f"{name}: {key}={value!r} not from {file}"


def test_a_profile_written_into_params_changes_only_values_and_keeps_comments(tmp_path):
    params = tmp_path / "params.yaml"
    params.write_text((ROOT / "params.yaml").read_text())
    changed = apply_profile(params, "quick")
    quick = profile_values("quick")
    assert changed and all(lookup(yaml.safe_load(params.read_text()), k) == lookup(quick, k) for k in changed)
    before, after = (ROOT / "params.yaml").read_text().splitlines(), params.read_text().splitlines()
    assert len(before) == len(after)
    differing = [(a, b) for a, b in zip(before, after) if a != b]
    assert len(differing) == len(changed)  # one line per value, comments and layout untouched
    assert all(a.split(":")[0] == b.split(":")[0] for a, b in differing)
    assert apply_profile(params, "quick") == []  # applying it again changes nothing


def test_an_unknown_profile_is_refused_naming_the_choices(tmp_path):
    from trajsynth.errors import ConfigError

    params = tmp_path / "params.yaml"
    params.write_text("seed: 0\n")
    with pytest.raises(ConfigError, match="quick"):
        apply_profile(params, "quik")
    assert params.read_text() == "seed: 0\n"


def test_a_stage_run_logs_the_params_dvc_tracks_for_it_and_the_overrides():
    from trajsynth.config import validate
    from trajsynth.config.pipeline import run_params

    overrides = ["dropout=0.2", "train_decoder.epochs=3"]
    params = run_params(validate(compose_config("train_decoder", overrides)), overrides)
    entry = yaml.safe_load((ROOT / "dvc.yaml").read_text())["stages"]["train_decoder"]
    sections = {k for k in tracked_keys(entry)[1] if k != "defaults"} | {"data.source", "ablation"}
    assert {next((s for s in sections if k == s or k.startswith(s + ".")), k) for k in params} == sections
    assert params["dropout"] == 0.2 and params["train_decoder.epochs"] == 3 and params["decoder.hidden_size"] == 256
    # evaluate.groups: the validation groups of the export (data=dme_npy); no other evaluation value
    assert not any(k.startswith(("paths.", "tracking.", "train_encoder.")) for k in params)
    assert all(k.startswith("evaluate.groups.") for k in params if k.startswith("evaluate."))
    real = ["experiment=real_data"]  # the real pipeline's entry: its crossval tracks the evaluation
    assert "evaluate.n_folds" in run_params(validate(compose_config("crossval", real)), real)
