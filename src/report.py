"""Stage `report`: reports/report.md and a self-contained reports/report.html from the
pipeline's outputs, our tables beside the thesis's, with the run ids behind each number (the
records the stages wrote in reports/runs/), and reports/summary.json, the pipeline's headline
numbers (its one DVC metrics file). A section for the real data is added where the dme_npy
pipeline has run (reports/real/).
"""

import logging

import hydra
from omegaconf import DictConfig

from trajsynth.stage import run_stage

log = logging.getLogger(__name__)


@hydra.main(config_path="../conf", config_name="report", version_base="1.3")
def main(cfg: DictConfig) -> float:
    with run_stage(cfg) as (c, run):
        from trajsynth.workflows.report import run_report

        out = run_report(c, run)
        log.info(f"[report] {out['markdown']} and {out['html']} ({out['sections']} sections)")
    return float(out["sections"])


if __name__ == "__main__":
    main()
