"""The sweep command works as written: `python src/train_decoder.py -m dropout=0,0.2`."""

import pandas as pd
from mlflow.tracking import MlflowClient

from .conftest import run_in


def test_decoder_sweep_runs_two_jobs_under_one_parent_with_a_summary(prepared):
    out = run_in(prepared, "python", "src/train_decoder.py", "-m", "dropout=0,0.2", "train_decoder.variants=[full]",
                 timeout=900).stdout
    client = MlflowClient(f"sqlite:///{prepared}/mlflow.db")
    exp = client.get_experiment_by_name("trajsynth")
    runs = client.search_runs([exp.experiment_id], "tags.stage = 'train_decoder'")
    parent = [r for r in runs if r.data.tags.get("sweep_parent") == "true"]
    children = [r for r in runs if "mlflow.parentRunId" in r.data.tags]
    assert len(parent) == 1 and len(children) == 2
    assert {r.data.tags["mlflow.parentRunId"] for r in children} == {parent[0].info.run_id}
    assert sorted(float(r.data.params["dropout"]) for r in children) == [0.0, 0.2]
    summaries = list((prepared / "logs" / "multirun").rglob("summary.csv"))
    assert len(summaries) == 1
    table = pd.read_csv(summaries[0])
    assert len(table) == 2 and sorted(table["dropout"]) == [0.0, 0.2] and "test/dtw_mt" in table
    # each job wrote its own outputs, none into the project's models/ or reports/
    assert len(list((prepared / "logs" / "multirun").rglob("models/decoder/full.pt"))) == 2
    assert not (prepared / "models" / "decoder").exists()
    assert "summary" in out


def test_single_runs_write_to_the_configured_paths(tiny_cfg, tmp_path):
    """Outside a multirun a stage writes to paths.models / paths.reports (e.g. experiment=real_data
    moves both), never to folders derived from the project root."""
    from trajsynth.config import validate
    from trajsynth.stage import output_dirs

    c = validate(tiny_cfg("train_decoder", "experiment=real_data"))
    models, reports = output_dirs(c)
    assert models == tmp_path / "models" / "real" and reports == tmp_path / "reports" / "real"
