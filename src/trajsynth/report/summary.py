"""The dozen numbers that say how a pipeline did: ``<reports>/summary.json``, the only DVC metrics
file of each pipeline, so that ``dvc exp show`` and ``dvc metrics diff`` fit a screen. Every other
number stays in the stages' own files (reports/metrics/, the tables), which DVC keeps as outputs.

Where the cross-validated headline exists (the real pipeline), it is the summary: the generator
chosen on validation, with its interval, against the retrieval baselines it must beat and the
stand-still floor. Otherwise (the synthetic pipeline) the single split's test pairs: the main
decoder from the nearest neighbour's start (Table 5-4) against that neighbour, chance and standing
still.
"""

from __future__ import annotations

from pathlib import Path

from ..evaluation.scoring import HEADLINE_METRIC
from ..io import read_csv, read_json


def _json(path: Path) -> dict:
    """A stage's JSON output, or {} where that stage has not run (the summary then leaves its numbers
    out); a damaged one stops the report with one line naming it."""
    return read_json(path) if path.exists() else {}


def _single_split(reports: Path) -> dict[str, float]:
    enc, dec = _json(reports / "metrics" / "encoder.json"), _json(reports / "metrics" / "decoder.json")
    pick = {
        "encoder/test_constraints_satisfied": enc.get("test/constraints_satisfied"),
        "chance/dtw_mt": enc.get("chance/dtw_mt"),
        "nearest_neighbour/dtw_mt": enc.get("nn/dtw_mt"),
        "nearest_neighbour/accuracy": enc.get("nn/accuracy"),
        "stand_still/dtw_mt": dec.get("table_5_4/stand_still/dtw_mt"),
        "decoder/dtw_mt": dec.get("test/dtw_mt"),
        "decoder/accuracy": dec.get("test/accuracy"),
    }
    ablations = reports / "ablations.csv"
    if ablations.exists():
        val = read_csv(ablations).get("val/dtw_mt_from_nn")
        if val is not None and val.notna().any():
            pick["ablations/best_val_dtw_mt_from_nn"] = float(val.min())
    return pick


def headline_sources(target: dict) -> dict[str, tuple[str, str, str]]:
    """Summary key -> (method, metric, column of headline.csv's fair rows) it is read from, for the
    target's chosen generator and competitor (target.json)."""
    if HEADLINE_METRIC not in target:
        return {}
    model, competitor = target["model"], target[HEADLINE_METRIC]["competitor"]
    out = {}
    for name, method, metric, with_interval in (
        (f"generator/{HEADLINE_METRIC}", model, HEADLINE_METRIC, True),
        ("generator/success", model, "success", False),
        ("generator/dtw_mt", model, "dtw_mt", False),
        (f"competitor/{HEADLINE_METRIC}", competitor, HEADLINE_METRIC, False),
        ("competitor/success", competitor, "success", False),
        (f"random_replay_rmbr/{HEADLINE_METRIC}", "random_replay_rmbr", HEADLINE_METRIC, False),
        (f"hover_far/{HEADLINE_METRIC}", "hover_far", HEADLINE_METRIC, False),
        (f"generator_minus_competitor/{HEADLINE_METRIC}", model, f"{HEADLINE_METRIC}_paired_diff", True),
    ):
        out[name] = (method, metric, "mean")
        if with_interval:
            out[f"{name}_ci_low"], out[f"{name}_ci_high"] = (method, metric, "ci_low"), (method, metric, "ci_high")
    return out


def _crossval(reports: Path) -> dict[str, float]:
    table, target = read_csv(reports / "headline.csv"), _json(reports / "target.json")
    fair = table[table.protocol == "fair"].set_index(["method", "metric"])
    if not target or HEADLINE_METRIC not in target:
        return {}
    pick = {
        name: fair.loc[(method, metric), column]
        for name, (method, metric, column) in headline_sources(target).items()
        if (method, metric) in fair.index
    }
    pick["target_met"] = int(bool(target["met"]))
    return pick


def summary_metrics(reports: Path) -> dict[str, float]:
    card = _json(reports / "metrics" / "data_card.json")
    out = {f"data/{k}": card[k] for k in ("n_pairs", "n_demos") if k in card}
    out.update(_crossval(reports) if (reports / "headline.csv").exists() else _single_split(reports))
    return {k: v for k, v in out.items() if v is not None and v == v}  # a number missing or NaN is left out
