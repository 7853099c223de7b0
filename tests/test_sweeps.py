"""The sweep command works as written: `python src/train_decoder.py -m dropout=0,0.2`."""

import json

import pandas as pd
from mlflow.tracking import MlflowClient

from .helpers.project import run_in


def test_decoder_sweep_runs_two_jobs_under_one_parent_with_a_summary(prepared):
    """Two jobs under one parent, with a summary; submitted again, the sweep runs only what it lacks."""
    status_before = run_in(prepared, "dvc", "status", "--json").stdout
    out = run_in(
        prepared, "python", "src/train_decoder.py", "-m", "dropout=0,0.2", "train_decoder.variants=[full]", timeout=900
    ).stdout
    client = MlflowClient(f"sqlite:///{prepared}/mlflow.db")
    exp = client.get_experiment_by_name("trajsynth")
    runs = client.search_runs([exp.experiment_id], "tags.stage = 'train_decoder'")
    parent = [r for r in runs if r.data.tags.get("sweep_parent") == "true"]
    children = [r for r in runs if "mlflow.parentRunId" in r.data.tags]
    assert len(parent) == 1 and len(children) == 2
    assert {r.data.tags["mlflow.parentRunId"] for r in children} == {parent[0].info.run_id}
    assert sorted(float(r.data.params["dropout"]) for r in children) == [0.0, 0.2]
    # the UI's own fields: readable child names, user, source and commit
    assert sorted(r.info.run_name.split(",")[0] for r in children) == ["dropout=0", "dropout=0.2"]
    for r in [*children, *parent]:
        t = r.data.tags
        assert t["mlflow.source.name"] == "src/train_decoder.py" and t["mlflow.source.type"] == "LOCAL"
        assert t["mlflow.user"] and len(t["mlflow.source.git.commit"]) == 40
    summaries = list((prepared / "logs" / "multirun").rglob("summary.csv"))
    assert len(summaries) == 1
    table = pd.read_csv(summaries[0])
    assert len(table) == 2 and sorted(table["dropout"]) == [0.0, 0.2] and "test/dtw_mt" in table
    # each job wrote its own outputs, none into the project's models/ or reports/
    assert len(list((prepared / "logs" / "multirun").rglob("models/decoder/full.pt"))) == 2
    assert not (prepared / "models" / "decoder").exists()
    assert not (prepared / "reports" / "runs" / "train_decoder.json").exists()  # an ad-hoc sweep: no record of its own
    assert len(list((prepared / "logs" / "multirun").rglob("reports/runs/train_decoder.json"))) == 2  # each job's
    assert "summary" in out
    # the parent carries the sweep's answer: the best child by the stage's validation objective
    best = min(children, key=lambda r: r.data.metrics["val/loss"])
    p = client.get_run(parent[0].info.run_id).data
    assert {r.data.tags["objective"] for r in children} == {"val/loss"}
    assert p.tags["best_child_run_id"] == best.info.run_id and p.metrics["val/loss"] == best.data.metrics["val/loss"]
    assert p.params["dropout"] == best.data.params["dropout"] and len(p.params) == len(best.data.params)
    # the sweep left every DVC output as it was
    assert run_in(prepared, "dvc", "status", "--json").stdout == status_before
    resubmitted_sweep_takes_over_the_finished_jobs(prepared, client, exp.experiment_id, parent[0])


