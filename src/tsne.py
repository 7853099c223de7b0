"""Stage `tsne`: a t-SNE map of the pair embeddings (thesis Figure 5-16), its coordinates as
CSV and a few instructions per cluster, into reports/figures/tsne/.
"""

import logging

import hydra
from omegaconf import DictConfig

from trajsynth.stage import run_stage

log = logging.getLogger(__name__)


@hydra.main(config_path="../conf", config_name="tsne", version_base="1.3")
def main(cfg: DictConfig) -> float:
    with run_stage(cfg, inputs=[cfg.paths.processed, cfg.paths.contexts]) as (c, run):
        from trajsynth.workflows.tsne import run_tsne

        out = run_tsne(c, run)
        log.info(f"[tsne] {out['n_pairs']} pairs -> {out['figure']}")
    return float(out["n_pairs"])


if __name__ == "__main__":
    main()
