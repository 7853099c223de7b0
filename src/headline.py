"""Stage `headline`: the cross-validated folds pooled into the headline table (every method's
mean and 95% bootstrap interval per protocol and metric, each generator's paired difference from
the best of retrieval and the generator-free control), its figure, and the validation table the choices were made on.

    python src/headline.py experiment=real_data     # reads <paths.reports>/crossval/fold_*/
"""

import logging
from pathlib import Path

import hydra
from omegaconf import DictConfig

from trajsynth.config.command_line import check_command_line
from trajsynth.stage import run_stage

log = logging.getLogger(__name__)
# The sweep objective: none, as it aggregates the folds' test scores, a result and never a choice.
OBJECTIVE = None


@hydra.main(config_path="../conf", config_name="headline", version_base="1.3")
def main(cfg: DictConfig) -> float | None:
    with run_stage(cfg, objective=OBJECTIVE, inputs=[Path(cfg.paths.reports) / "crossval"]) as (c, run):
        # lazy: the library loads torch, pandas and MLflow; a config mistake is refused before they load
        from trajsynth.evaluation.scoring import HEADLINE_METRIC
        from trajsynth.report.build import verdict_text
        from trajsynth.workflows.crossval import run_headline

        out = run_headline(c, run)
        log.info("[headline] fair protocol:\n%s", out["wide"]["fair"].to_string())
        if out["target"]:
            t = out["target"]
            for metric in (HEADLINE_METRIC, "dtw_mt"):
                log.info(f"[headline] {t['model']} (each fold's validation choice), {verdict_text(t[metric], metric)}")
    return run.objective(out["metrics"])


if __name__ == "__main__":
    check_command_line("headline")  # a config mistake: one error line, exit 2, before Hydra starts
    main()
