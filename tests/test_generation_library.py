"""Generation as a library: queries, retrieval, determinism, the bundle's round trip, the raw
format's round trip, and each refusal (no pipeline run needed: tests/helpers/bundle.py)."""

from __future__ import annotations

import json

import numpy as np
import pandas as pd
import pytest

from tests.helpers.params import flow_section
from trajsynth.data.raw_reader import parse_demonstration
from trajsynth.errors import DamagedStageOutputError
from trajsynth.generation.bundle import ModelBundle, ModelLoadError
from trajsynth.generation.export import write_outputs
from trajsynth.generation.generate import generate, retrieve
from trajsynth.generation.pyfunc import TrajsynthModel, input_example, predict
from trajsynth.generation.query import (
    InputError,
    UnknownWordsWarning,
    export_row,
    instruction_bow,
    point_cloud_query,
    read_row_file,
)
from trajsynth.inference.decoding import Decoding
from trajsynth.metrics import dtw_mt_matrix

from .helpers.bundle import cloud_file, export_bundle, tiny_bundle
from .helpers.project import needs_real_data


@pytest.fixture(scope="module")
def made(tmp_path_factory):
    folder = tmp_path_factory.mktemp("gen")
    bundle, ds = tiny_bundle(folder / "raw")
    cloud, instruction = cloud_file(folder / "raw", ds)
    return bundle, ds, cloud, instruction, folder


def test_query_is_what_preprocess_computes_for_the_same_pair(made):
    bundle, ds, cloud, instruction, _ = made
    q = point_cloud_query(cloud, instruction, bundle.grid, bundle.vocabulary)
    j = int(ds.split_index("test", of="pairs")[0])
    np.testing.assert_array_equal(q.pc_grid, ds.pc_grid[j])
    np.testing.assert_array_equal(q.bow, ds.bow[j])


def test_same_seed_same_trajectories_other_seed_other(made):
    bundle, _, cloud, instruction, _ = made
    q = point_cloud_query(cloud, instruction, bundle.grid, bundle.vocabulary)
    a, b = generate(bundle, q, n_samples=3, seed=4), generate(bundle, q, n_samples=3, seed=4)
    c = generate(bundle, q, n_samples=3, seed=5)
    assert a.trajectories.shape == (3, 25, 10)
    np.testing.assert_array_equal(a.trajectories, b.trajectories)
    assert not np.allclose(a.trajectories, c.trajectories)
    assert np.isfinite(a.log_likelihood).all() and a.log_likelihood.shape == (3,)


def test_every_answer_starts_at_the_retrieved_start_waypoint(made):
    bundle, _, cloud, instruction, _ = made
    q = point_cloud_query(cloud, instruction, bundle.grid, bundle.vocabulary)
    r = retrieve(bundle, q)
    lib = bundle.library
    # the nearest neighbour is the most similar training demonstration by embedding
    assert r.nn == int(np.argmax(lib.demo_emb @ r.embedding[0]))
    assert set(lib.demo_pair[r.pool]) <= set(range(len(lib.pair_features))) and np.isclose(r.pool_weights.sum(), 1)
    # the pool's pick is the evaluation's raw_pool_mbr: the smallest weighted expert-weighted DTW-MT to the pool
    risk = dtw_mt_matrix(list(lib.traj15[r.pool]), weighting="expert", progress=False) @ r.pool_weights
    assert r.pool_mbr == r.pool[np.argmin(risk)]
    for start, demo in (("nn", r.nn), ("pool", r.pool_mbr)):
        g = generate(bundle, q, n_samples=2, decoding=Decoding("t", start, "self", 3), seed=0)
        assert g.start_demo == demo
        np.testing.assert_allclose(g.trajectories[:, 0], np.repeat(lib.traj25[demo, :1], 2, 0), atol=1e-6)


def test_selection_returns_one_of_its_candidates(made):
    bundle, _, cloud, instruction, _ = made
    q = point_cloud_query(cloud, instruction, bundle.grid, bundle.vocabulary)
    pool = generate(bundle, q, n_samples=1, decoding=Decoding("t", "nn", "self", 5), seed=0)
    cands = generate(bundle, q, n_samples=5, decoding=Decoding("t", "nn", "none", 5), seed=0).trajectories
    assert sum(np.array_equal(pool.trajectories[0], c) for c in cands) == 1


