"""Stage `dtw_matrix`: the DTW-MT distance (thesis Section 4-3) between every two demonstrations of
data/processed, into data/dtw/dtw_mt.npz: the loss train_encoder's hinge is augmented with and the
measure export_contexts and crossval find each pair's expert by.

    python src/dtw_matrix.py [experiment=real_data]
"""

import logging

import hydra
from omegaconf import DictConfig

from trajsynth.config.command_line import check_command_line
from trajsynth.stage import run_stage

log = logging.getLogger(__name__)
# The sweep objective: none, nothing here is tuned.
OBJECTIVE = None


@hydra.main(config_path="../conf", config_name="dtw_matrix", version_base="1.3")
def main(cfg: DictConfig) -> float | None:
    with run_stage(cfg, objective=OBJECTIVE, inputs=[cfg.paths.processed]) as (c, run):
        # lazy: the library loads torch, pandas and MLflow; a config mistake is refused before they load
        from trajsynth.workflows.dtw import run_dtw_matrix

        out = run_dtw_matrix(c, run)
        log.info(
            f"[dtw_matrix] {out['n_demos']} x {out['n_demos']} DTW-MT matrix -> {c.paths.dtw} in {out['seconds']:.1f}s"
        )
    return run.objective(out)


if __name__ == "__main__":
    check_command_line("dtw_matrix")  # a config mistake: one error line, exit 2, before Hydra starts
    main()
