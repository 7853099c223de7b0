"""Stage `ablations`: the thesis's ablations (loss weights, dropout, mixture counts, context
variants) as one Hydra sweep, one MLflow child run per job under a parent run; the table of
all jobs goes to reports/ablations.csv, validation scores (val/, where the winner is chosen)
beside the test scores (test/). Each call of main() is one job of the sweep.

    python src/ablations.py                  # the sweep of conf/hparams_search/ablations.yaml
    python src/ablations.py seed=0,1,2       # every ablation with three seeds
"""

import logging

import hydra
from omegaconf import DictConfig

from trajsynth.config.command_line import check_command_line
from trajsynth.stage import run_stage, skips_finished_jobs

log = logging.getLogger(__name__)
# The sweep objective, minimised: each ablation's decoders on the validation pairs (never a test score).
OBJECTIVE = "val/dtw_mt_from_nn"


@hydra.main(config_path="../conf", config_name="ablations", version_base="1.3")
@skips_finished_jobs  # a resubmitted sweep runs only the jobs it lacks
def main(cfg: DictConfig) -> float | None:
    with run_stage(
        cfg, objective=OBJECTIVE, inputs=[cfg.paths.processed, cfg.paths.contexts], resumable=True, use_torch=True
    ) as (c, run):
        # lazy: the library loads torch, pandas and MLflow; a config mistake is refused before they load
        from trajsynth.workflows.ablations import run_ablations

        metrics = run_ablations(c, run)
        log.info(
            f"[ablations] {c.ablation}: validation DTW-MT {metrics.get('val/dtw_mt_from_nn', float('nan')):.2f} "
            f"(test {metrics.get('test/dtw_mt_from_nn', float('nan')):.2f})"
        )
    # a sweeper optimises the validation score, never the test one
    return run.objective(metrics)


if __name__ == "__main__":
    check_command_line("ablations")  # a config mistake: one error line, exit 2, before Hydra starts
    main()