def test_bundle_round_trip_generates_the_same(made, tmp_path):
    bundle, _, cloud, instruction, _ = made
    bundle.save(tmp_path / "b", card="# card\n")
    again = ModelBundle.load(tmp_path / "b")
    assert (tmp_path / "b" / "MODEL_CARD.md").read_text() == "# card\n"
    q = point_cloud_query(cloud, instruction, bundle.grid, bundle.vocabulary)
    np.testing.assert_array_equal(
        generate(bundle, q, n_samples=2, seed=1).trajectories, generate(again, q, n_samples=2, seed=1).trajectories
    )


def test_outputs_read_back_through_the_raw_reader(made, tmp_path):
    bundle, _, cloud, instruction, _ = made
    q = point_cloud_query(cloud, instruction, bundle.grid, bundle.vocabulary)
    g = generate(bundle, q, n_samples=3, seed=0)
    paths = write_outputs(tmp_path / "out", g, q, model="test", figures=False)
    doc = json.loads(paths["trajectories.json"].read_text())
    assert len(doc["trajectories"]) == 3
    for i, t in enumerate(g.trajectories):
        back = parse_demonstration(paths[f"trajectory_{i}"])
        np.testing.assert_allclose(back, t, atol=1e-8)  # 9 decimals in the file
        np.testing.assert_allclose(np.array(doc["trajectories"][i]["waypoints"]), t[:, 3:], atol=1e-8)
        assert doc["trajectories"][i]["gripper"] == [["open", "close", "hold"][k] for k in t[:, :3].argmax(1)]


def test_unknown_words_warn_and_no_known_word_is_refused(made):
    bundle, *_ = made
    word = bundle.vocabulary[0]
    with pytest.warns(UnknownWordsWarning, match="flibbertigibbet"):
        bow = instruction_bow(f"{word} flibbertigibbet", bundle.vocabulary)
    assert bow.sum() == 1
    with pytest.raises(InputError, match="no word is in the model's vocabulary"):
        instruction_bow("flibbertigibbet wibble", bundle.vocabulary)
    with pytest.raises(InputError, match="words are unknown"):
        instruction_bow("push", [])


@pytest.mark.parametrize(
    "text, message",
    [
        ("", "no points"),
        ("0.1,0.2,0.3\n0.1,nan,0.3\n", r"cloud.csv:2: non-finite number"),
        ("0.1,0.2\n", "need at least x,y,z"),
        (
            "x,y,z\n0.1,0.2,0.3\n",
            r"cloud.csv:1: not a number: 'x' \(line 'x,y,z' looks like a header; .*comma-separated",
        ),
        ("0.1 0.2 0.3\n0.2 0.3 0.4\n", r"cloud.csv:1: .*values separated by spaces or tabs; .*comma-separated"),
    ],
)
def test_bad_point_cloud_files_name_the_file(made, tmp_path, text, message):
    bundle, *_ = made
    f = tmp_path / "cloud.csv"
    f.write_text(text)
    with pytest.raises(InputError, match=message) as e:
        point_cloud_query(f, bundle.vocabulary[0], bundle.grid, bundle.vocabulary)
    assert str(f) in str(e.value)
    with pytest.raises(InputError, match="missing.csv"):
        point_cloud_query(tmp_path / "missing.csv", bundle.vocabulary[0], bundle.grid, bundle.vocabulary)


def test_export_rows_are_checked(tmp_path):
    np.save(tmp_path / "grid.npy", np.ones((3, 4)))
    np.testing.assert_array_equal(read_row_file(tmp_path / "grid.npy", 2, 4, "generate.grid"), np.ones(4))
    with pytest.raises(InputError, match="grid_row=3"):
        read_row_file(tmp_path / "grid.npy", 3, 4, "generate.grid")
    with pytest.raises(InputError, match="need 5 values"):
        read_row_file(tmp_path / "grid.npy", 0, 5, "generate.grid")
    with pytest.raises(InputError, match="NaN"):
        export_row([1.0, np.nan], 2, "bow")
    with pytest.raises(InputError, match="all 2 values are zero"):
        export_row([0.0, 0.0], 2, "bow")


def test_too_many_samples_and_bad_options_are_refused(made):
    bundle, _, cloud, instruction, _ = made
    q = point_cloud_query(cloud, instruction, bundle.grid, bundle.vocabulary)
    with pytest.raises(InputError, match="n_samples: 21 is outside 1..20"):
        generate(bundle, q, n_samples=21)
    with pytest.raises(InputError, match="bias"):
        generate(bundle, q, n_samples=1, bias=-1.0)


