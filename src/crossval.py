"""Stage `crossval`: the cross-validated evaluation, one Hydra job per grouped fold (joblib
launcher, one job per core; each job an MLflow child run of the sweep's parent). A job trains
the encoder and the decoders on its fold's training pairs, makes every choice on its
validation pairs and scores every method and baseline on its test pairs under the fair and
the thesis protocol, into <paths.reports>/crossval/fold_<k>/.

    python src/crossval.py experiment=real_data          # all folds (conf/hparams_search/crossval.yaml)
    python src/crossval.py evaluate.fold=2 hparams_search=null hydra.mode=RUN   # one fold alone
"""

import logging

import hydra
from omegaconf import DictConfig

from trajsynth.config.command_line import check_command_line
from trajsynth.stage import run_stage, skips_finished_jobs

log = logging.getLogger(__name__)
# The sweep objective, minimised: the fold's chosen generator on its validation pairs (never a test score).
OBJECTIVE = "val/generator_chosen/dtw_mt_expert"


@hydra.main(config_path="../conf", config_name="crossval", version_base="1.3")
@skips_finished_jobs  # a resubmitted sweep runs only the jobs it lacks
def main(cfg: DictConfig) -> float | None:
    with run_stage(cfg, objective=OBJECTIVE, inputs=[cfg.paths.processed, cfg.paths.dtw], use_torch=True) as (c, run):
        # lazy: the library loads torch, pandas and MLflow; a config mistake is refused before they load
        from trajsynth.workflows.crossval import run_crossval

        metrics = run_crossval(c, run)
        log.info(
            f"[crossval] fold {c.evaluate.fold}: "
            + ", ".join(
                f"{m} {metrics.get(f'fair/{m}/dtw_mt', float('nan')):.2f}"
                for m in (
                    "stand_still",
                    "dme_nn",
                    "raw_feature_nn",
                    "raw_pool_mbr",
                    *(f"rnn_mdn_{v}" for v in c.evaluate.models),
                )
            )
        )
    return run.objective(metrics)


if __name__ == "__main__":
    check_command_line("crossval")  # a config mistake: one error line, exit 2, before Hydra starts
    main()