def resubmitted_sweep_takes_over_the_finished_jobs(prepared, client, exp: str, first) -> None:
    """The same sweep submitted again with one more value: the jobs that finished are not trained
    again (their runs, now children of the new parent, and their files, copied into the new jobs'
    folders), the new one runs; ``rerun_finished=true`` runs a finished job anyway, as a new run."""
    flags = ("train_decoder.variants=[full]",)
    second = run_in(prepared, "python", "src/train_decoder.py", "-m", "dropout=0,0.2,0.4", *flags, timeout=900)

    def jobs() -> list:
        children = client.search_runs([exp], "tags.stage = 'train_decoder'")
        return [r for r in children if "sweep" in r.data.tags and "sweep_parent" not in r.data.tags]

    (taken,) = [
        r for r in client.search_runs([exp], "tags.sweep_parent = 'true'") if r.info.run_id != first.info.run_id
    ]
    runs = jobs()
    assert taken.info.status == "FINISHED"
    assert sorted(float(r.data.params["dropout"]) for r in runs) == [0.0, 0.2, 0.4]  # 0 and 0.2 trained once
    folder = prepared / "logs" / "multirun" / "train_decoder"
    log = (second.stdout + second.stderr).replace("\n", " ")
    for num, r in enumerate(sorted(runs, key=lambda r: float(r.data.params["dropout"]))):
        assert r.data.tags["mlflow.parentRunId"] == taken.info.run_id
        if num == 2:  # the new value: run by this sweep
            assert r.data.tags["sweep"] == taken.data.tags["sweep"] and "first_sweep" not in r.data.tags
            continue
        assert (
            r.data.tags["first_sweep"] == first.data.tags["sweep"] and r.data.tags["sweep"] == taken.data.tags["sweep"]
        )
        assert f"its run {r.info.run_id} and outputs are taken over" in log
        before, after = folder / first.data.tags["sweep"] / str(num), folder / taken.data.tags["sweep"] / str(num)
        for rel in ("models/decoder/full.pt", "reports/runs/train_decoder.json"):
            assert (after / rel).read_bytes() == (before / rel).read_bytes()
    table = pd.read_csv(folder / taken.data.tags["sweep"] / "summary.csv")
    assert sorted(table["dropout"]) == [0.0, 0.2, 0.4] and set(table["status"]) == {"FINISHED"}
    assert client.get_run(taken.info.run_id).data.tags["best_child_run_id"] in {r.info.run_id for r in runs}

    run_in(prepared, "python", "src/train_decoder.py", "-m", "dropout=0.4", "rerun_finished=true", *flags, timeout=900)
    assert len([r for r in jobs() if r.data.params["dropout"] == "0.4"]) == 2  # trained anew: a run of its own


def test_an_ad_hoc_run_writes_its_own_folder_and_leaves_dvc_status_unchanged(prepared):
    """`python src/train_decoder.py dropout=0.1` outside DVC: its outputs go under
    logs/runs/train_decoder/<time>, the pipeline's models/ and reports/ are left as DVC made them."""
    status_before = run_in(prepared, "dvc", "status", "--json").stdout
    encoder = (prepared / "models" / "encoder" / "encoder.pt").read_bytes()
    run_in(prepared, "python", "src/train_decoder.py", "dropout=0.1", "train_decoder.variants=[full]", timeout=600)
    (folder,) = (prepared / "logs" / "runs" / "train_decoder").iterdir()
    assert (folder / "models" / "decoder" / "full.pt").exists()
    assert (folder / "reports" / "metrics" / "decoder.json").exists()
    record = json.loads((folder / "reports" / "runs" / "train_decoder.json").read_text())
    assert (
        not (prepared / "models" / "decoder").exists()
        and not (prepared / "reports" / "metrics" / "decoder.json").exists()
    )
    assert (prepared / "models" / "encoder" / "encoder.pt").read_bytes() == encoder
    assert run_in(prepared, "dvc", "status", "--json").stdout == status_before
    run = MlflowClient(f"sqlite:///{prepared}/mlflow.db").get_run(record["run_id"])
    assert run.data.tags["run_folder"] == str(folder) and run.info.status == "FINISHED"
    # outputs=pipeline writes the pipeline's folders, as a script chaining stages by hand wants
    recorded = prepared / "reports" / "runs" / "export_contexts.json"
    before = json.loads(recorded.read_text())["run_id"]
    run_in(prepared, "python", "src/export_contexts.py", "outputs=pipeline", timeout=600)
    assert json.loads(recorded.read_text())["run_id"] != before
    assert not (prepared / "logs" / "runs" / "export_contexts").exists()


def test_single_runs_write_to_the_configured_paths(tiny_cfg, tmp_path):
    """Outside a multirun a stage writes to paths.models / paths.reports (e.g. experiment=real_data
    moves both), never to folders derived from the project root."""
    from trajsynth.config import validate
    from trajsynth.stage import output_dirs

    c = validate(tiny_cfg("train_decoder", "experiment=real_data"))
    models, reports = output_dirs(c)
    assert models == tmp_path / "models" / "real" and reports == tmp_path / "reports" / "real"


