"""Stage `train_encoder`: the Deep Multimodal Embedding (thesis Chapter 4) with the
loss-augmented hinge on DTW-MT, then the Chance and Nearest Neighbour baselines.

    python src/train_encoder.py [train_encoder.negatives=most_violating] [train_encoder.iterations=5000]
"""

import logging

import hydra
from omegaconf import DictConfig

from trajsynth.stage import run_stage

log = logging.getLogger(__name__)


@hydra.main(config_path="../conf", config_name="train_encoder", version_base="1.3")
def main(cfg: DictConfig) -> float:
    with run_stage(cfg, inputs=[cfg.paths.processed], resumable=True, use_torch=True) as (c, run):
        from trajsynth.workflows.encoder import run_train_encoder

        metrics = run_train_encoder(c, run)
        log.info(
            f"[train_encoder] {metrics['steps']} steps in {metrics['seconds']:.0f}s; nearest neighbour DTW-MT "
            f"{metrics.get('nn/dtw_mt', float('nan')):.2f} vs chance {metrics.get('chance/dtw_mt', float('nan')):.2f}"
        )
    return metrics.get("nn/dtw_mt", float("nan"))


if __name__ == "__main__":
    main()
