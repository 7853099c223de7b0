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


def _crossval(reports: Path) -> dict[str, float]:
    table, target = read_csv(reports / "headline.csv"), _json(reports / "target.json")
    fair = table[table.protocol == "fair"].set_index(["method", "metric"])
    if not target:
        return {}

    def row(method: str, metric: str):
        return fair.loc[(method, metric)] if (method, metric) in fair.index else None

    model, strict, nn = target["model"], target["dtw_mt_paired_diff"], target["dtw_mt_paired_diff_nn"]
    pick = {}
    for name, method, metric, with_interval in (
        ("generator/dtw_mt", model, "dtw_mt", True),
        ("generator/accuracy", model, "accuracy", False),
        ("best_retrieval/dtw_mt", strict["baseline"], "dtw_mt", False),
        ("best_nearest_neighbour/dtw_mt", nn["baseline"], "dtw_mt", False),
        ("stand_still/dtw_mt", "stand_still", "dtw_mt", False),
        ("generator_minus_best_retrieval/dtw_mt", model, "dtw_mt_paired_diff", True),
    ):
        r = row(method, metric)
        if r is None:
            continue
        pick[name] = r["mean"]
        if with_interval:
            pick[f"{name}_ci_low"], pick[f"{name}_ci_high"] = r["ci_low"], r["ci_high"]
    pick["target_met"] = int(bool(strict["met"]))
    return pick


def summary_metrics(reports: Path) -> dict[str, float]:
    card = _json(reports / "metrics" / "data_card.json")
    out = {f"data/{k}": card[k] for k in ("n_pairs", "n_demos") if k in card}
    out.update(_crossval(reports) if (reports / "headline.csv").exists() else _single_split(reports))
    return {k: v for k, v in out.items() if v is not None and v == v}  # a number missing or NaN is left out
