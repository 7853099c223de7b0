"""The real headline's seed spread: every fold trained again with other training draws, the headline
of each draw, and per row the spread of its mean (``reports/real/seed_spread.csv``).

    python -m trajsynth.workflows.seed_spread              # draws 1 and 2 (crossval twice), then the table

Each draw is the crossval stage run ad hoc (``evaluate.training_draw=<d>``) into
``logs/seed_spread/draw_<d>``; a draw whose folds are all there already is not run again. Draw 0
is the committed headline (``reports/real/headline.csv``). The table is what the reproduction
check (:mod:`trajsynth.workflows.reproduce`) lets a learned number move by.
"""

from __future__ import annotations

import argparse
import subprocess
import sys
from pathlib import Path

import pandas as pd

from ..evaluation.headline import headline_table
from ..evaluation.seed_spread import seed_spread
from ..io import atomic_path, read_csv, write_parquet
from ..paths import ROOT
from .crossval import load_folds

SPREAD_FILE = "seed_spread.csv"
SCORES_FILE = "seed_spread_scores.parquet"  # the other draws' per-pair test scores, for tests to recompute from


def draw_folder(logs: Path, draw: int) -> Path:
    return Path(logs) / "seed_spread" / f"draw_{draw}"


def has_all_folds(folder: Path, n_folds: int) -> bool:
    return all((folder / "crossval" / f"fold_{k}" / "scores.csv").is_file() for k in range(n_folds))


def run_draw(draw: int, folder: Path, root: Path = ROOT) -> None:
    """The crossval stage, every fold, with training draw ``draw``, its outputs in ``folder``."""
    cmd = [
        sys.executable,
        str(root / "src" / "crossval.py"),
        "experiment=real_data",
        f"evaluate.training_draw={draw}",
        f"paths.reports={folder}",
    ]
    print(f"seed spread: draw {draw}: {' '.join(cmd[1:])}", flush=True)
    subprocess.run(cmd, cwd=root, check=True)


def spread_of(headline: pd.DataFrame, scores: pd.DataFrame, *, n_resamples: int, seed: int) -> pd.DataFrame:
    """The spread table of draw 0 (its ``headline``) and the other draws' per-pair ``scores``
    (a ``draw`` column beside the folds' columns), each draw's headline computed as the headline
    stage computes draw 0's."""
    tables = {0: headline}
    for draw, g in scores.groupby("draw"):
        tables[int(draw)] = headline_table(g.drop(columns="draw"), n_resamples=n_resamples, seed=seed)
    return seed_spread(tables)


def main(argv: list[str] | None = None) -> int:
    # lazy: the config loader imports Hydra, needed only from the command line
    from ..config import load_config

    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--draws", type=int, nargs="+", default=[1, 2], help="training draws beside draw 0")
    parser.add_argument("--reports", default=str(ROOT / "reports" / "real"), help="the committed headline's folder")
    args = parser.parse_args(argv)
    if 0 in args.draws:
        parser.error("draw 0 is the committed headline; give the other draws")
    c = load_config("headline", ["experiment=real_data"])
    folders = {d: draw_folder(Path(c.paths.logs), d) for d in args.draws}
    for d, folder in folders.items():
        if not has_all_folds(folder, c.evaluate.n_folds):
            run_draw(d, folder)
    n = c.evaluate.n_folds
    scores = pd.concat([load_folds(f / "crossval", n).assign(draw=d) for d, f in folders.items()], ignore_index=True)
    headline = read_csv(Path(args.reports) / "headline.csv", stage="headline")
    table = spread_of(headline, scores, n_resamples=c.evaluate.bootstrap_resamples, seed=c.seed)
    out = Path(args.reports) / SPREAD_FILE
    with atomic_path(Path(args.reports) / SCORES_FILE) as tmp:
        write_parquet(scores, tmp)
    with atomic_path(out) as tmp:
        table.to_csv(tmp, index=False)
    varies = table[table["range"] > 0]
    print(f"seed spread: {len(table)} rows, {len(varies)} move between draws; written to {out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
