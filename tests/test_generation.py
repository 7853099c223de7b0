"""The model people use, from the tiny pipeline's own run (`dvc repro`, stage package): the
registry version, `trajsynth-generate` end to end with the raw reader's round trip, each bad
input's one line and exit status 2, the MLflow model equal to the CLI, the real server, and the
pages (the interactive view, reports/report.html) in headless Chromium."""

from __future__ import annotations

import json
import shutil
import sys
import time
from pathlib import Path

import matplotlib.image
import numpy as np
import pandas as pd
import pytest

from trajsynth.data.raw_reader import parse_demonstration, read_point_cloud

from .helpers.browser import chromium, coloured_share, open_page, screenshot
from .helpers.project import VENV_BIN, run_in

INSTRUCTION_EXTRA = " zzqx"  # a word no vocabulary has: the CLI must warn and go on


def store(root) -> str:
    return f"sqlite:///{root}/mlflow.db"


def test_pair(root) -> tuple[str, str]:
    pairs = pd.read_parquet(root / "data" / "processed" / "pairs.parquet")
    plain = ~pairs["instruction"].str.contains("['\"]")  # quotes would need escaping in a Hydra override
    p = pairs[(pairs["split"] == "test") & plain].iloc[0]
    return str(root / "data" / "raw" / p.object_id / f"pointcloud_{p.object_id}_{p.part_id}"), p.instruction


test_pair.__test__ = False  # a helper, not a test


def generate_cli(root, *overrides, script: bool = False, check: bool = True):
    cmd = [str(VENV_BIN / "trajsynth-generate")] if script else ["python", "src/generate.py"]
    return run_in(root, *cmd, f"paths.root={root}", f"tracking.uri={store(root)}", *overrides, check=check, timeout=300)


@pytest.fixture(scope="module")
def generated(tiny_pipeline):
    cloud, instruction = test_pair(tiny_pipeline)
    proc = generate_cli(
        tiny_pipeline,
        f"generate.point_cloud={cloud}",
        f"generate.instruction='{instruction}{INSTRUCTION_EXTRA}'",
        "generate.n_samples=3",
        "seed=7",
        "threads=1",
        "generate.out=generated",
        script=True,
    )
    return tiny_pipeline / "generated", proc, cloud, instruction


def test_package_registered_a_version_with_its_card(tiny_pipeline, tmp_path):
    import mlflow

    reg = json.loads((tiny_pipeline / "reports" / "registered_model.json").read_text())
    client = mlflow.MlflowClient(store(tiny_pipeline), store(tiny_pipeline))
    version = client.get_model_version("trajsynth", reg["version"])
    assert version.tags["data_source"] == "synthetic" and version.run_id == reg["run_id"]
    assert client.get_registered_model("trajsynth").tags["project"] == "trajsynth"
    card = (tiny_pipeline / "reports" / "model_card.md").read_text()
    assert card == (tiny_pipeline / "models" / "bundle" / "MODEL_CARD.md").read_text()
    for text in ("## Limits", "collision", "stand_still", "nn_replay", "95% interval"):
        assert text in card
    mlflow.set_tracking_uri(store(tiny_pipeline))
    mlflow.set_registry_uri(store(tiny_pipeline))
    model_dir = Path(mlflow.artifacts.download_artifacts(reg["model_uri"], dst_path=str(tmp_path)))
    assert (model_dir / "artifacts" / "MODEL_CARD.md").read_text() == card
    assert (model_dir / "MLmodel").exists() and (model_dir / "serving_input_example.json").exists()


