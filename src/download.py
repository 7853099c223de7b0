"""Stage `download`: put the raw data of the chosen source under data/raw.

python src/download.py                 # synthetic (default), seeded
python src/download.py data=dme_npy    # the real DME export, checksums verified
python src/download.py data=robobarista data.path=/path/to/copy   (or data.url + data.sha256)
"""

import logging

import hydra
from omegaconf import DictConfig

from trajsynth.config.command_line import check_command_line
from trajsynth.data.sources import check_source
from trajsynth.stage import run_stage

log = logging.getLogger(__name__)
# The sweep objective: none, nothing here is tuned.
OBJECTIVE = None


@hydra.main(config_path="../conf", config_name="download", version_base="1.3")
def main(cfg: DictConfig) -> float | None:
    with run_stage(cfg, objective=OBJECTIVE, preflight=lambda c: check_source(c.data)) as (c, run):
        # lazy: the library loads torch, pandas and MLflow; a config mistake is refused before they load
        from trajsynth.data.sources import acquire

        summary = acquire(c.data, c.seed, c.paths.raw)
        run.log_metrics({f"download/{k}": v for k, v in summary.items()})
        log.info(f"[download] {c.data.source} -> {c.paths.raw} in {summary['seconds']:.1f}s")
    return run.objective(summary)


if __name__ == "__main__":
    check_command_line("download")  # a config mistake: one error line, exit 2, before Hydra starts
    main()
