"""download and preprocess as stage scripts and through `dvc repro`, in a temp copy."""

import json

import numpy as np
import yaml

from trajsynth.data.processed import ProcessedDataset

from .helpers.dme_export import fabricate_export, sha256_override
from .helpers.project import DME_EXPORT_DIR, needs_real_data, run_in


def test_dvc_repro_preprocess_then_params_change_reruns_exactly_what_changed(project):
    run_in(project, "dvc", "repro", "preprocess")
    ds = ProcessedDataset.load(project / "data" / "processed")
    assert len(ds.demos) == 48 and ds.traj15.shape == (48, 15, 10) and ds.traj25.shape == (48, 25, 10)
    card = json.loads((project / "reports" / "metrics" / "data_card.json").read_text())
    assert card["n_demos"] == 48 and card["source"] == "synthetic"
    # Hydra wrote no folders into the project for single runs
    assert not (project / "outputs").exists() and not list(project.glob("*.log"))

    # nothing changed: nothing runs
    out = run_in(project, "dvc", "repro", "preprocess").stdout
    assert "didn't change, skipping" in out and "Running stage" not in out

    # a preprocess-only param: download is skipped, preprocess reruns with the new value
    params = yaml.safe_load((project / "params.yaml").read_text())
    params["preprocess"]["decoder_waypoints"] = 20
    (project / "params.yaml").write_text(yaml.safe_dump(params, sort_keys=False))
    out = run_in(project, "dvc", "repro", "preprocess").stdout
    assert "Running stage 'preprocess'" in out and "Running stage 'download'" not in out
    assert ProcessedDataset.load(project / "data" / "processed").traj25.shape == (48, 20, 10)


def test_dvc_exp_run_set_param_changes_what_the_stage_runs_with(project):
    run_in(project, "dvc", "exp", "run", "preprocess", "-S", "preprocess.encoder_waypoints=12")
    ds = ProcessedDataset.load(project / "data" / "processed")
    assert ds.traj15.shape[1] == 12  # the stage ran with the value DVC recorded
    params = yaml.safe_load((project / "params.yaml").read_text())
    assert params["preprocess"]["encoder_waypoints"] == 12


def test_stage_scripts_log_one_run_each_with_params_tags_and_metrics(project):
    run_in(project, "python", "src/download.py", "outputs=pipeline")
    run_in(project, "python", "src/preprocess.py", "outputs=pipeline")
    from mlflow.tracking import MlflowClient

    client = MlflowClient(f"sqlite:///{project}/mlflow.db")
    exp = client.get_experiment_by_name("trajsynth")
    runs = {r.data.tags["stage"]: r for r in client.search_runs([exp.experiment_id])}
    assert set(runs) == {"download", "preprocess"}
    pre = runs["preprocess"]
    assert pre.info.status == "FINISHED"
    assert pre.data.params["preprocess.decoder_waypoints"] == "25" and pre.data.params["data.source"] == "synthetic"
    assert len(pre.data.tags["git_commit"]) >= 7 and len(pre.data.tags["data_hash"]) == 64
    assert pre.data.metrics["n_demos"] == 48
    artifacts = {a.path for a in client.list_artifacts(pre.info.run_id, "config")}
    assert "config/resolved.yaml" in artifacts


@needs_real_data
def test_dme_npy_through_both_stages(project):
    extra = ["data=dme_npy", f"data.path={DME_EXPORT_DIR}"]
    run_in(project, "python", "src/download.py", "outputs=pipeline", *extra)
    run_in(project, "python", "src/preprocess.py", "outputs=pipeline", *extra)
    ds = ProcessedDataset.load(project / "data" / "processed")
    assert ds.traj15.shape == (1225, 15, 10) and ds.pc_grid.shape == (248, 1000) and ds.bow.shape == (248, 250)
    # the split groups by pair: no pair in both
    tr = set(ds.demos.loc[ds.demos.split == "train", "pair_id"])
    te = set(ds.demos.loc[ds.demos.split == "test", "pair_id"])
    assert tr.isdisjoint(te) and 0.15 < len(te) / (len(tr) + len(te)) < 0.25
    # normalisation statistics come from the training split only
    train = ds.split_index("train")
    from trajsynth.data.preprocess import decoder_inputs

    _, mean, std = decoder_inputs(ds.traj25, train)
    assert np.allclose(mean, ds.norm_mean) and np.allclose(std, ds.norm_std)


def test_fabricated_dme_export_through_both_stages(project, tmp_path):
    """The twin of test_dme_npy_through_both_stages on a small export written in the real one's
    format (the same four file names, (D, 150) float64 trajectories, bag-of-words rows in pair
    order, a pair that repeats its neighbour's instruction, pairs without demonstrations).
    A local copy is always sha256-checked: ``data.file_sha256`` (all four files) replaces the
    pinned real checksums, which would refuse it."""
    per_pair = [3, 2, 4, 0, 2, 3, 2, 5, 2, 0, 3, 2, 4, 2, 3, 2, 0, 2, 3, 2]
    fab = fabricate_export(tmp_path / "dme", per_pair, repeats_previous=(5,), vocabulary=14, grid=27, seed=1)
    n_demos, n_pairs = sum(per_pair), len(per_pair)
    extra = ["data=dme_npy", f"data.path={fab.folder}", sha256_override(fab.checksums)]
    bad = ["outputs=pipeline", "data=dme_npy", f"data.path={fab.folder}"]
    refused = run_in(project, "python", "src/download.py", *bad, check=False)
    assert refused.returncode != 0 and "sha256 mismatch" in refused.stdout + refused.stderr
    run_in(project, "python", "src/download.py", "outputs=pipeline", *extra)
    run_in(project, "python", "src/preprocess.py", "outputs=pipeline", *extra)
    ds = ProcessedDataset.load(project / "data" / "processed")
    assert ds.traj15.shape == (n_demos, 15, 10) and ds.traj25.shape == (n_demos, 25, 10)
    assert ds.pc_grid.shape == (n_pairs, 27) and ds.bow.shape == (n_pairs, 14)  # sizes from the data
    assert len(ds.pairs) == n_pairs and len(ds.demos) == n_demos
    np.testing.assert_array_equal(ds.demos["pair_id"], fab.demo_pair)  # pair 5's demos went to pair 4
    card = json.loads((project / "reports" / "metrics" / "data_card.json").read_text())
    assert card["source"] == "dme_npy" and card["n_demos"] == n_demos and card["pairs_without_demos"] == 4
    # the split groups by pair: no pair in both, every demo in its pair's split
    tr = set(ds.demos.loc[ds.demos.split == "train", "pair_id"])
    te = set(ds.demos.loc[ds.demos.split == "test", "pair_id"])
    assert tr and te and tr.isdisjoint(te)
    assert (ds.pairs.split == "test").sum() == 4  # GroupShuffleSplit: ceil(0.2 * 20) pairs held out
    np.testing.assert_array_equal(ds.demos["split"], ds.pairs["split"].to_numpy()[ds.demos["pair_id"]])
    # normalisation statistics come from the training split only
    train = ds.split_index("train")
    assert 0 < len(train) < n_demos
    from trajsynth.data.preprocess import decoder_inputs

    _, mean, std = decoder_inputs(ds.traj25, train)
    assert np.allclose(mean, ds.norm_mean) and np.allclose(std, ds.norm_std)
    _, mean_all, std_all = decoder_inputs(ds.traj25, np.arange(n_demos))
    assert not np.allclose(mean_all, ds.norm_mean) and not np.allclose(std_all, ds.norm_std)
