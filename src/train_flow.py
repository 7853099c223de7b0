"""Stage `train_flow`: the whole-trajectory flow generator (trajsynth.models.flow) that `package`
deploys, trained once on the pipeline's training split with the recipe the cross-validation
scores (evaluate.flow). Writes models/flow/flow.pt.

    python src/train_flow.py
    python src/train_flow.py evaluate.flow.iterations=6000
"""

import logging

import hydra
from omegaconf import DictConfig

from trajsynth.config.command_line import check_command_line
from trajsynth.stage import run_stage, skips_finished_jobs

log = logging.getLogger(__name__)
# The sweep objective: none, as it has no validation split (crossval's flows choose on validation pairs).
OBJECTIVE = None


@hydra.main(config_path="../conf", config_name="train_flow", version_base="1.3")
@skips_finished_jobs  # a resubmitted sweep runs only the jobs it lacks
def main(cfg: DictConfig) -> float | None:
    with run_stage(cfg, objective=OBJECTIVE, inputs=[cfg.paths.processed], use_torch=True) as (c, run):
        # lazy: the library loads torch, pandas and MLflow; a config mistake is refused before they load
        from trajsynth.workflows.flow import run_train_flow

        metrics = run_train_flow(c, run)
        loss = metrics.get("train/loss", float("nan"))
        log.info(f"[train_flow] {c.paths.models}/flow/flow.pt; last training loss {loss:.4f}")
    return run.objective(metrics)


if __name__ == "__main__":
    check_command_line("train_flow")  # a config mistake: one error line, exit 2, before Hydra starts
    main()
