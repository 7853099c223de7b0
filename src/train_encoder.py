"""Stage `train_encoder`: the Deep Multimodal Embedding (thesis Chapter 4) with the
loss-augmented hinge on DTW-MT, then the Chance and Nearest Neighbour baselines.

    python src/train_encoder.py [train_encoder.negatives=most_violating] [train_encoder.iterations=5000]
"""

from pathlib import Path

import hydra
from omegaconf import DictConfig

from trajsynth.stage import run_stage


@hydra.main(config_path="../conf", config_name="train_encoder", version_base="1.3")
def main(cfg: DictConfig) -> float:
    with run_stage(cfg, inputs=[cfg.paths.processed], resumable=True, use_torch=True) as (c, run):
        from trajsynth.data.processed import ProcessedDataset
        from trajsynth.io import write_json
        from trajsynth.plots.embedding import plot_curves
        from trajsynth.workflows.encoder import run_train_encoder

        result = run_train_encoder(c, ProcessedDataset.load(c.paths.processed), dtw_path=Path(c.paths.dtw) / "dtw_mt.npz",
                                   model_path=Path(c.paths.models) / "encoder" / "encoder.pt",
                                   checkpoint=run.checkpoints / "encoder.pt", log=run.log_metrics)
        metrics, history = result["metrics"], result["history"]
        write_json(Path(c.paths.metrics) / "encoder.json", {k: v for k, v in metrics.items() if k != "seconds"})
        write_json(Path(c.paths.reports) / "plots" / "encoder_curves.json", history.to_dict(orient="records"))
        figure = plot_curves(history, "step", {"hinge loss": ["train/loss", "test/loss"], "constraints satisfied":
                             ["train/constraints_satisfied", "test/constraints_satisfied"]},
                             Path(c.paths.figures) / "encoder" / "curves.png")
        run.log_metrics({k: v for k, v in metrics.items() if not k.startswith(("train/", "test/"))})
        run.log_artifact(figure)
        print(f"[train_encoder] {metrics['steps']} steps in {metrics['seconds']:.0f}s; nearest neighbour DTW-MT "
              f"{metrics.get('nn/dtw_mt', float('nan')):.2f} vs chance {metrics.get('chance/dtw_mt', float('nan')):.2f}")
    return metrics.get("nn/dtw_mt", float("nan"))


if __name__ == "__main__":
    main()
