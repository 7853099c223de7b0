"""Stage `export_contexts`: every pair's DME embedding and every demonstration's start pose,
with each pair's expert and nearest-neighbour demonstration (data/contexts/, see
trajsynth.data.contexts for the table layout).
"""

import logging
from pathlib import Path

import hydra
from omegaconf import DictConfig

from trajsynth.stage import run_stage

log = logging.getLogger(__name__)


@hydra.main(config_path="../conf", config_name="export_contexts", version_base="1.3")
def main(cfg: DictConfig) -> float:
    with run_stage(
        cfg, inputs=[cfg.paths.processed, Path(cfg.paths.models) / "encoder" / "encoder.pt"], use_torch=True
    ) as (c, run):
        from trajsynth.workflows.encoder import run_export_contexts

        sizes = run_export_contexts(c, run)
        log.info(f"[export_contexts] {sizes['n_pairs']} pairs x {sizes['embedding_dim']} -> {c.paths.contexts}")
    return float(sizes["n_pairs"])


if __name__ == "__main__":
    main()
