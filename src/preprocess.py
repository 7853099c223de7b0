"""Stage `preprocess`: data/raw -> data/processed (grids, bag-of-words, resampled
trajectories, normalised decoder offsets, splits) and the data card.

    python src/preprocess.py [data=dme_npy] [data.strict=true]
"""

import logging
import time
from pathlib import Path

import hydra
from omegaconf import DictConfig

from trajsynth.config.command_line import check_command_line
from trajsynth.stage import run_stage

log = logging.getLogger(__name__)
# The sweep objective: none, nothing here is tuned.
OBJECTIVE = None


@hydra.main(config_path="../conf", config_name="preprocess", version_base="1.3")
def main(cfg: DictConfig) -> float | None:
    with run_stage(cfg, objective=OBJECTIVE, inputs=[cfg.paths.raw]) as (c, run):
        # lazy: the library loads torch, pandas and MLflow; a config mistake is refused before they load
        from trajsynth.data.difficulty import difficulty
        from trajsynth.data.preprocess import data_card
        from trajsynth.data.sources import process, settings
        from trajsynth.io import write_json

        start = time.perf_counter()
        ds = process(c.data, c.paths.raw, settings(c.preprocess, c.data, c.seed))
        ds.save(c.paths.processed)
        card = {**data_card(ds), "difficulty": difficulty(ds)}
        seconds = time.perf_counter() - start  # to MLflow only: metrics files stay identical between runs
        card_path = Path(c.paths.metrics) / "data_card.json"
        write_json(card_path, card)
        run.log_metrics({"seconds": seconds, **{k: v for k, v in card.items() if isinstance(v, (int, float))}})
        run.log_artifact(card_path)
        log.info(
            f"[preprocess] {card['n_pairs']} pairs, {card['n_demos']} demos "
            f"({card['n_skipped']} skipped) -> {c.paths.processed} in {seconds:.1f}s"
        )
    return run.objective(card)


if __name__ == "__main__":
    check_command_line("preprocess")  # a config mistake: one error line, exit 2, before Hydra starts
    main()
