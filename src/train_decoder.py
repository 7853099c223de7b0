"""Stage `train_decoder`: the RNN-MDN of thesis Chapter 3, one model per context variant
(Table 5-3), then the synthesis evaluation (Tables 5-1 to 5-5) and its figures.

    python src/train_decoder.py                      # defaults from params.yaml
    python src/train_decoder.py -m dropout=0,0.2     # a sweep: one MLflow child run per job
"""


import hydra
from omegaconf import DictConfig

from trajsynth.stage import output_dirs, run_stage


@hydra.main(config_path="../conf", config_name="train_decoder", version_base="1.3")
def main(cfg: DictConfig) -> float:
    with run_stage(cfg, inputs=[cfg.paths.processed, cfg.paths.contexts], resumable=True, use_torch=True) as (c, run):
        from trajsynth.data.contexts import Contexts
        from trajsynth.data.processed import ProcessedDataset
        from trajsynth.workflows.decoder import run as train_and_evaluate

        models, reports = output_dirs(c)
        result = train_and_evaluate(c, ProcessedDataset.load(c.paths.processed), Contexts.load(c.paths.contexts),
                                    models_dir=models / "decoder", checkpoints=run.checkpoints, reports=reports,
                                    log=run.logger())
        run.log_metrics(result["metrics"])
        from trajsynth.io import write_json
        from trajsynth.tracking.history import metric_history

        keys = [f"{c.context}/{k}" for k in ("train/loss", "test/loss", "train/nll_trans", "train/nll_rot",
                                             "train/nll_gripper", "train/dtw_mt_tf", "test/dtw_mt_tf")]
        curves = metric_history(run.run.client, run.run_id, keys).rename(columns=lambda k: k.split("/", 1)[-1])
        write_json(reports / "plots" / "decoder_curves.json", curves.to_dict(orient="records"))
        for path in [*result["figures"].values(), *(reports / "tables" / "decoder").glob("*.csv"),
                     reports / "metrics" / "decoder.json"]:
            run.log_artifact(path)
    return result["metrics"].get("test/dtw_mt", float("nan"))


if __name__ == "__main__":
    main()
