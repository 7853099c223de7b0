"""Stage `train_encoder`: the Deep Multimodal Embedding (thesis Chapter 4) with the
loss-augmented hinge on DTW-MT, then the Chance and Nearest Neighbour baselines.

    python src/train_encoder.py [train_encoder.negatives=most_violating] [train_encoder.iterations=5000]
"""

import logging

import hydra
from omegaconf import DictConfig

from trajsynth.config.command_line import check_command_line
from trajsynth.stage import run_stage, skips_finished_jobs

log = logging.getLogger(__name__)
# The sweep objective: none, as its held-out pairs are the test pairs (crossval's encoders choose on validation pairs).
OBJECTIVE = None


@hydra.main(config_path="../conf", config_name="train_encoder", version_base="1.3")
@skips_finished_jobs  # a resubmitted sweep runs only the jobs it lacks
def main(cfg: DictConfig) -> float | None:
    with run_stage(cfg, objective=OBJECTIVE, inputs=[cfg.paths.processed], resumable=True, use_torch=True) as (c, run):
        # lazy: the library loads torch, pandas and MLflow; a config mistake is refused before they load
        from trajsynth.workflows.encoder import run_train_encoder

        metrics = run_train_encoder(c, run)
        log.info(
            f"[train_encoder] {metrics['steps']} steps in {metrics['seconds']:.0f}s; nearest neighbour DTW-MT "
            f"{metrics.get('nn/dtw_mt', float('nan')):.2f} vs chance {metrics.get('chance/dtw_mt', float('nan')):.2f}"
        )
    return run.objective(metrics)


if __name__ == "__main__":
    check_command_line("train_encoder")  # a config mistake: one error line, exit 2, before Hydra starts
    main()
