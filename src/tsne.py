"""Stage `tsne`: a t-SNE map of the pair embeddings (thesis Figure 5-16), its coordinates as
CSV and a few instructions per cluster, into reports/figures/tsne/.
"""

import logging

import hydra
from omegaconf import DictConfig

from trajsynth.config.command_line import check_command_line
from trajsynth.stage import run_stage

log = logging.getLogger(__name__)
# The sweep objective: none, nothing here is tuned.
OBJECTIVE = None


@hydra.main(config_path="../conf", config_name="tsne", version_base="1.3")
def main(cfg: DictConfig) -> float | None:
    with run_stage(cfg, objective=OBJECTIVE, inputs=[cfg.paths.processed, cfg.paths.contexts]) as (c, run):
        # lazy: the library loads torch, pandas and MLflow; a config mistake is refused before they load
        from trajsynth.workflows.tsne import run_tsne

        out = run_tsne(c, run)
        log.info(f"[tsne] {out['n_pairs']} pairs -> {out['figure']}")
    return run.objective(out)


if __name__ == "__main__":
    check_command_line("tsne")  # a config mistake: one error line, exit 2, before Hydra starts
    main()
