"""Stage `package`: the trained DME and RNN-MDN with everything generation needs (vocabulary,
grid settings, normalisation statistics, the training library retrieval reads, the resolved
config) as one bundle (models/bundle, trajsynth.generation.bundle), its model card, and an
``mlflow.pyfunc`` model logged to this run and registered as ``trajsynth`` (a new version per run,
tagged with the data source). Writes reports/model_card.md and reports/registered_model.json.
"""

from pathlib import Path

import hydra
from omegaconf import DictConfig, OmegaConf

from trajsynth.stage import git_commit, run_stage


@hydra.main(config_path="../conf", config_name="package", version_base="1.3")
def main(cfg: DictConfig) -> float:
    models = Path(cfg.paths.models)
    with run_stage(cfg, inputs=[cfg.paths.processed, models / "encoder", models / "decoder"], use_torch=True) as (c, run):
        from trajsynth.data.processed import ProcessedDataset
        from trajsynth.generation.card import model_card
        from trajsynth.generation.pyfunc import input_example
        from trajsynth.io import write_text
        from trajsynth.workflows import package as pk

        ds = ProcessedDataset.load(c.paths.processed)
        bundle = pk.build_bundle(c, ds, models=models, data_hash=run.data_hash,
                                 config_yaml=OmegaConf.to_yaml(cfg, resolve=True))
        reports = Path(c.paths.reports)
        scores, scores_from, row = pk.card_scores(reports, c.package.variant, pk.decoding_name(c))
        card = model_card(bundle, scores, scores_from=scores_from, row=row, commit=git_commit(c.paths.root))
        bundle.save(c.paths.bundle, card)
        write_text(reports / "model_card.md", card)
        example = input_example(bundle, pk.example_query(ds, bundle, Path(c.paths.raw)))
        registered = pk.log_and_register(Path(c.paths.bundle), example, uri=run.uri, run_id=run.run_id,
                                         name=c.package.registered_name,
                                         tags={"data_source": c.data.source, "git_commit": git_commit(c.paths.root)})
        pk.write_registration(reports / "registered_model.json", registered)
        print(f"[package] {c.paths.bundle}; registered {registered['model_uri']} (run {run.run_id})")
    return float(registered["version"])


if __name__ == "__main__":
    main()