def test_generate_writes_every_output_and_reads_back(generated):
    out, proc, _, _ = generated
    assert (
        f"warning: instruction: words not in the model's vocabulary, ignored: {INSTRUCTION_EXTRA.strip()}"
        in proc.stderr
    )
    doc = json.loads((out / "trajectories.json").read_text())
    assert len(doc["trajectories"]) == 3 and doc["seed"] == 7
    assert doc["generator"] == "flow" and doc["noise_scale"] == 0.5  # the deployed default (params.yaml package)
    for i, t in enumerate(doc["trajectories"]):
        back = parse_demonstration(out / f"trajectory_{i}")
        np.testing.assert_allclose(back[:, 3:], np.array(t["waypoints"]), atol=1e-8)
        assert [["open", "close", "hold"][k] for k in back[:, :3].argmax(1)] == t["gripper"]
        assert t["log_likelihood"] is None  # the flow has none
    assert (out / "trajectories.png").stat().st_size > 10_000
    assert "plotly" in (out / "trajectories.html").read_text()[:20000].lower()


def test_the_mlflow_model_gives_the_cli_trajectories(tiny_pipeline, generated, one_thread):
    """Same seed, same thread count (float sums depend on it), same trajectories to the last digit."""
    import mlflow

    out, _, cloud, instruction = generated
    reg = json.loads((tiny_pipeline / "reports" / "registered_model.json").read_text())
    mlflow.set_tracking_uri(store(tiny_pipeline))
    mlflow.set_registry_uri(store(tiny_pipeline))
    model = mlflow.pyfunc.load_model(reg["model_uri"])
    request = pd.DataFrame(
        [{"point_cloud": read_point_cloud(cloud)[:, :3].tolist(), "instruction": instruction + INSTRUCTION_EXTRA}]
    )
    answer = model.predict(request, params={"n_samples": 3, "seed": 7})
    cli = json.loads((out / "trajectories.json").read_text())["trajectories"]
    assert answer.to_dict(orient="records") == cli


BAD_INPUT = {
    "missing": "no_such_cloud.csv",
    "empty": "empty.csv: no points",
    "nan": "nan.csv:2: non-finite number",
    "unknown_words": "no word is in the model's vocabulary",
    "too_many": "n_samples: 101 is outside 1..100",
    "bad_model": "decoder.pt: does not load",
    "no_model": "neither a model bundle nor an MLflow model",
}


def bad_input_overrides(root, tmp_path, case) -> list[str]:
    """The CLI's overrides for one kind of bad input (the files it names are written here)."""
    cloud, instruction = test_pair(root)
    (tmp_path / "empty.csv").write_text("")
    (tmp_path / "nan.csv").write_text("0.1,0.2,0.3\n0.1,nan,0.3\n")
    shutil.copytree(root / "models" / "bundle", tmp_path / "bundle")
    (tmp_path / "bundle" / "decoder.pt").write_bytes(b"\x80\x02 truncated")
    args = {
        "missing": [f"generate.point_cloud={tmp_path / 'no_such_cloud.csv'}"],
        "empty": [f"generate.point_cloud={tmp_path / 'empty.csv'}"],
        "nan": [f"generate.point_cloud={tmp_path / 'nan.csv'}"],
        "unknown_words": ["generate.instruction='zzqx wibble'"],
        "too_many": ["generate.n_samples=101"],
        "bad_model": [f"generate.model={tmp_path / 'bundle'}"],
        "no_model": [f"generate.model={tmp_path}"],
    }[case]
    base = [f"generate.point_cloud={cloud}", f"generate.instruction='{instruction}'", f"generate.out={tmp_path / 'o'}"]
    return [f"paths.root={root}", f"tracking.uri={store(root)}", "threads=1", *base, *args]


def assert_one_line_refusal(status, stderr, message, out: Path):
    lines = [x for x in stderr.splitlines() if x.strip()]
    assert status == 2, stderr[-2000:]
    assert len(lines) == 1 and lines[0].startswith("error: ") and message in lines[0], lines
    assert not out.exists()  # nothing half-written


@pytest.mark.parametrize("case", sorted(BAD_INPUT))
def test_bad_input_is_one_line_and_exit_status_2(tiny_pipeline, tmp_path, monkeypatch, capfd, case):
    """Every kind of bad input, through the CLI's own entry point in this process (a new process per
    case would spend its seconds importing torch; the next test runs one as a user does)."""
    from trajsynth.generation import cli

    monkeypatch.setattr(sys, "argv", ["generate.py", *bad_input_overrides(tiny_pipeline, tmp_path, case)])
    capfd.readouterr()
    with pytest.raises(SystemExit) as exit_:
        cli.main()
    assert_one_line_refusal(exit_.value.code, capfd.readouterr().err, BAD_INPUT[case], tmp_path / "o")


