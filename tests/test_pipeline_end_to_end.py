"""The whole pipeline through `dvc repro` on the tiny profile: every stage's outputs, the
report and the runs it cites, the ablation table, the MLflow store, the one DVC metrics file,
and its results shared through a DVC remote."""

import json
import shutil
import subprocess

import pandas as pd
from mlflow.tracking import MlflowClient

from trajsynth.paths import ROOT

from .helpers.project import clone, run_in

STAGE_OUTPUTS = {
    "download": ["data/raw/folds.json", "data/raw/manifest.json"],
    "preprocess": ["data/processed/arrays.npz", "reports/metrics/data_card.json"],
    "dtw_matrix": ["data/dtw/dtw_mt.npz"],
    "train_encoder": [
        "models/encoder/encoder.pt",
        "reports/metrics/encoder.json",
        "reports/plots/encoder_curves.json",
        "reports/figures/encoder/curves.png",
    ],
    "export_contexts": ["data/contexts/pairs.parquet", "data/contexts/demos.parquet"],
    "tsne": ["reports/figures/tsne/tsne.png", "reports/figures/tsne/tsne.csv", "reports/plots/tsne.json"],
    "train_decoder": [
        "models/decoder/full.pt",
        "models/decoder/none.pt",
        "reports/metrics/decoder.json",
        "reports/tables/decoder/table_5_3.csv",
        "reports/figures/decoder/synthesis.png",
        "reports/plots/decoder_curves.json",
    ],
    "ablations": ["reports/ablations.csv", "reports/metrics/ablations.json"],
    "report": ["reports/report.md", "reports/report.html", "reports/summary.json"],
    "train_flow": ["models/flow/flow.pt"],
    "package": [
        "models/bundle/flow.pt",
        "models/bundle/bundle.json",
        "models/bundle/MODEL_CARD.md",
        "reports/model_card.md",
        "reports/registered_model.json",
        "reports/figures/deployed.png",
    ],
}


def test_every_stage_wrote_its_outputs(tiny_pipeline):
    missing = [
        f"{stage}: {p}"
        for stage, paths in STAGE_OUTPUTS.items()
        for p in [*paths, f"reports/runs/{stage}.json"]
        if not (tiny_pipeline / p).exists()
    ]
    assert not missing, missing
    assert "didn't change" not in (tiny_pipeline / "repro.log").read_text().split("Running stage 'download'")[0]


def test_every_stage_has_a_finished_mlflow_run(tiny_pipeline):
    client = MlflowClient(f"sqlite:///{tiny_pipeline}/mlflow.db")
    exp = client.get_experiment_by_name("trajsynth")
    runs = client.search_runs([exp.experiment_id])
    stages = {r.data.tags.get("stage") for r in runs if "mlflow.parentRunId" not in r.data.tags}
    assert stages >= set(STAGE_OUTPUTS)
    assert all(r.info.status == "FINISHED" for r in runs)
    for r in runs:  # the fields MLflow's UI shows: user, source, version (a variant's child run: its stage's)
        t = r.data.tags
        stage = t.get("stage") or t["parent_stage"]
        assert t["mlflow.user"] and t["mlflow.source.type"] == "LOCAL", t
        assert t["mlflow.source.name"] == f"src/{stage}.py" and len(t["mlflow.source.git.commit"]) == 40, t
        if "stage" in t and "sweep_parent" not in t:  # what it computed with (numerics.py): pins, numpy, torch
            assert t["numerics.ATEN_CPU_CAPABILITY"] == "avx2" and "X86_V4" not in t["numerics.numpy_arccos"], t
            assert t["numerics.torch_cpu_capability"] in ("AVX2", "DEFAULT", "not loaded"), t


def _recorded_run(root, stage: str) -> str:
    return json.loads((root / "reports" / "runs" / f"{stage}.json").read_text())["run_id"]