def test_a_damaged_bundle_names_the_file(made, tmp_path):
    bundle, *_ = made
    bundle.save(tmp_path / "b")
    (tmp_path / "b" / "decoder.pt").write_bytes(b"not a checkpoint")
    with pytest.raises(ModelLoadError, match="decoder.pt: does not load"):
        ModelBundle.load(tmp_path / "b")
    with pytest.raises(ModelLoadError, match="not a trajsynth model bundle"):
        ModelBundle.load(tmp_path / "nowhere")


def test_pyfunc_predict_matches_generate_and_refuses_bad_rows(made):
    from mlflow.exceptions import MlflowException

    bundle, _, cloud, instruction, _ = made
    q = point_cloud_query(cloud, instruction, bundle.grid, bundle.vocabulary)
    df = predict(bundle, input_example(bundle, q), {"n_samples": 2, "seed": 3})
    g = generate(bundle, q, n_samples=2, seed=3)
    assert list(df["sample"]) == [0, 1]
    np.testing.assert_allclose(np.array(df["waypoints"].tolist()), g.trajectories[:, :, 3:], atol=1e-8)
    model = TrajsynthModel()
    model.bundle = bundle
    bad = input_example(bundle, q).drop(columns=["instruction"])
    with pytest.raises(MlflowException, match="needs instruction") as e:
        model.predict(None, bad)
    assert e.value.get_http_status_code() == 400
    ragged = pd.DataFrame([{"point_cloud": [[0.0, 0.1, 0.2], [0.3]], "instruction": instruction}])
    with pytest.raises(MlflowException, match="rows of one length"):
        model.predict(None, ragged)
    with pytest.raises(MlflowException, match="selection must be one of"):
        model.predict(None, input_example(bundle, q), {"selection": "best"})


@needs_real_data
@pytest.mark.real_data
@pytest.mark.integration  # preprocesses the whole real export: tens of seconds
def test_an_export_model_takes_the_exports_rows_and_refuses_text(tmp_path):
    from trajsynth.generation.query import Query
    from trajsynth.paths import DME_EXPORT_DIR

    bundle, ds = export_bundle(DME_EXPORT_DIR)
    j = int(ds.split_index("test", of="pairs")[0])
    pc = read_row_file(DME_EXPORT_DIR / "pc_data_248.npy", j, bundle.pc_dim, "generate.grid")
    bow = read_row_file(DME_EXPORT_DIR / "l_data_248.npy", j, bundle.bow_dim, "generate.bow")
    np.testing.assert_array_equal(pc, ds.pc_grid[j])  # the row preprocess used for that pair
    g = generate(bundle, Query(pc, bow), n_samples=2, seed=0)
    assert g.trajectories.shape == (2, 25, 10) and np.isfinite(g.trajectories).all()
    with pytest.raises(InputError, match="words are unknown"):
        instruction_bow("push the button", bundle.vocabulary)
    from trajsynth.generation.query import cloud_grid

    with pytest.raises(InputError, match="takes the export's grid rows"):
        cloud_grid(np.zeros((3, 3)), bundle.grid)


def _query(made):
    bundle, _, cloud, instruction, _ = made
    return point_cloud_query(cloud, instruction, bundle.grid, bundle.vocabulary)


def test_the_flow_answers_as_the_evaluations_flow_rows(made):
    """generator=flow with selection pool / self is flow_rmbr / flow_mbr of the headline for one
    pair: the same samples (same seed) and the same pick, against the same retrieved pool."""
    from trajsynth.inference.flow import flow_answers
    from trajsynth.inference.retrieval import raw_features

    bundle, *_ = made
    q = _query(made)
    r = retrieve(bundle, q)
    feats = raw_features(q.pc_grid[None], q.bow[None])
    s = flow_section(mbr_candidates=4, rmbr_candidates=6)
    for selection, name, n in (("pool", "flow_rmbr", 6), ("self", "flow_mbr", 4)):
        g = generate(bundle, q, n_samples=1, decoding=Decoding("t", "pool", selection, n), seed=3, generator="flow")
        want = flow_answers(
            bundle.flow, name, feats, [bundle.library.traj25[r.pool]], [r.pool_weights], s, noise_scale=1.0, seed=3
        )
        np.testing.assert_array_equal(g.trajectories, want)
        assert g.generator == "flow" and g.start_demo == -1 and np.isnan(g.log_likelihood).all()
    raw = generate(bundle, q, n_samples=5, decoding=Decoding("t", "pool", "none", 5), seed=3, generator="flow")
    assert raw.trajectories.shape == (5, 25, 10) and len({t.tobytes() for t in raw.trajectories}) == 5
    np.testing.assert_allclose(np.linalg.norm(raw.trajectories[..., 6:], axis=-1), 1.0)  # unit quaternions
    assert set(raw.trajectories[..., :3].sum(-1).ravel()) == {1.0}  # one gripper status each