def test_bad_input_in_a_new_process_is_one_line_and_exit_status_2(tiny_pipeline, tmp_path):
    """As a user runs it: the process's whole stderr (no import-time warning, no traceback) is the one line."""
    overrides = bad_input_overrides(tiny_pipeline, tmp_path, "bad_model")
    proc = run_in(tiny_pipeline, "python", "src/generate.py", *overrides, check=False, timeout=300)
    assert_one_line_refusal(proc.returncode, proc.stderr, BAD_INPUT["bad_model"], tmp_path / "o")


def test_generate_reads_a_runs_uri(tiny_pipeline, tmp_path):
    cloud, instruction = test_pair(tiny_pipeline)
    reg = json.loads((tiny_pipeline / "reports" / "registered_model.json").read_text())
    generate_cli(
        tiny_pipeline,
        f"generate.model={reg['run_uri']}",
        f"generate.point_cloud={cloud}",
        f"generate.instruction='{instruction}'",
        "generate.n_samples=1",
        "generate.figures=false",
        "generate.generator=rnn_mdn",  # the thesis decoder, bundled beside the flow
        f"generate.out={tmp_path / 'o'}",
    )
    assert sorted(p.name for p in (tmp_path / "o").iterdir()) == ["trajectories.json", "trajectory_0"]
    doc = json.loads((tmp_path / "o" / "trajectories.json").read_text())
    assert doc["generator"] == "rnn_mdn" and doc["decoding"]["start"] == "pool"
    assert np.isfinite(doc["trajectories"][0]["log_likelihood"])


def test_the_served_model_answers_and_refuses_with_4xx(tiny_pipeline, generated, tmp_path):
    import requests

    from trajsynth.generation.serving import served

    _, _, cloud, instruction = generated
    reg = json.loads((tiny_pipeline / "reports" / "registered_model.json").read_text())
    points = read_point_cloud(cloud)[:, :3].tolist()
    log = tmp_path / "logs" / "serve.log"  # a folder that does not exist yet: served() makes it
    with served(reg["model_uri"], store(tiny_pipeline), log=log) as url:
        ok = requests.post(
            f"{url}/invocations",
            timeout=300,
            json={
                "dataframe_records": [{"point_cloud": points, "instruction": instruction}],
                "params": {"n_samples": 2},
            },
        )
        assert ok.status_code == 200, ok.text[:500]
        predictions = ok.json()["predictions"]
        assert [p["sample"] for p in predictions] == [0, 1] and len(predictions[0]["waypoints"]) == 25
        assert predictions[0]["log_likelihood"] is None  # the deployed flow has none: JSON null, not NaN
        bad = {
            "no instruction": {"dataframe_records": [{"point_cloud": points}]},
            "too many": {
                "dataframe_records": [{"point_cloud": points, "instruction": instruction}],
                "params": {"n_samples": 1000},
            },
            "wrong type": {"dataframe_records": [{"point_cloud": "abc", "instruction": instruction}]},
            "ragged cloud": {
                "dataframe_records": [{"point_cloud": [[0.0, 0.1, 0.2], [0.3, 0.4]], "instruction": instruction}]
            },
            "NaN cloud": {"dataframe_records": [{"point_cloud": [[0.0, 0.1, None]], "instruction": instruction}]},
            "empty cloud": {"dataframe_records": [{"point_cloud": [], "instruction": instruction}]},
            "unknown generator": {
                "dataframe_records": [{"point_cloud": points, "instruction": instruction}],
                "params": {"generator": "gan"},
            },
        }
        for name, body in bad.items():
            r = requests.post(f"{url}/invocations", json=body, timeout=60)
            assert 400 <= r.status_code < 500, (name, r.status_code, r.text[:300])
            assert "Traceback" not in r.text and r.json()["message"], name
        r = requests.post(f"{url}/invocations", data="{not json", headers={"Content-Type": "application/json"})
        assert r.status_code == 400
        began = time.monotonic()  # 100 x 1000 draws and picks would run past the server's timeout
        r = requests.post(
            f"{url}/invocations",
            json={
                "dataframe_records": [{"point_cloud": points, "instruction": instruction}],
                "params": {"n_samples": 100, "n_candidates": 1000},
            },
            timeout=60,
        )
        assert r.status_code == 400 and "over the limit of 5000 per request" in r.json()["message"], r.text[:300]
        assert time.monotonic() - began < 10  # refused before any work is done
    assert "Application startup complete" in log.read_text()  # the server's own log, in the folder served() made


