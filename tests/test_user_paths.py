"""The paths a user walks (issue 24): config mistakes refused in one line before any run opens,
sweep objectives that never read a test score, one params file per pipeline, a killed stage's
run marked KILLED."""

from __future__ import annotations

import ast
import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import yaml
from mlflow.tracking import MlflowClient

from trajsynth.config.command_line import check_command_line
from trajsynth.config.profile import apply_profile
from trajsynth.errors import ConfigError
from trajsynth.paths import CONF_DIR, ROOT
from trajsynth.tracking.run import StageRun

from .helpers.mlflow_server import free_port
from .helpers.project import VENV_BIN, compose_config, make_project_copy, project_env, run_in, seed_store

STAGE_SCRIPTS = sorted(p for p in (ROOT / "src").glob("*.py") if "@hydra.main" in p.read_text())

# --------------------------------------------------------------------------- config mistakes


@pytest.mark.parametrize(
    "overrides, names",
    [
        (["+foo=1"], "foo: no such key"),
        (["+train_decoder.epoch=3"], "train_decoder.epoch: no such key; did you mean train_decoder.epochs?"),
        (["dropoutt=0.2"], "dropoutt=0.2: no such key; did you mean dropout?"),
        (["-m", "dropoutt=0,0.2"], "dropoutt=0,0.2: no such key; did you mean dropout?"),
        (["data=nonexistent"], "data=nonexistent: no such option; allowed: dme_npy | robobarista | synthetic"),
        (["experiment=nope"], "experiment=nope: no such option; allowed: real_data"),
        (["train_decoder.epochs=abc"], "could not be converted to Integer"),
        (["dropout=1.5"], "dropout: got 1.5; allowed: x >= 0.0 and x < 1.0"),
    ],
)
def test_a_config_mistake_is_one_error_line_and_exit_2(overrides, names, capsys):
    with pytest.raises(SystemExit) as exit_:
        check_command_line("train_decoder", overrides)
    err = capsys.readouterr().err
    assert exit_.value.code == 2 and err.startswith("error: ") and err.count("\n") == 1, err
    assert names in err


def test_good_command_lines_pass_the_check():
    for overrides in ([], ["-m", "dropout=0,0.2"], ["experiment=real_data", "profile=quick"], ["--help"]):
        check_command_line("train_decoder", overrides)  # returns: nothing refused
    check_command_line("crossval", ["evaluate.fold=range(0,2)"])
    check_command_line("ablations", ["ablation=mix_1,mix_3"])


def test_an_unknown_key_is_refused_by_validate_too():
    """run_stage validates again (a stage started without the script's check still refuses)."""
    from trajsynth.config import validate

    with pytest.raises(ConfigError, match="foo: no such key"):
        validate(compose_config("train_decoder", ["+foo=1"]))


