"""Both dvc.yaml files come from one template (pipelines/stages.yaml) by one deps rule
(trajsynth.config.dvc_yaml): a hand edit to either, or a template change not rendered, fails."""

from __future__ import annotations

import copy

import yaml
from hydra import compose, initialize_config_dir
from hydra.core.global_hydra import GlobalHydra

from trajsynth.config import register
from trajsynth.config.dvc_yaml import code_deps, conf_deps, load_template, main, render
from trajsynth.paths import CONF_DIR, ROOT


def test_both_pipelines_are_the_templates_rendering():
    assert main(["--check"]) == 0  # else: python -m trajsynth.config.dvc_yaml


def test_a_change_to_the_template_changes_the_rendering():
    template = load_template()
    changed = copy.deepcopy(template)
    changed["stages"]["train_flow"]["params"].append("evaluate.n_folds")
    assert render("real", changed) != (ROOT / "pipelines/real/dvc.yaml").read_text()
    assert render("synthetic", template) == (ROOT / "dvc.yaml").read_text()


def test_a_shared_stage_differs_between_the_pipelines_only_by_what_the_template_says():
    """train_encoder: the same script, params keys and conf files but for the real pipeline's
    experiment file, its folders and its params file."""
    template = load_template()
    synthetic = yaml.safe_load(render("synthetic", template))["stages"]["train_encoder"]
    real = yaml.safe_load(render("real", template))["stages"]["train_encoder"]
    assert real["cmd"] == synthetic["cmd"] + " experiment=real_data" and real["wdir"] == "../.."
    assert real["params"] == [{"pipelines/real/params.yaml": synthetic["params"]}]
    moved = [d.replace("data/", "data/real/", 1) if d.startswith("data/") else d for d in synthetic["deps"]]
    moved = [d.replace("conf/data/synthetic.yaml", "conf/data/dme_npy.yaml") for d in moved]
    assert sorted(real["deps"]) == sorted([*moved, "conf/experiment/real_data.yaml"])


def test_conf_deps_are_what_hydra_composed():
    assert conf_deps("ablations", []) == [
        "conf/ablation",  # the sweep walks every file of the group
        "conf/ablations.yaml",
        "conf/config.yaml",
        "conf/data/synthetic.yaml",
        "conf/hparams_search/ablations.yaml",
        "conf/hydra/default.yaml",
        "conf/hydra/launcher/cores.yaml",  # the stage's own sweep: joblib, one job per core
        "conf/paths/default.yaml",
        "conf/tracking/default.yaml",
    ]
    real = conf_deps("headline", ["experiment=real_data"])
    assert "conf/experiment/real_data.yaml" in real and "conf/data/dme_npy.yaml" in real
    assert not [d for d in real if d.startswith("conf/params")]  # tracked as params, key by key


def test_code_deps_are_the_packages_the_script_imports():
    deps = code_deps(ROOT / "src" / "download.py")
    assert "src/trajsynth/data" in deps and "src/trajsynth/stage.py" in deps
    assert not {"src/trajsynth/models", "src/trajsynth/inference", "src/trajsynth/workflows"} & set(deps)


def test_the_crossval_sweep_walks_every_fold_the_params_file_names():
    register()
    GlobalHydra.instance().clear()
    with initialize_config_dir(config_dir=str(CONF_DIR), version_base="1.3"):
        cfg = compose("crossval", ["experiment=real_data", "evaluate.n_folds=3"], return_hydra_config=True)
    assert cfg.hydra.sweeper.params["evaluate.fold"] == "range(0,3)"
