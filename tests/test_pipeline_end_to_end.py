"""The whole pipeline through `dvc repro` on the tiny profile: every stage's outputs, the
report and its run ids, the ablation table, the MLflow store."""

import json

import pandas as pd
from mlflow.tracking import MlflowClient

STAGE_OUTPUTS = {
    "download": ["data/raw/folds.json"],
    "preprocess": ["data/processed/arrays.npz", "reports/metrics/data_card.json"],
    "train_encoder": ["models/encoder/encoder.pt", "data/dtw/dtw_mt.npz", "reports/metrics/encoder.json",
                      "reports/plots/encoder_curves.json", "reports/figures/encoder/curves.png"],
    "export_contexts": ["data/contexts/pairs.parquet", "data/contexts/demos.parquet"],
    "tsne": ["reports/figures/tsne/tsne.png", "reports/figures/tsne/tsne.csv", "reports/plots/tsne.json"],
    "train_decoder": ["models/decoder/full.pt", "models/decoder/none.pt", "reports/metrics/decoder.json",
                      "reports/tables/decoder/table_5_3.csv", "reports/figures/decoder/synthesis.png",
                      "reports/plots/decoder_curves.json"],
    "ablations": ["reports/ablations.csv", "reports/metrics/ablations.json"],
    "report": ["reports/report.md", "reports/report.html"],
    "package": ["models/bundle/bundle.json", "models/bundle/MODEL_CARD.md", "reports/model_card.md",
                "reports/registered_model.json"],
}


def test_every_stage_wrote_its_outputs(tiny_pipeline):
    missing = [f"{stage}: {p}" for stage, paths in STAGE_OUTPUTS.items() for p in paths
               if not (tiny_pipeline / p).exists()]
    assert not missing, missing
    assert "didn't change" not in (tiny_pipeline / "repro.log").read_text().split("Running stage 'download'")[0]


def test_every_stage_has_a_finished_mlflow_run(tiny_pipeline):
    client = MlflowClient(f"sqlite:///{tiny_pipeline}/mlflow.db")
    exp = client.get_experiment_by_name("trajsynth")
    runs = client.search_runs([exp.experiment_id])
    stages = {r.data.tags.get("stage") for r in runs if "mlflow.parentRunId" not in r.data.tags}
    assert stages >= set(STAGE_OUTPUTS)
    assert all(r.info.status == "FINISHED" for r in runs)
    for r in runs:  # the fields MLflow's UI shows: user, source, version
        t = r.data.tags
        assert t["mlflow.user"] and t["mlflow.source.type"] == "LOCAL", t
        assert t["mlflow.source.name"] == f"src/{t['stage']}.py" and len(t["mlflow.source.git.commit"]) == 40, t


def test_report_names_the_run_ids_it_used_and_sets_thesis_figures_beside_ours(tiny_pipeline):
    md = (tiny_pipeline / "reports" / "report.md").read_text()
    client = MlflowClient(f"sqlite:///{tiny_pipeline}/mlflow.db")
    exp = client.get_experiment_by_name("trajsynth")
    for stage in ("preprocess", "train_encoder", "train_decoder"):
        latest = client.search_runs([exp.experiment_id], f"tags.stage = '{stage}'", order_by=["attributes.start_time DESC"])[0]
        assert latest.info.run_id in md, stage
    assert "dtw_mt (thesis)" in md and "Table 5-4" in md and "Ablations" in md
    html = (tiny_pipeline / "reports" / "report.html").read_text()
    assert "data:image/png;base64," in html and "<img src=\"figures" not in html  # self-contained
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
