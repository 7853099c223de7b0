"""The `integration` marker (pyproject.toml): `python -m pytest -m "not integration"` is the unit
layer, in seconds. tests/conftest.py marks the tests of the tiny project's fixtures and fails a test
not marked integration that starts a stage script, dvc, a server, a notebook kernel or Chromium."""

from __future__ import annotations

import subprocess
import sys

import pytest

from .conftest import INTEGRATION_FIXTURES
from .helpers.markers import integration_command
from .helpers.project import VENV_BIN


@pytest.mark.parametrize(
    "args, shell, found",
    [
        ([sys.executable, "src/train_encoder.py", "paths.root=/tmp/x"], False, "the script src/train_encoder.py"),
        (["python", "-u", "src/generate.py"], False, "the script src/generate.py"),
        ([VENV_BIN / "dvc", "repro"], False, "dvc"),
        ("dvc", False, "dvc"),
        ([sys.executable, "-m", "dvc", "status"], False, "python -m dvc"),
        ([str(VENV_BIN / "mlflow"), "models", "serve", "-m", "models:/trajsynth/1"], False, "mlflow"),
        ([sys.executable, "-m", "mlflow", "server"], False, "python -m mlflow"),
        ([sys.executable, "-m", "ipykernel_launcher", "-f", "k.json"], False, "python -m ipykernel_launcher"),
        (["/usr/bin/chromedriver", "--port=4444"], False, "chromedriver"),
        ("cd x && dvc exp show --md | cut -c1-200", True, "dvc"),
        (["bash", "-c", "python src/report.py"], False, "the script src/report.py"),
        (["git", "rev-parse", "HEAD"], False, None),
        ([VENV_BIN / "ruff", "check", "."], False, None),
        ([sys.executable, "-c", "pass"], False, None),
        ("git status | head", True, None),
    ],
)
def test_the_rule_names_what_makes_an_integration_test(args, shell, found):
    assert integration_command(args, shell=shell) == found


def test_an_unmarked_test_that_starts_dvc_or_a_stage_script_fails():
    """This test is not marked: conftest's guard is on, and refuses before anything starts."""
    with pytest.raises(
        pytest.fail.Exception, match="test_markers.py::.* starts dvc in a new process: mark it integration"
    ):
        subprocess.run([str(VENV_BIN / "dvc"), "--version"], capture_output=True)
    with pytest.raises(pytest.fail.Exception, match="starts the script src/download.py"):
        subprocess.Popen([sys.executable, "src/download.py", "--help"])
    with pytest.raises(pytest.fail.Exception, match="starts dvc"):
        subprocess.run("dvc status | head", shell=True)
    assert subprocess.run(["git", "--version"], capture_output=True).returncode == 0  # tools: allowed


@pytest.mark.integration
def test_a_marked_test_may_start_them(tmp_path):
    (tmp_path / "stage.py").write_text("print('ran')\n")
    proc = subprocess.run([sys.executable, str(tmp_path / "stage.py")], capture_output=True, text=True, timeout=60)
    assert proc.stdout == "ran\n"


def test_every_collected_test_of_a_tiny_project_fixture_is_marked(request):
    """Through any other fixture too (`prepared` needs `prepared_project`): fixturenames is the closure."""
    for item in request.session.items:
        if INTEGRATION_FIXTURES & set(getattr(item, "fixturenames", ())):
            assert item.get_closest_marker("integration"), item.nodeid