def test_crossval_folds_run_as_sweep_jobs_and_the_headline_pools_them(prepared):
    """`python src/crossval.py` runs one job per fold (children of one parent run), each writes
    its fold; `python src/headline.py` pools them into headline.csv with every floor and ceiling."""
    run_in(
        prepared, "python", "src/crossval.py", "outputs=pipeline", "evaluate.fold=0,1", timeout=900
    )  # the tiny profile has 2 folds
    client = MlflowClient(f"sqlite:///{prepared}/mlflow.db")
    exp = client.get_experiment_by_name("trajsynth")
    runs = client.search_runs([exp.experiment_id], "tags.stage = 'crossval'")
    parent = [r for r in runs if r.data.tags.get("sweep_parent") == "true"]
    children = [r for r in runs if "mlflow.parentRunId" in r.data.tags]
    assert len(parent) == 1 and sorted(r.data.params["evaluate.fold"] for r in children) == ["0", "1"]
    assert all(r.info.status == "FINISHED" for r in runs)
    phases = ("encoder", "pool", "decoder_none", "decoder_full", "decoder_guided", "biases", "flow", "test_answers")
    for r in children:  # each fold says where its time went
        assert all(r.data.metrics[f"time/{p}_s"] >= 0 for p in phases)
    for k in (0, 1):
        assert (prepared / "reports" / "crossval" / f"fold_{k}" / "scores.csv").exists()
    record = json.loads((prepared / "reports" / "runs" / "crossval.json").read_text())
    assert record["run_id"] == parent[0].info.run_id  # the stage's own sweep: its parent stands for the folds
    run_in(prepared, "python", "src/headline.py", "outputs=pipeline", timeout=300)
    table = pd.read_csv(prepared / "reports" / "headline.csv")
    assert list(table.columns) == ["method", "protocol", "metric", "mean", "ci_low", "ci_high", "n_folds", "n_pairs"]
    models = {
        f"rnn_mdn_{v}{d}" for v in ("none", "full", "guided") for d in ("", "_mbr", "_rstart_rmbr")
    }  # tiny profile
    methods = {
        "stand_still",
        "nn_replay",
        "knn_medoid",
        "raw_feature_nn",
        "raw_pool_mbr",
        "dme_nn",
        "chance",
        "hover_far",
        "stand_still_far",
        "raw_pool_mbr_x2",
        "raw_pool_mbr_x3",
        "random_replay_rmbr",
        "oracle_retrieval",
        "same_pair",
        "same_pair_medoid",
        "generator_chosen",
        "flow_mbr",
        "flow_rmbr",
    } | models
    assert set(table.method) == methods and set(table.protocol) == {"fair", "thesis"}
    paired = {"dtw_mt_expert_paired_diff", "dtw_mt_paired_diff", "success_paired_diff"}
    paired |= {"dtw_mt_expert_vs_control_paired_diff"}  # every generator against the control too
    assert {
        "dtw_mt_expert",
        "success",
        "dtw_mt",
        "accuracy",
        "dtw_mt_unweighted",
        "interaction_translation_cm",
        "interaction_rotation_deg",
        "gripper_agreement",
    } | paired == set(table.metric)  # the old dtw_mt_paired_diff_nn is gone
    assert (table.n_folds == 2).all()
    for metric in paired:
        assert set(table[table.metric == metric].method) == models | {"generator_chosen", "flow_mbr", "flow_rmbr"}
    assert (prepared / "reports" / "figures" / "headline.png").exists()
    target = json.loads((prepared / "reports" / "target.json").read_text())
    assert set(target) == {
        "model",
        "protocol",
        "dtw_mt_expert",
        "dtw_mt",
        "interaction_translation_cm",
        "interaction_rotation_deg",
        "met",
        "metric_checks",
        "folds",
    }
    assert target["model"] == "generator_chosen" and target["protocol"] == "fair"
    assert set(target["folds"]) == {"0", "1"}
    for k in (0, 1):  # each fold's choice: its own validation pairs' best generator on dtw_mt_expert
        fold_dir = prepared / "reports" / "crossval" / f"fold_{k}"
        choices = json.loads((fold_dir / "choices.json").read_text())
        val = pd.read_csv(fold_dir / "val_scores.csv")
        val = val[(val.metric == "dtw_mt_expert") & val.method.isin(models | {"flow_mbr", "flow_rmbr"})]
        assert choices["generator_chosen"] == val.groupby("method")["value"].mean().idxmin()
        assert target["folds"][str(k)]["generator_chosen"] == choices["generator_chosen"]
        assert set(choices["pool"]) == {"pool_pairs", "pool_temperature", "val_by_setting"}  # the tiny grid
        assert set(choices["flow"]["val_by_noise"]["flow_rmbr"]) == {"0.5", "1.0"}  # the tiny noise grid
        assert set(choices["pool"]["val_by_setting"]) == {"2/0.035", "2/0.07"}
        assert set(choices["copies"]) == {
            "train_demos_left_out",
            "val_demos_left_out",
            "test_experts_with_copy_in_training",
        }
        assert choices["copies"]["test_experts_with_copy_in_training"] == 0  # copies were left out of training


def test_headline_refuses_missing_folds(prepared):
    proc = run_in(prepared, "python", "src/headline.py", check=False, timeout=300)
    assert proc.returncode == 2 and "no scores.csv for folds [0, 1]" in proc.stderr
    assert "Traceback" not in proc.stderr  # one line naming the stage to run
