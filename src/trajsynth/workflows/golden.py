"""The committed results that need no trained model, recomputed from the raw data and compared
with what is committed: a check that the code still computes the published numbers.

    python -m trajsynth.workflows.golden                 # the real export against reports/real
    python -m trajsynth.workflows.golden --reports DIR --raw DIR [override ...]

From a fresh read of the raw data (the export, as `download` copies it) it recomputes

- the processed data (preprocess), checked against the data card's ``fingerprint``;
- the groups and every fold's train / validation / test pairs, against ``folds.csv``;
- every fold's :data:`~trajsynth.evaluation.model_free.MODEL_FREE` scores, pair by pair, against
  ``pair_scores.parquet`` (exact: both went through the folds' 6-digit score tables);
- their headline rows (mean, interval, ``n_folds``, ``n_pairs``), against ``headline.csv`` to 1e-9.

The rows that need a trained model are checked the other way round: ``headline.csv`` is the
aggregate of ``pair_scores.parquet`` (:func:`aggregate_mismatches`). Exit 1 with one line per
mismatch, 0 when everything agrees. Takes about a minute on the real export (2 cores).
"""

from __future__ import annotations

import argparse
import sys
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from ..config.schema import Config
from ..data.groups import pair_groups
from ..data.sources import process, settings
from ..evaluation.headline import COLUMNS, headline_table
from ..evaluation.model_free import MODEL_FREE, model_free_scores
from ..io import read_csv, read_json, read_parquet
from ..metrics import dtw_mt_matrix
from .crossval import as_written, fold_assignment, fold_settings, fold_split

TOLERANCE = 1e-9  # headline means and interval ends: recomputed and committed agree to this
KEY = ["method", "protocol", "metric"]


@dataclass
class Recomputed:
    fingerprint: dict[str, str]  # the processed data's (ProcessedDataset.fingerprint)
    folds: pd.DataFrame  # fold, pair_id, group, role
    scores: pd.DataFrame  # the model-free methods' long score table, as the folds write it
    table: pd.DataFrame  # their headline rows


def recompute(c: Config, raw_dir: str | Path) -> Recomputed:
    """Preprocess the raw data in ``raw_dir``, rebuild the folds and score every model-free method
    on every fold's test pairs, with ``c``'s settings."""
    ds = process(c.data, raw_dir, settings(c.preprocess, c.data, c.seed))
    dtw15 = dtw_mt_matrix(list(ds.traj15), progress=False)
    splits = {k: fold_split(c, ds, k) for k in range(c.evaluate.n_folds)}
    folds = fold_assignment({k: asdict(s) for k, s in splits.items()}, pair_groups(ds, c.evaluate.groups))
    scores = pd.concat(
        [as_written(model_free_scores(ds, dtw15, splits[k], fold_settings(c, ds, k))) for k in splits],
        ignore_index=True,
    )
    table = headline_table(scores, n_resamples=c.evaluate.bootstrap_resamples, seed=c.seed)
    return Recomputed(fingerprint=ds.fingerprint(), folds=folds, scores=scores, table=table)


def mismatches(r: Recomputed, reports: str | Path, tolerance: float = TOLERANCE) -> list[str]:
    """One line per difference between ``r`` and the results committed under ``reports``."""
    reports = Path(reports)
    out = []
    card = read_json(reports / "metrics" / "data_card.json", stage="preprocess").get("fingerprint", {})
    for name in sorted(set(card) | set(r.fingerprint)):
        if card.get(name) != r.fingerprint.get(name):
            out.append(
                f"processed {name}: fingerprint {r.fingerprint.get(name)} against the data card's {card.get(name)}"
            )
    out += _folds(r.folds, read_csv(reports / "folds.csv", stage="headline"))
    committed = read_parquet(reports / "pair_scores.parquet", stage="headline")
    committed = committed[committed.method.isin(MODEL_FREE)].reset_index(drop=True)
    out += _scores(r.scores, committed)
    out += _rows(r.table, read_csv(reports / "headline.csv", stage="headline"), set(MODEL_FREE), tolerance)
    return out