def test_the_noise_scale_is_the_flows_sampling_bias(made):
    bundle, *_ = made
    q = _query(made)
    d = Decoding("t", "pool", "none", 20)
    spread = {
        s: generate(bundle, q, n_samples=20, decoding=d, seed=0, generator="flow", noise_scale=s)
        .trajectories[..., 3:6]
        .std(0)
        .mean()
        for s in (0.1, 1.0)
    }
    assert spread[0.1] < 0.5 * spread[1.0]


def test_a_flow_bundle_round_trips_and_an_old_bundle_loads_as_the_rnn_mdn(made, tmp_path):
    import dataclasses

    bundle, *_ = made
    q = _query(made)
    flow_default = dataclasses.replace(bundle, decoding=dataclasses.replace(bundle.decoding, generator="flow"))
    flow_default.save(tmp_path / "b")
    again = ModelBundle.load(tmp_path / "b")
    assert again.decoding.generator == "flow" and again.flow is not None
    a, b = (generate(m, q, n_samples=2, seed=1).trajectories for m in (flow_default, again))
    np.testing.assert_array_equal(a, b)
    # a bundle made before the flow: no generator in bundle.json, no flow.pt
    meta = json.loads((tmp_path / "b" / "bundle.json").read_text())
    del meta["decoding"]["generator"], meta["decoding"]["noise_scale"], meta["sha256"]  # nor a seal
    (tmp_path / "b" / "bundle.json").write_text(json.dumps(meta))
    (tmp_path / "b" / "flow.pt").unlink()
    old = ModelBundle.load(tmp_path / "b")
    assert old.flow is None and old.decoding.generator == "rnn_mdn"
    assert np.isfinite(generate(old, q, n_samples=1, seed=0).log_likelihood).all()
    with pytest.raises(InputError, match="has no flow"):
        generate(old, q, n_samples=1, generator="flow")
    meta["decoding"]["generator"] = "flow"  # a flow bundle that lost its flow.pt names the file
    (tmp_path / "b" / "bundle.json").write_text(json.dumps(meta))
    with pytest.raises(ModelLoadError, match="flow.pt"):
        ModelBundle.load(tmp_path / "b")
    meta["decoding"]["generator"] = "diffusion"
    (tmp_path / "b" / "bundle.json").write_text(json.dumps(meta))
    with pytest.raises(ModelLoadError, match="decoding.generator 'diffusion'"):
        ModelBundle.load(tmp_path / "b")


def test_flow_requests_are_checked_and_reach_the_pyfunc(made):
    from mlflow.exceptions import MlflowException

    bundle, *_ = made
    q = _query(made)
    with pytest.raises(InputError, match="noise_scale: must be > 0"):
        generate(bundle, q, n_samples=1, generator="flow", noise_scale=0.0)
    with pytest.raises(InputError, match="generator: 'gan' is not one of"):
        generate(bundle, q, n_samples=1, generator="gan")
    df = predict(bundle, input_example(bundle, q), {"n_samples": 2, "seed": 3, "generator": "flow", "noise_scale": 0.5})
    g = generate(bundle, q, n_samples=2, seed=3, generator="flow", noise_scale=0.5)
    np.testing.assert_allclose(np.array(df["waypoints"].tolist()), g.trajectories[:, :, 3:], atol=1e-8)
    assert df["log_likelihood"].isna().all()  # the flow has no likelihood
    model = TrajsynthModel()
    model.bundle = bundle
    with pytest.raises(MlflowException, match="generator"):
        model.predict(None, input_example(bundle, q), {"generator": "gan"})