def test_report_names_the_run_ids_it_used_and_sets_thesis_figures_beside_ours(tiny_pipeline):
    md = (tiny_pipeline / "reports" / "report.md").read_text()
    client = MlflowClient(f"sqlite:///{tiny_pipeline}/mlflow.db")
    for stage in (
        "download",
        "preprocess",
        "dtw_matrix",
        "train_encoder",
        "export_contexts",
        "tsne",
        "train_decoder",
        "ablations",
    ):
        run = client.get_run(_recorded_run(tiny_pipeline, stage))  # the run that wrote the stage's outputs
        assert run.data.tags["stage"] == stage and run.info.status == "FINISHED"
        assert run.info.run_id in md, stage
    assert "dtw_mt (thesis)" in md and "Table 5-4" in md and "Ablations" in md
    html = (tiny_pipeline / "reports" / "report.html").read_text()
    assert "data:image/png;base64," in html and '<img src="figures' not in html  # self-contained
    for png in (tiny_pipeline / "reports" / "figures" / "report").glob("*.png"):
        assert png.stat().st_size < 400_000, png


def test_ablation_table_has_one_row_per_job_under_one_parent(tiny_pipeline):
    table = pd.read_csv(tiny_pipeline / "reports" / "ablations.csv")
    jobs = sorted(p.stem for p in (tiny_pipeline / "conf" / "ablation").glob("*.yaml"))
    assert sorted(table["ablation"]) == jobs
    assert (table["status"] == "FINISHED").all() and table["run_id"].is_unique
    assert table["test/dtw_mt"].notna().all()
    client = MlflowClient(f"sqlite:///{tiny_pipeline}/mlflow.db")
    parents = {client.get_run(r).data.tags["mlflow.parentRunId"] for r in table["run_id"]}
    assert len(parents) == 1
    parent = client.get_run(parents.pop())
    assert parent.data.tags["stage"] == "ablations" and parent.info.status == "FINISHED"
    assert _recorded_run(tiny_pipeline, "ablations") == parent.info.run_id  # the parent stands for the sweep
    metrics = json.loads((tiny_pipeline / "reports" / "metrics" / "ablations.json").read_text())
    assert set(metrics) == set(jobs)


def test_decoder_tables_have_the_thesis_rows(tiny_pipeline):
    tables = tiny_pipeline / "reports" / "tables" / "decoder"
    t53 = pd.read_csv(tables / "table_5_3.csv")
    assert list(t53["model"]) == ["none", "start_pose", "embedding", "full", "stand_still", "nn_replay"]
    t54 = pd.read_csv(tables / "table_5_4.csv")
    assert list(t54["model"]) == ["nearest_neighbour", "stand_still", "rnn_none", "rnn_full"]
    for t in (t53, t54):  # every row with its interval and the metric standing still cannot game
        assert (t.dtw_mt_ci_low <= t.dtw_mt).all() and (t.dtw_mt <= t.dtw_mt_ci_high).all()
        assert t.interaction_translation_cm.notna().all()
    t55 = pd.read_csv(tables / "table_5_5.csv")
    assert list(t55["model"]) == ["chance", "nearest_neighbour", "rnn_none", "rnn_full"]
    assert ((t55[["open", "close", "hold"]] >= 0) & (t55[["open", "close", "hold"]] <= 1)).all().all()
    t12 = pd.read_csv(tables / "table_5_1_2.csv", index_col=0)
    assert {"open (sampled)", "close (sampled)", "hold (sampled)"} <= set(t12.index)


def test_report_cites_the_runs_behind_the_outputs_not_newer_ad_hoc_runs(tiny_pipeline, tmp_path):
    """An ad-hoc run and an ad-hoc sweep of preprocess into the same store, writing elsewhere, are
    the newest preprocess runs; the report, rerun, still cites the run that wrote data/processed."""
    root = clone(tiny_pipeline, tmp_path / "project")
    before = _recorded_run(root, "preprocess")
    elsewhere = tmp_path / "elsewhere"
    redirect = [f"paths.processed={elsewhere}/processed", f"paths.metrics={elsewhere}/metrics"]
    run_in(root, "python", "src/preprocess.py", *redirect, f"paths.reports={elsewhere}/reports")
    run_in(root, "python", "src/preprocess.py", "-m", "seed=1", *redirect)
    client = MlflowClient(f"sqlite:///{root}/mlflow.db")
    exp = client.get_experiment_by_name("trajsynth")
    newer = [
        r.info.run_id
        for r in client.search_runs(
            [exp.experiment_id], "tags.stage = 'preprocess'", order_by=["attributes.start_time DESC"]
        )
    ][:3]
    assert len(newer) == 3 and before not in newer  # the single run, the sweep's parent and its job
    assert _recorded_run(root, "preprocess") == before
    assert json.loads((elsewhere / "reports" / "runs" / "preprocess.json").read_text())["run_id"] in newer
    run_in(root, "python", "src/report.py", "outputs=pipeline")
    md = (root / "reports" / "report.md").read_text()
    assert before in md and not any(r in md for r in newer)


