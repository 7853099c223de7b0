"""Stage `crossval`: the cross-validated evaluation, one Hydra job per grouped fold (joblib
launcher, one job per core; each job an MLflow child run of the sweep's parent). A job trains
the encoder and the decoders on its fold's training pairs, makes every choice on its
validation pairs and scores every method and baseline on its test pairs under the fair and
the thesis protocol, into <paths.reports>/crossval/fold_<k>/.

    python src/crossval.py experiment=real_data          # all folds (conf/hparams_search/crossval.yaml)
    python src/crossval.py evaluate.fold=2 hparams_search=null hydra.mode=RUN   # one fold alone
"""

from pathlib import Path

import hydra
from omegaconf import DictConfig

from trajsynth.stage import run_stage


@hydra.main(config_path="../conf", config_name="crossval", version_base="1.3")
def main(cfg: DictConfig) -> float:
    with run_stage(cfg, inputs=[cfg.paths.processed, cfg.paths.dtw], use_torch=True) as (c, run):
        from trajsynth.data.processed import ProcessedDataset
        from trajsynth.workflows.crossval import run_crossval_fold
        from trajsynth.workflows.encoder import dtw_matrix

        ds = ProcessedDataset.load(c.paths.processed)
        dtw15 = dtw_matrix(ds.traj15, Path(c.paths.dtw) / "dtw_mt.npz", write=False)
        out = Path(c.paths.reports) / "crossval"
        result = run_crossval_fold(c, ds, dtw15, out, log=run.log_metrics)
        fair = result.scores.query("protocol == 'fair'").groupby(["method", "metric"])["value"].mean()
        metrics = {f"fair/{m}/{k}": float(v) for (m, k), v in fair.items()}
        run.log_metrics(metrics)
        run.log_artifact(out / f"fold_{c.evaluate.fold}")
        main_model = f"fair/rnn_mdn_{c.evaluate.models[-1]}/dtw_mt"
        print(f"[crossval] fold {c.evaluate.fold}: " + ", ".join(
            f"{m} {fair.get((m, 'dtw_mt'), float('nan')):.2f}" for m in ("stand_still", "dme_nn", "raw_feature_nn", "raw_pool_mbr", *(
                f"rnn_mdn_{v}" for v in c.evaluate.models))))
    return metrics.get(main_model, float("nan"))


if __name__ == "__main__":
    main()
