"""Stage `report`: reports/report.md and a self-contained reports/report.html from the
pipeline's outputs, our tables beside the thesis's, with the run ids behind each number.
A section for the real data is added where the dme_npy pipeline has run (reports/real/).
"""

from pathlib import Path

import hydra
from omegaconf import DictConfig

from trajsynth.stage import git_commit, run_stage


@hydra.main(config_path="../conf", config_name="report", version_base="1.3")
def main(cfg: DictConfig) -> float:
    with run_stage(cfg) as (c, run):
        from trajsynth.workflows.report import run_report

        reports = Path(c.paths.reports)
        real = reports / "real" if c.data.source != "dme_npy" else None  # the real pipeline's own report has none
        out = run_report(Path(c.paths.root), reports, run.uri, c.tracking.experiment,
                         commit=git_commit(c.paths.root), real_reports=real, data_source=c.data.source)
        run.log_artifact(out["markdown"])
        run.log_artifact(out["html"])
        run.log_metrics({"sections": out["sections"], "runs_cited": len(out["run_ids"])})
        print(f"[report] {out['markdown']} and {out['html']} ({out['sections']} sections)")
    return float(out["sections"])


if __name__ == "__main__":
    main()
