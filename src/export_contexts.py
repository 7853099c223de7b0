"""Stage `export_contexts`: every pair's DME embedding and every demonstration's start pose,
with each pair's expert and nearest-neighbour demonstration (data/contexts/, see
trajsynth.data.contexts for the table layout).
"""

import logging
from pathlib import Path

import hydra
from omegaconf import DictConfig

from trajsynth.config.command_line import check_command_line
from trajsynth.stage import run_stage

log = logging.getLogger(__name__)
# The sweep objective: none, nothing here is tuned.
OBJECTIVE = None


@hydra.main(config_path="../conf", config_name="export_contexts", version_base="1.3")
def main(cfg: DictConfig) -> float | None:
    with run_stage(
        cfg,
        objective=OBJECTIVE,
        inputs=[cfg.paths.processed, Path(cfg.paths.models) / "encoder" / "encoder.pt"],
        use_torch=True,
    ) as (c, run):
        # lazy: the library loads torch, pandas and MLflow; a config mistake is refused before they load
        from trajsynth.workflows.encoder import run_export_contexts

        sizes = run_export_contexts(c, run)
        log.info(f"[export_contexts] {sizes['n_pairs']} pairs x {sizes['embedding_dim']} -> {c.paths.contexts}")
    return run.objective(sizes)


if __name__ == "__main__":
    check_command_line("export_contexts")  # a config mistake: one error line, exit 2, before Hydra starts
    main()