def test_a_saved_flow_loads_with_weights_only_and_projects_as_its_pca(made, tmp_path):
    import torch

    from trajsynth.inference.flow import LinearProjection, load_flow, save_flow

    bundle, ds, *_ = made
    save_flow(bundle.flow, tmp_path / "flow.pt")
    blob = torch.load(tmp_path / "flow.pt", weights_only=True)
    assert blob["config"]["hidden"] == 16 and blob["sample_steps"] == 2
    loaded = load_flow(tmp_path / "flow.pt")
    assert isinstance(loaded.projection, LinearProjection)
    x = bundle.library.pair_features
    np.testing.assert_allclose(loaded.context(x), bundle.flow.context(x), atol=1e-5)
    a = bundle.flow.generate(x[:2], n_samples=3, noise_scale=1.0, seed=0)
    np.testing.assert_allclose(loaded.generate(x[:2], n_samples=3, noise_scale=1.0, seed=0), a, atol=1e-5)
    (tmp_path / "flow.pt").write_bytes(b"junk")
    with pytest.raises(DamagedStageOutputError, match=r"flow.pt is damaged .*: rerun"):
        load_flow(tmp_path / "flow.pt")


def test_the_png_and_the_html_colour_each_trajectory_alike(made):
    from matplotlib.colors import to_hex

    from trajsynth.generation.views import interactive_figure, trajectory_figure

    bundle, _, cloud, instruction, _ = made
    q = point_cloud_query(cloud, instruction, bundle.grid, bundle.vocabulary)
    g = generate(bundle, q, n_samples=3, seed=0)
    fig = trajectory_figure(g.trajectories, q, "t")
    png = [to_hex(line.get_color()) for line in fig.axes[0].lines]
    traces = interactive_figure(g.trajectories, g.log_likelihood, q, "t").data
    assert len(png) == 3 and len(set(png)) == 3
    assert [t.line.color for t in traces[1:]] == [t.marker.color for t in traces[1:]] == png  # trace 0: the cloud


def test_the_server_warms_up_every_generator_when_it_loads(made, monkeypatch, tmp_path):
    from types import SimpleNamespace

    from trajsynth.generation import pyfunc

    bundle, *_ = made
    bundle.save(tmp_path / "b")
    calls = []
    real_generate = pyfunc.generate
    monkeypatch.setattr(pyfunc, "generate", lambda *a, **k: calls.append(k) or real_generate(*a, **k))
    model = TrajsynthModel()
    model.load_context(SimpleNamespace(artifacts={"bundle": str(tmp_path / "b")}))
    expected = [bundle.decoding.generator] + [g for g in ("flow", "rnn_mdn") if g != bundle.decoding.generator]
    assert [c["generator"] for c in calls] == [g for g in expected if g == "rnn_mdn" or bundle.flow is not None]
    assert all(c["n_samples"] == 1 for c in calls)


def _model(bundle) -> TrajsynthModel:
    model = TrajsynthModel()
    model.bundle = bundle
    return model


OVER_LIMIT = {
    "draws": "n_samples x n_candidates: 3 rows x 20 x 200 = 12000 samples to draw, over the limit of 5000",
    "self": "selection self compares 2 x 1000^2 = 2000000 pairs of samples, over the limit of 500000",
    "points": "request row 1: point_cloud: 50001 points, over the limit of 50000 points per point cloud",
    "rows": "request: 101 rows, over the limit of 100 rows per request",
}


@pytest.mark.parametrize("case", sorted(OVER_LIMIT))
def test_a_request_over_the_size_limits_is_refused_before_any_work(made, monkeypatch, case):
    """Rows, points per cloud and samples x candidates (all rows together) are each capped; a
    request over a cap is a 400 naming it, before any row is read or anything generated."""
    import dataclasses

    from mlflow.exceptions import MlflowException

    from trajsynth.generation import generate as generate_module
    from trajsynth.generation import pyfunc

    bundle, *_ = made
    if case == "self":  # the tiny model's own caps (20 samples, 200 candidates) keep self selection under it
        bundle = dataclasses.replace(bundle, max_samples=100)
    row = input_example(bundle, _query(made)).iloc[0].to_dict()
    work = []
    monkeypatch.setattr(pyfunc, "generate", lambda *a, **k: work.append("generate"))
    monkeypatch.setattr(pyfunc, "cloud_grid", lambda *a, **k: work.append("cloud_grid"))
    monkeypatch.setattr(generate_module, "retrieve", lambda *a, **k: work.append("retrieve"))
    big = {"n_samples": 20, "n_candidates": 200, "selection": "pool"}  # 4000 draws a row: the tiny model's most
    rows, params = {
        "draws": ([row] * 3, big),
        "self": ([row], {"n_samples": 2, "n_candidates": 1000, "selection": "self"}),
        "points": ([row, {**row, "point_cloud": [[0.1, 0.2, 0.3]] * 50_001}], {"n_samples": 1}),
        "rows": ([row] * 101, {"n_samples": 1}),
    }[case]
    with pytest.raises(MlflowException) as e:
        _model(bundle).predict(None, pd.DataFrame(rows), params)
    assert OVER_LIMIT[case] in e.value.message and e.value.get_http_status_code() == 400
    assert work == []


