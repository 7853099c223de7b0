"""Stage `package`: the trained flow (the default generator, package.generator), DME and RNN-MDN
with everything generation needs (vocabulary, grid settings, normalisation statistics, the
training library retrieval reads, the resolved config) as one bundle (models/bundle,
trajsynth.generation.bundle), its model card, the deployed model's figure, and an
``mlflow.pyfunc`` model logged to this run and registered as ``trajsynth`` (a new version per run,
tagged with the data source). Writes reports/model_card.md and reports/registered_model.json.
"""

import logging
from pathlib import Path

import hydra
from omegaconf import DictConfig

from trajsynth.config.command_line import check_command_line
from trajsynth.stage import run_stage

log = logging.getLogger(__name__)
# The sweep objective: none, nothing here is tuned.
OBJECTIVE = None


@hydra.main(config_path="../conf", config_name="package", version_base="1.3")
def main(cfg: DictConfig) -> float | None:
    models = Path(cfg.paths.models)
    inputs = [cfg.paths.processed, models / "encoder", models / "decoder", models / "flow"]
    with run_stage(cfg, objective=OBJECTIVE, inputs=inputs, use_torch=True) as (
        c,
        run,
    ):
        # lazy: the library loads torch, pandas and MLflow; a config mistake is refused before they load
        from trajsynth.workflows.package import run_package

        registered = run_package(c, run)
        log.info(f"[package] {c.paths.bundle}; registered {registered['model_uri']} (run {run.run_id})")
    return run.objective(registered)


if __name__ == "__main__":
    check_command_line("package")  # a config mistake: one error line, exit 2, before Hydra starts
    main()