def aggregate_mismatches(reports: str | Path, n_resamples: int, seed: int, tolerance: float = TOLERANCE) -> list[str]:
    """Whether ``headline.csv`` is the aggregate of ``pair_scores.parquet`` (every row, the
    paired differences included): one line per row that is not."""
    reports = Path(reports)
    scores = read_parquet(reports / "pair_scores.parquet", stage="headline")
    again = headline_table(scores, n_resamples=n_resamples, seed=seed)
    committed = read_csv(reports / "headline.csv", stage="headline")
    return _rows(again, committed, set(committed.method), tolerance)


def _folds(new: pd.DataFrame, old: pd.DataFrame) -> list[str]:
    def sizes(t):
        return t[t.role == "test"].groupby("fold").size().tolist()

    if new.reset_index(drop=True).equals(old[new.columns].reset_index(drop=True)):
        return []
    return [
        f"folds.csv: {len(old)} rows, {old.group.nunique()} groups, test folds of {sizes(old)} pairs; "
        f"recomputed {len(new)} rows, {new.group.nunique()} groups, test folds of {sizes(new)} pairs"
        + (
            f"; {int((new.values != old[new.columns].values).any(axis=1).sum())} rows differ"
            if len(new) == len(old)
            else ""
        )
    ]


def _scores(new: pd.DataFrame, old: pd.DataFrame) -> list[str]:
    cols = ["fold", "pair_id", "method", "protocol", "metric"]
    if len(new) != len(old) or not new[cols].equals(old[cols]):
        return [
            f"pair_scores.parquet: {len(old)} model-free scores committed, {len(new)} recomputed, or in another order"
        ]
    a, b = new["value"].to_numpy(), old["value"].to_numpy()
    differ = ~((a == b) | (np.isnan(a) & np.isnan(b)))
    if not differ.any():
        return []
    first = new[differ].iloc[0]
    return [
        f"pair_scores.parquet: {int(differ.sum())} of {len(a)} model-free scores differ, the first "
        f"{first.method}/{first.protocol}/{first.metric} of pair {first.pair_id} (fold {first.fold}): "
        f"{float(first.value)!r} recomputed, {float(b[np.flatnonzero(differ)[0]])!r} committed"
    ]


def _rows(new: pd.DataFrame, old: pd.DataFrame, methods: set[str], tolerance: float) -> list[str]:
    new, old = (t[t.method.isin(methods)].set_index(KEY)[COLUMNS[3:]] for t in (new, old))
    out = [f"headline.csv: no row {'/'.join(k)} (recomputed)" for k in new.index.difference(old.index)]
    out += [f"headline.csv: row {'/'.join(k)} is not recomputed" for k in old.index.difference(new.index)]
    for key in new.index.intersection(old.index, sort=False):
        for col in COLUMNS[3:]:
            a, b = float(new.at[key, col]), float(old.at[key, col])
            if not (abs(a - b) <= tolerance or (np.isnan(a) and np.isnan(b))):
                out.append(f"headline.csv: {'/'.join(key)} {col} {b!r} committed, {a!r} recomputed")
    return out


def main(argv: list[str] | None = None) -> int:
    # lazy: the config loader imports Hydra, needed only from the command line
    from ..config import load_config
    from ..paths import ROOT, SHARED_DIR

    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--reports", default=str(ROOT / "reports" / "real"), help="the committed results")
    parser.add_argument("--raw", default=str(SHARED_DIR / "data" / "robobarista-dme"), help="the raw data")
    parser.add_argument("overrides", nargs="*", default=["experiment=real_data"], help="config overrides")
    args = parser.parse_args(argv)
    c = load_config("headline", args.overrides)
    lines = mismatches(recompute(c, args.raw), args.reports)
    lines += aggregate_mismatches(args.reports, c.evaluate.bootstrap_resamples, c.seed)
    for line in lines:
        print(line)
    print(f"golden: {len(lines)} mismatches against {args.reports}" if lines else f"golden: {args.reports} agrees")
    return 1 if lines else 0


if __name__ == "__main__":
    sys.exit(main())