def test_generate_and_the_cli_share_the_served_limits(made):
    """The CLI calls generate and cloud_grid, which apply the served model's caps on samples x
    candidates and on a cloud's points."""
    import dataclasses

    from trajsynth.generation.query import cloud_grid

    bundle, *_ = made
    roomy = dataclasses.replace(bundle, max_samples=100)  # n_candidates up to 1000
    with pytest.raises(InputError, match="100 x 51 = 5100 samples to draw, over the limit of 5000"):
        generate(roomy, _query(made), n_samples=100, decoding=Decoding("t", "pool", "pool", 51))
    with pytest.raises(InputError, match="cloud.csv: 50001 points, over the limit of 50000"):
        cloud_grid(np.zeros((50_001, 3)), bundle.grid, "cloud.csv")


def test_the_most_answers_a_request_may_ask_for_is_what_the_limits_let_through():
    """max_answers (what the model card states) is the edge of check_work: that many pass, one more
    is refused."""
    from trajsynth.generation.generate import check_work, max_answers

    for decoding, most in (
        (Decoding("t", "pool", "pool", 100), 50),  # 50 x 100 = 5000 draws
        (Decoding("t", "nn", "self", 300), 5),  # 5 x 300^2 = 450000 comparisons
        (Decoding("t", "pool", "none", 100), 100),  # one draw per answer: package.max_samples binds
    ):
        assert max_answers(decoding, 100) == most
        check_work(most, decoding)
        if most < 100:
            with pytest.raises(InputError, match="over the limit"):
                check_work(most + 1, decoding)


@pytest.mark.parametrize("generator", ["flow", "rnn_mdn"])
def test_a_request_past_its_time_is_stopped_between_answers(made, monkeypatch, generator):
    """Each answer's pick takes 0.25 s (on a clock the test moves: a busy machine's speed does
    not matter) under a deadline of 2 s: the request of 20 answers is stopped at the first pick
    past the deadline, not run to its end, and the error says where."""
    from trajsynth.generation.generate import Deadline, RequestTimeoutError
    from trajsynth.inference import selection

    bundle, *_ = made
    now = [0.0]
    picks = []
    real_risks = selection.risk_matrix

    def slow_risks(*a, **k):  # one call per pick (the retrieved pool's medoid is one too)
        picks.append(now[0])
        now[0] += 0.25
        return real_risks(*a, **k)

    monkeypatch.setattr(selection, "risk_matrix", slow_risks)
    params = {"n_samples": 20, "selection": "pool", "n_candidates": 4, "generator": generator}
    stopped = r"request row 0: the request ran past its time limit of 2 s \(stopped at the selection of answer \d+ of"
    with pytest.raises(RequestTimeoutError, match=stopped):
        predict(bundle, input_example(bundle, _query(made)), params, Deadline(2.0, clock=lambda: now[0]))
    assert now[0] <= 2.0 + 0.25  # the deadline, and at most the one pick that crossed it
    assert len(picks) < 20


def test_the_served_deadline_is_the_servers_timeout_less_a_margin_and_a_504(made, monkeypatch):
    from mlflow.exceptions import MlflowException

    from trajsynth.generation import pyfunc
    from trajsynth.generation.generate import Deadline

    monkeypatch.delenv("MLFLOW_SCORING_SERVER_REQUEST_TIMEOUT", raising=False)
    assert pyfunc.request_deadline().seconds == 50  # MLflow's default request timeout: 60 s
    monkeypatch.setenv("MLFLOW_SCORING_SERVER_REQUEST_TIMEOUT", "4")
    assert pyfunc.request_deadline().seconds == 2  # a short timeout: half of it
    bundle, *_ = made
    monkeypatch.setattr(pyfunc, "request_deadline", lambda: Deadline(1.0, clock=lambda: 5.0, start=0.0))  # passed
    with pytest.raises(MlflowException, match="ran past its time limit of 1 s") as e:
        _model(bundle).predict(None, input_example(bundle, _query(made)), {"n_samples": 1})
    assert e.value.get_http_status_code() == 504
