"""Stage `train_flow`: the whole-trajectory flow generator (trajsynth.models.flow) that `package`
deploys, trained once on the pipeline's training split with the recipe the cross-validation
scores (evaluate.flow). Writes models/flow/flow.pt.

    python src/train_flow.py
    python src/train_flow.py evaluate.flow.iterations=6000
"""

import logging

import hydra
from omegaconf import DictConfig

from trajsynth.stage import run_stage

log = logging.getLogger(__name__)


@hydra.main(config_path="../conf", config_name="train_flow", version_base="1.3")
def main(cfg: DictConfig) -> float:
    with run_stage(cfg, inputs=[cfg.paths.processed], use_torch=True) as (c, run):
        from trajsynth.workflows.flow import run_train_flow

        metrics = run_train_flow(c, run)
        loss = metrics.get("train/loss", float("nan"))
        log.info(f"[train_flow] {c.paths.models}/flow/flow.pt; last training loss {loss:.4f}")
    return metrics.get("train/loss", float("nan"))


if __name__ == "__main__":
    main()