def test_pages_render_in_headless_chromium(tiny_pipeline, generated, tmp_path):
    out = generated[0]
    with chromium() as driver:
        errors = open_page(driver, out / "trajectories.html")
        assert errors == []
        traces = driver.execute_script("return document.getElementById('trajectories').data.length")
        assert traces == 1 + 3  # the cloud and each trajectory, each toggled from the legend
        assert driver.execute_script("return document.querySelectorAll('.legendtoggle').length") == traces
        assert coloured_share(screenshot(driver, tmp_path / "view.png")) > 0.002  # the lines were drawn
        errors = open_page(driver, tiny_pipeline / "reports" / "report.html")
        assert errors == []
        images = driver.execute_script("return Array.from(document.images).map(i => [i.complete, i.naturalWidth])")
        assert images and all(done and width > 0 for done, width in images)
        text = driver.find_element("tag name", "body").text
        assert "Table 5-3" in text
        assert "### " not in text and "**" not in text  # the Markdown is rendered, not shown as syntax
        assert screenshot(driver, tmp_path / "report.png").std() > 0.02  # text on the page, not a blank one
        figure = driver.find_element("tag name", "img")
        driver.execute_script("arguments[0].scrollIntoView()", figure)
        figure.screenshot(str(tmp_path / "figure.png"))
        assert coloured_share(matplotlib.image.imread(str(tmp_path / "figure.png"))[..., :3]) > 0.001


def test_bad_input_is_refused_before_the_model_loads(tmp_path, monkeypatch, capfd):
    """A malformed point cloud is named even when the model does not exist: the input is read first."""
    from trajsynth.generation import cli

    (tmp_path / "header.csv").write_text("x,y,z\n0.1,0.2,0.3\n")
    args = [f"paths.root={tmp_path}", f"generate.point_cloud={tmp_path / 'header.csv'}", "generate.instruction='push'"]
    monkeypatch.setattr(sys, "argv", ["generate.py", *args, f"generate.model={tmp_path / 'no_model'}"])
    with pytest.raises(SystemExit) as exit_:
        cli.main()
    assert_one_line_refusal(exit_.value.code, capfd.readouterr().err, "header.csv:1: not a number", tmp_path / "o")


def test_the_console_names_every_file_and_the_hint_names_the_pipeline(tmp_path):
    from trajsynth.generation.cli import rebuild_command, written

    names = ["trajectories.json"] + [f"trajectory_{i}" for i in range(5)] + ["trajectories.png", "trajectories.html"]
    line = written({n: tmp_path / n for n in names})
    assert line == "trajectory_0 .. trajectory_4 (raw format), trajectories.json, trajectories.png, trajectories.html"
    assert (
        written({n: tmp_path / n for n in ["trajectories.json", "trajectory_0"]}) == "trajectory_0, trajectories.json"
    )
    assert rebuild_command(str(tmp_path / "models" / "real" / "bundle"), str(tmp_path)) == (
        "dvc repro pipelines/real/dvc.yaml"
    )
    assert rebuild_command(str(tmp_path / "models" / "bundle"), str(tmp_path)) == "dvc repro"