def test_a_digit_changed_in_a_stage_s_metrics_stops_the_report_in_one_line(tiny_pipeline, tmp_path):
    """Each run record lists the sha256 of what its stage wrote under reports/; the report, reading
    a metrics file whose number was changed by hand since, stops with one line naming it and the
    stage to rerun, and writes nothing."""
    root = clone(tiny_pipeline, tmp_path / "project")
    listed = json.loads((root / "reports" / "runs" / "train_encoder.json").read_text())["outputs"]
    assert {"metrics/encoder.json", "plots/encoder_curves.json", "figures/encoder/curves.png"} <= set(listed)
    metrics = root / "reports" / "metrics" / "encoder.json"
    text = metrics.read_text()
    at = next(i for i, ch in enumerate(text) if ch.isdigit())
    metrics.write_text(text[:at] + str((int(text[at]) + 1) % 10) + text[at + 1 :])
    report = (root / "reports" / "report.md").read_bytes()
    proc = run_in(root, "python", "src/report.py", check=False)
    assert proc.returncode != 0
    (line,) = [ln for ln in proc.stderr.splitlines() if ln.startswith("error:")]
    assert "reports/metrics/encoder.json is damaged" in line and "dvc repro train_encoder" in line, line
    assert "Traceback" not in proc.stderr
    assert (root / "reports" / "report.md").read_bytes() == report


def test_the_one_dvc_metrics_file_is_the_summary_of_the_stages_numbers(tiny_pipeline):
    (workspace,) = json.loads(run_in(tiny_pipeline, "dvc", "metrics", "show", "--json").stdout).values()
    files = workspace["data"]
    assert list(files) == ["reports/summary.json"]
    summary = files["reports/summary.json"]["data"]
    assert 8 <= len(summary) <= 15, summary  # fits a screen in `dvc exp show`
    metrics = tiny_pipeline / "reports" / "metrics"
    decoder, encoder = (json.loads((metrics / f).read_text()) for f in ("decoder.json", "encoder.json"))
    assert summary["decoder/dtw_mt"] == decoder["test/dtw_mt"]
    assert summary["nearest_neighbour/dtw_mt"] == encoder["nn/dtw_mt"]
    assert summary["stand_still/dtw_mt"] == decoder["table_5_4/stand_still/dtw_mt"]
    ablations = pd.read_csv(tiny_pipeline / "reports" / "ablations.csv")
    assert summary["ablations/best_val_dtw_mt_from_nn"] == ablations["val/dtw_mt_from_nn"].min()


def test_pushed_results_pull_into_a_fresh_clone_up_to_date(tiny_pipeline, tmp_path):
    """The committed config's default remote, `../dvc-remote` beside the checkout: `dvc push` from
    the project, `git clone`, `dvc pull`, and the clone is up to date with nothing to rerun."""
    project = clone(tiny_pipeline, tmp_path / "project")
    shutil.copy2(ROOT / ".gitignore", project / ".gitignore")  # data, models and the store stay out of git
    git = ["git", "-c", "user.name=trajsynth-tests", "-c", "user.email=tests@trajsynth.invalid"]
    subprocess.run([*git, "add", "-A"], cwd=project, check=True)
    subprocess.run([*git, "commit", "-qm", "the pipeline's results"], cwd=project, check=True)
    run_in(project, "dvc", "push")
    assert any((tmp_path / "dvc-remote").rglob("*")), "nothing pushed to the remote beside the project"
    subprocess.run(["git", "clone", "-q", str(project), str(tmp_path / "fresh")], check=True)
    fresh = tmp_path / "fresh"
    assert not (fresh / "models").exists() and not (fresh / "data").exists()
    run_in(fresh, "dvc", "pull")
    assert (fresh / "models" / "decoder" / "full.pt").read_bytes() == (
        project / "models" / "decoder" / "full.pt"
    ).read_bytes()
    status = run_in(fresh, "dvc", "status").stdout
    assert "Data and pipelines are up to date" in status, status
    dry = run_in(fresh, "dvc", "repro", "--dry").stdout
    assert "Running stage" not in dry, dry
    assert "in sync" in run_in(fresh, "dvc", "status", "--cloud").stdout
