"""Stage `tsne`: a t-SNE map of the pair embeddings (thesis Figure 5-16), its coordinates as
CSV and a few instructions per cluster, into reports/figures/tsne/.
"""

from pathlib import Path

import hydra
from omegaconf import DictConfig

from trajsynth.stage import run_stage


@hydra.main(config_path="../conf", config_name="tsne", version_base="1.3")
def main(cfg: DictConfig) -> float:
    with run_stage(cfg, inputs=[cfg.paths.contexts]) as (c, run):
        from trajsynth.data.contexts import Contexts
        from trajsynth.data.processed import ProcessedDataset
        from trajsynth.io import atomic_path, write_json, write_text
        from trajsynth.plots.embedding import plot_tsne
        from trajsynth.workflows.encoder import run_tsne

        out = Path(c.paths.figures) / "tsne"
        table, info = run_tsne(Contexts.load(c.paths.contexts), ProcessedDataset.load(c.paths.processed), c.seed)
        with atomic_path(out / "tsne.csv") as tmp:
            table.to_csv(tmp, index=False)
        write_json(Path(c.paths.reports) / "plots" / "tsne.json", table[["x", "y", "label"]].to_dict(orient="records"))
        lines = [f"# t-SNE clusters (coloured by {info['colour_by']}; perplexity {info['perplexity']})", ""]
        for cluster, examples in info["clusters"].items():
            shown = [f"- {e}" for e in examples] or ["- (words unknown)"]
            lines += [f"## cluster {cluster}", *shown, ""]
        write_text(out / "clusters.md", "\n".join(lines))
        figure = plot_tsne(table, info["colour_by"], out / "tsne.png")
        for path in (figure, out / "tsne.csv", out / "clusters.md"):
            run.log_artifact(path, "tsne")
        print(f"[tsne] {len(table)} pairs -> {figure}")
    return float(len(table))


if __name__ == "__main__":
    main()
