"""Stage `report`: reports/report.md and a self-contained reports/report.html from the
pipeline's outputs, our tables beside the thesis's, with the run ids behind each number (the
records the stages wrote in reports/runs/), and reports/summary.json, the pipeline's headline
numbers (its one DVC metrics file). A section for the real data is added where the dme_npy
pipeline has run (reports/real/).
"""

import logging

import hydra
from omegaconf import DictConfig

from trajsynth.config.command_line import check_command_line
from trajsynth.stage import run_stage

log = logging.getLogger(__name__)
# The sweep objective: none, nothing here is tuned.
OBJECTIVE = None


@hydra.main(config_path="../conf", config_name="report", version_base="1.3")
def main(cfg: DictConfig) -> float | None:
    with run_stage(cfg, objective=OBJECTIVE) as (c, run):
        # lazy: the library loads torch, pandas and MLflow; a config mistake is refused before they load
        from trajsynth.workflows.report import run_report

        out = run_report(c, run)
        log.info(f"[report] {out['markdown']} and {out['html']} ({out['sections']} sections)")
    return run.objective(out)


if __name__ == "__main__":
    check_command_line("report")  # a config mistake: one error line, exit 2, before Hydra starts
    main()