@pytest.mark.integration
def test_a_stage_given_a_mistake_opens_no_run_and_writes_nothing(tmp_path):
    root = make_project_copy(tmp_path / "project")
    proc = subprocess.run(
        [str(VENV_BIN / "python"), "src/train_decoder.py", "+foo=1"],
        cwd=root,
        env=project_env(root),
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert proc.returncode == 2 and proc.stderr == "error: config error: foo: no such key\n", proc.stderr
    assert not (root / "mlflow.db").exists() and not (root / "logs").exists()  # no store, no run, no folder


# --------------------------------------------------------------------------- sweep objectives


def _objective(script: Path) -> tuple[object, list[ast.AST], list[ast.Call]]:
    tree = ast.parse(script.read_text())
    value = next(
        n.value.value
        for n in tree.body
        if isinstance(n, ast.Assign)
        and [t.id for t in n.targets] == ["OBJECTIVE"]
        and isinstance(n.value, ast.Constant)
    )
    main = next(n for n in tree.body if isinstance(n, ast.FunctionDef) and n.name == "main")
    returns = [n.value for n in ast.walk(main) if isinstance(n, ast.Return)]
    calls = [n for n in ast.walk(main) if isinstance(n, ast.Call) and getattr(n.func, "id", "") == "run_stage"]
    return value, returns, calls


@pytest.mark.parametrize("script", STAGE_SCRIPTS, ids=lambda p: p.stem)
def test_no_sweep_objective_reads_a_test_metric(script):
    """Every stage returns its declared OBJECTIVE (what a sweeper minimises): a validation metric,
    or None; never a test score (the lightning-hydra-template convention: optimized_metric val/...)."""
    value, returns, calls = _objective(script)
    assert value is None or (isinstance(value, str) and value.startswith("val/")), value
    assert len(calls) == 1 and any(
        k.arg == "objective" and getattr(k.value, "id", "") == "OBJECTIVE" for k in calls[0].keywords
    )
    for r in returns:  # return run.objective(...): the value of the key declared, nothing else
        assert isinstance(r, ast.Call) and r.func.attr == "objective" and r.func.value.id == "run", ast.dump(r)


def test_no_sweep_config_names_a_test_metric():
    found = 0
    for path in CONF_DIR.rglob("*.yaml"):
        cfg = yaml.safe_load(path.read_text()) or {}
        sweeper = (cfg.get("hydra") or {}).get("sweeper") if isinstance(cfg, dict) else None
        if sweeper is not None:
            found += 1
            assert "test/" not in json.dumps(sweeper), path
        if isinstance(cfg, dict) and "optimized_metric" in cfg:
            assert str(cfg["optimized_metric"]).startswith("val/"), path
    assert found >= 2  # hparams_search/ablations.yaml and crossval.yaml


# --------------------------------------------------------------------------- one params file per pipeline


def _status(root: Path, pipeline: str) -> dict:
    return json.loads(run_in(root, "dvc", "status", "--json", pipeline).stdout or "{}")


@pytest.mark.integration
def test_the_quick_profile_leaves_the_real_pipeline_unchanged(tmp_path):
    """The profile writer touches params.yaml, the synthetic pipeline's file: the real pipeline
    reads pipelines/real/params.yaml, so its stages stay as they were, while the synthetic
    pipeline's stages see changed params."""
    root = make_project_copy(tmp_path / "project")
    shutil.copytree(ROOT / "pipelines", root / "pipelines")
    for name in ("params.yaml", "dvc.lock"):  # the committed values and locks, no profile yet
        shutil.copy2(ROOT / name, root / name)
    real_before, synthetic_before = _status(root, "pipelines/real/dvc.yaml"), _status(root, "dvc.yaml")
    assert "params.yaml" not in json.dumps(synthetic_before)  # the locks record these very values
    assert apply_profile(root / "params.yaml", "quick", root / "conf" / "profile")  # it changed values
    real_after, synthetic_after = _status(root, "pipelines/real/dvc.yaml"), _status(root, "dvc.yaml")
    assert real_after == real_before
    assert "params.yaml" not in json.dumps(real_after)  # no real stage has a changed param
    changed = {s for s, entries in synthetic_after.items() if "params.yaml" in json.dumps(entries)}
    assert {"train_encoder", "train_decoder", "ablations"} <= changed  # the synthetic pipeline saw it
    assert compose_config("train_decoder", ["experiment=real_data"]).paths.params.endswith("pipelines/real/params.yaml")


def test_each_pipeline_lists_only_its_own_params_file():
    for pipeline, name in (("dvc.yaml", None), ("pipelines/real/dvc.yaml", "pipelines/real/params.yaml")):
        for stage, entry in yaml.safe_load((ROOT / pipeline).read_text())["stages"].items():
            files = {next(iter(p)) for p in entry.get("params", []) if isinstance(p, dict)}
            if name is None:
                assert not files, (pipeline, stage)  # the default: params.yaml beside dvc.yaml
            else:
                assert files == {name} and all(isinstance(p, dict) for p in entry["params"]), (pipeline, stage)


def test_a_profile_labels_the_report_card_and_registry(tiny_pipeline):
    assert "**Profile tiny:" in (tiny_pipeline / "reports" / "report.md").read_text()
    assert "**Trained with profile tiny**" in (tiny_pipeline / "reports" / "model_card.md").read_text()
    reg = json.loads((tiny_pipeline / "reports" / "registered_model.json").read_text())
    client = MlflowClient(f"sqlite:///{tiny_pipeline}/mlflow.db")
    version = client.get_model_version("trajsynth", reg["version"])
    assert version.tags["profile"] == "tiny" and reg["alias"] is None and not version.aliases
    assert "Robobarista" in client.get_registered_model("trajsynth").description
    assert version.description.startswith("Generates robot manipulation trajectories")


def test_the_main_lines_version_gets_the_data_sources_alias():
    from trajsynth.workflows.package import registry_alias

    assert registry_alias("dme_npy", "none", "", "0" * 40) == "real"
    assert registry_alias("synthetic", "none", "", "0" * 40) == "synthetic"
    assert registry_alias("synthetic", "quick", "", "0" * 40) is None  # a profile's run
    assert registry_alias("synthetic", "none", "exp-1a2b3", "0" * 40) is None  # a dvc exp run
    assert registry_alias("synthetic", "none", "", "0" * 40 + "-dirty") is None  # uncommitted code


# --------------------------------------------------------------------------- killed runs


def _store(tmp_path: Path, template: Path) -> tuple[MlflowClient, str]:
    seed_store(tmp_path, template)  # a copy of the session's empty store: no schema migrations here
    client = MlflowClient(f"sqlite:///{tmp_path}/mlflow.db")
    return client, client.create_experiment("trajsynth")


def test_a_run_whose_process_is_gone_is_marked_killed_at_the_next_start(tmp_path, store_template):
    client, exp = _store(tmp_path, store_template)
    gone = subprocess.Popen([sys.executable, "-c", "pass"])
    gone.wait()
    dead = client.create_run(exp, tags={"stage": "train_encoder", "host": "h", "pid": str(gone.pid)}).info.run_id
    alive = client.create_run(exp, tags={"stage": "crossval", "host": "h", "pid": str(os.getpid())})
    elsewhere = client.create_run(exp, tags={"stage": "crossval", "host": "other", "pid": str(gone.pid)}).info.run_id
    resumed = client.create_run(exp, tags={"stage": "train_decoder", "host": "h", "pid": str(gone.pid)}).info.run_id
    assert StageRun.mark_dead_runs_killed(client, exp, "h", keep=resumed) == [dead]
    assert client.get_run(dead).info.status == "KILLED"
    for run_id in (alive.info.run_id, elsewhere, resumed):  # a live process, another machine, a resume
        assert client.get_run(run_id).info.status == "RUNNING"


def test_sigterm_marks_the_stages_run_killed(prepared):
    proc = subprocess.Popen(
        [str(VENV_BIN / "python"), "src/train_encoder.py", "train_encoder.iterations=1000000"],
        cwd=prepared,
        env=project_env(prepared),
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        text=True,
    )
    client = MlflowClient(f"sqlite:///{prepared}/mlflow.db")
    exp = client.get_experiment_by_name("trajsynth").experiment_id
    query = f"tags.pid = '{proc.pid}'"
    deadline = time.monotonic() + 120
    while not client.search_runs([exp], query) and time.monotonic() < deadline:
        time.sleep(0.5)
    (run,) = client.search_runs([exp], query)
    time.sleep(2)  # into training
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 128 + signal.SIGTERM, err[-2000:]
    assert client.get_run(run.info.run_id).info.status == "KILLED"


# --------------------------------------------------------------------------- DVC's views


def test_dvc_plots_render_offline_with_named_axes(tiny_pipeline, tmp_path):
    """`dvc plots show` fills .dvc/offline_plots.html (.dvc/config plots.html_template), which
    inlines Vega: with every host name unresolvable, each plot is drawn, axes titled."""
    from selenium.webdriver.common.by import By

    from .helpers.browser import chromium, coloured_share, open_page, screenshot

    run_in(tiny_pipeline, "dvc", "plots", "show", "-o", str(tmp_path / "plots"))
    page = tmp_path / "plots" / "index.html"
    html = page.read_text()
    assert "cdn.jsdelivr.net" not in html and '"title": "training step"' in html.replace("'", '"')
    with chromium(offline=True) as driver:
        errors = open_page(driver, page, settle_s=3)
        drawn = driver.find_elements(By.CSS_SELECTOR, ".vega-embed .marks")  # Vega's drawing surface
        image = screenshot(driver, tmp_path / "plots.png")
    assert not errors, errors
    # dvc.yaml's five plots, no others: the curve files are plain outputs, not plots of their own
    assert len(drawn) == 5  # encoder_loss, encoder_constraints, decoder_loss, decoder_dtw_mt, tsne
    assert coloured_share(image) > 0.002  # lines and points drawn, not a blank page


def test_readmes_dvc_exp_show_fits_200_columns_with_the_headline_metrics(tiny_pipeline):
    readme = (ROOT / "README.md").read_text()
    (command,) = [
        line.strip() for line in readme.splitlines() if line.strip().startswith("dvc exp show --no-pager --drop")
    ]
    env = {**project_env(tiny_pipeline), "COLUMNS": "1000"}
    out = subprocess.run(command, shell=True, cwd=tiny_pipeline, env=env, capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    lines = out.stdout.splitlines()
    assert max(len(line) for line in lines) <= 200, out.stdout
    assert all(m in out.stdout for m in ("decoder/dtw_mt", "nearest_neighbour/dtw_mt", "stand_still/dtw_mt"))


# --------------------------------------------------------------------------- the MLflow UI


def test_mlflow_ui_opens_the_training_runs_with_a_child_run_per_decoder_variant(tiny_pipeline, tmp_path):
    """README's UI address opens the experiment's training runs (MLflow 3's UI otherwise opens on
    its GenAI pages); train_decoder has one child run per variant; every stage logs its dataset."""
    import urllib.request

    from selenium.webdriver.common.by import By

    from .helpers.browser import chromium

    client = MlflowClient(f"sqlite:///{tiny_pipeline}/mlflow.db")
    exp = client.get_experiment_by_name("trajsynth")
    assert exp.tags["mlflow.experimentKind"] == "custom_model_development"
    (decoder,) = client.search_runs(
        [exp.experiment_id], "tags.stage = 'train_decoder' and tags.dvc_stage = 'train_decoder'"
    )
    children = client.search_runs([exp.experiment_id], f"tags.mlflow.parentRunId = '{decoder.info.run_id}'")
    variants = sorted(r.data.tags["variant"] for r in children)
    assert variants == sorted(["none", "start_pose", "embedding", "full"])  # the tiny profile trains all four
    assert all(r.info.status == "FINISHED" for r in children)
    assert all("final/val/loss" in r.data.metrics and "train/loss" in r.data.metrics for r in children)
    assert not any(k.startswith("final/") for k in decoder.data.metrics)  # the stage run keeps the tables
    assert decoder.inputs.dataset_inputs and decoder.inputs.dataset_inputs[0].dataset.digest

    readme = (ROOT / "README.md").read_text()
    assert "/runs?workflowType=machine_learning" in readme
    port = free_port()
    server = subprocess.Popen(
        [str(VENV_BIN / "mlflow"), "server", "--backend-store-uri", f"sqlite:///{tiny_pipeline}/mlflow.db",
         "--host", "127.0.0.1", "--port", str(port), "--workers", "1"],
        cwd=tmp_path, env=project_env(tiny_pipeline), stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
    )  # fmt: skip
    try:
        base = f"http://127.0.0.1:{port}"
        deadline = time.monotonic() + 120
        while time.monotonic() < deadline:
            try:
                urllib.request.urlopen(base, timeout=2)
                break
            except OSError:
                time.sleep(1)
        with chromium() as driver:
            driver.get(f"{base}/#/experiments/{exp.experiment_id}/runs?workflowType=machine_learning")
            text = ""
            for _ in range(40):  # the page draws its table after the runs arrive
                time.sleep(0.5)
                text = driver.find_element(By.TAG_NAME, "body").text
                if "train_decoder" in text:
                    break
            url = driver.current_url
        assert "/runs" in url and "workflowType=machine_learning" in url, url
        assert "Send your first trace" not in text and "Run Name" in text
        assert all(name in text for name in ("train_decoder", "report", "package")), text[:2000]
    finally:
        server.terminate()
        server.wait(timeout=30)


# --------------------------------------------------------------------------- which clone is the project


def test_the_working_directorys_project_is_the_root_not_the_environments(tmp_path):
    """From one clone with another clone's environment active, the commands read the clone the
    user is in (its dvc.yaml and src/trajsynth/), and say which code they run."""
    from trajsynth.paths import PACKAGE_ROOT, project_root, root_notice

    other = tmp_path / "other_clone"
    (other / "src" / "trajsynth").mkdir(parents=True)
    (other / "src" / "trajsynth" / "__init__.py").write_text("")
    (other / "dvc.yaml").write_text("stages: {}\n")
    (other / "data" / "deep").mkdir(parents=True)
    assert project_root(other / "data" / "deep") == other.resolve() and project_root(tmp_path) is None
    probe = "from trajsynth.paths import ROOT; print(ROOT)"
    env = {**project_env(other), "PYTHONPATH": str(PACKAGE_ROOT / "src")}  # the code: this clone's
    out = subprocess.run([sys.executable, "-c", probe], cwd=other / "data", env=env, capture_output=True, text=True)
    assert out.stdout.strip() == str(other.resolve()), out.stderr
    out = subprocess.run([sys.executable, "-c", probe], cwd=tmp_path, env=env, capture_output=True, text=True)
    assert out.stdout.strip() == str(PACKAGE_ROOT)  # outside any project: the code's own clone
    assert root_notice(PACKAGE_ROOT) is None and str(other) in root_notice(other)


@pytest.mark.parametrize(
    ("pipeline", "overrides"), [("dvc.yaml", []), ("pipelines/real/dvc.yaml", ["experiment=real_data"])]
)
def test_an_ad_hoc_run_of_any_stage_of_either_pipeline_moves_every_dvc_output(pipeline, overrides, tmp_path):
    """For every stage of both pipelines, the folders an ad-hoc run writes (run_folder_paths on its
    dvc.yaml entry) hold every one of its outputs, and it reads what it needs from its own folder."""
    from trajsynth.config.pipeline import OUTPUT_KEYS, entry_paths, run_folder_paths

    cfg = compose_config("train_decoder", overrides)
    paths = {k: str(cfg.paths[k]) for k in ("root", *OUTPUT_KEYS)}
    run_dir = tmp_path / "logs" / "runs" / "x"
    for stage, entry in yaml.safe_load((ROOT / pipeline).read_text())["stages"].items():
        moved, copies = run_folder_paths(paths, entry, run_dir)
        outs = [p for key in ("outs", "metrics", "plots") for p in entry_paths(entry.get(key))]
        for out in outs:  # each output's new place: under a moved folder, inside the run folder
            owners = [k for k in moved if (ROOT / out).is_relative_to(paths[k])]
            assert owners, f"{pipeline}:{stage}: {out} would be written in place"
        deps = entry_paths(entry.get("deps"))
        assert set(copies) <= set(deps), stage  # it copies only its own inputs
