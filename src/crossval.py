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

from trajsynth.stage import run_stage

log = logging.getLogger(__name__)


@hydra.main(config_path="../conf", config_name="crossval", version_base="1.3")
def main(cfg: DictConfig) -> float:
    with run_stage(cfg, inputs=[cfg.paths.processed, cfg.paths.dtw], use_torch=True) as (c, run):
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
    return metrics.get(f"fair/rnn_mdn_{c.evaluate.models[-1]}/dtw_mt", float("nan"))


if __name__ == "__main__":
    main()
