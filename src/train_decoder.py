"""Stage `train_decoder`: the RNN-MDN of thesis Chapter 3, one model per context variant
(Table 5-3), then the synthesis evaluation (Tables 5-1 to 5-5) and its figures.

    python src/train_decoder.py                      # defaults from params.yaml
    python src/train_decoder.py -m dropout=0,0.2     # a sweep: one MLflow child run per job
"""

import logging

import hydra
from omegaconf import DictConfig

from trajsynth.config.command_line import check_command_line
from trajsynth.stage import run_stage, skips_finished_jobs

log = logging.getLogger(__name__)
# The sweep objective, minimised: the main variant's validation loss at its kept epoch (never a test score).
OBJECTIVE = "val/loss"


@hydra.main(config_path="../conf", config_name="train_decoder", version_base="1.3")
@skips_finished_jobs  # a resubmitted sweep runs only the jobs it lacks
def main(cfg: DictConfig) -> float | None:
    with run_stage(
        cfg, objective=OBJECTIVE, inputs=[cfg.paths.processed, cfg.paths.contexts], resumable=True, use_torch=True
    ) as (c, run):
        # lazy: the library loads torch, pandas and MLflow; a config mistake is refused before they load
        from trajsynth.workflows.decoder import run_train_decoder

        metrics = run_train_decoder(c, run)
        log.info(
            f"[train_decoder] {c.context}: test DTW-MT {metrics.get('test/dtw_mt', float('nan')):.2f}, "
            f"accuracy {metrics.get('test/accuracy', float('nan')):.3f}"
        )
    return run.objective(metrics)


if __name__ == "__main__":
    check_command_line("train_decoder")  # a config mistake: one error line, exit 2, before Hydra starts
    main()
